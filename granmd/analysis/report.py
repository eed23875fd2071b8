"""Everything ``granmd analyze`` computes for one file, as one JSON-ready dict with stable keys::

    file, status, partial, notes,
    summary     {status, density, steps, time, final_temperature, final_total_energy, n_particles,
                 neighbor_builds {...}, counters {...}, budget {...},
                 sizes {...}  (only for grains of several sizes: granmd.analysis.sizes)}
    velocity    {source, frames, temperature, vx {p0, mean, sigma, A, r2, w, *_err, sigma2_over_T},
                 vy {...}, speed {maxwell_boltzmann {temperature, total_variation, r2, mean_speed,
                 mean_speed_mb}}}
    temperature {T0, final, t_50pct, t_10pct, haff_T0, haff_tau, haff_tau_err, haff_r2, ...}
    silo        {aperture, flow_rate, flow_rate_err, r2, t_from, t_to, drained}   (silo scenes)
    overlaps    {time, contacts, median_distance_ratio, min_distance_ratio}  (the window's last
                frame: granmd.analysis.overlap; None without frames)
    clogging    {clog_time, exits, clogs, avalanches, mean_size, mean_size_err, tail {...},
                 clog_duration {...}, flow_rate, ..., distribution {size, count}, blasts {...}}
                (silo scenes with an exit log: granmd.analysis.clogging)
    dynamics    {frames, every, t_from, t_to, species, msd, vacf, velocity}  (with --dynamics:
                granmd.analysis.dynamics; added by granmd.analysis.batch.dynamics_of_files)
    shear       {rate, imposed_pressure, t_from, t_to, window, strain, tau, pressure, mu,
                 inertial_number, area_fraction, granular_temperature, coordination (each with
                 *_err), ..., blocking {...}, profile {slope, slope_over_rate, r2, ...}}
                (sheared scenes: granmd.analysis.rheology)
    drum        {omega, radius, g, froude, t_from, t_to, frames, angle, angle_err, thickness,
                 thickness_err, surface_speed, ..., profile {eta, velocity}}
                (a scene with a rotating circle and gravity: granmd.analysis.drum)

A value that could not be computed is None (null in JSON), with the reason in ``notes``.

For grains of several sizes the silo's aperture D (``silo.aperture``) is counted in number-mean
diameters ⟨d⟩ (:attr:`granmd.io.reader.RunFile.aperture_unit`), and a note says so; a file of one size reads as
before (D in grain diameters r_c), with no ``summary.sizes``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from granmd.io import layout
from granmd.analysis.budget import EnergyBudget
from granmd.analysis.cooling import Cooling
from granmd.analysis.flow import SiloFlow
from granmd.analysis.gaussian import GaussianFit
from granmd.analysis.histograms import VelocityHistograms, velocity_histograms
from granmd.analysis.maxwell import MaxwellBoltzmann2D
from granmd.analysis.sizes import GrainSizes
from granmd.io.reader import RunFile
from granmd.errors import InputFileError

SUMMARY_KEYS = ("status", "density", "steps", "time", "final_temperature", "final_total_energy",
                "n_particles")


def finite_or_none(value):
    """NaN and ±inf become None, recursively, so the dict is valid JSON."""
    if isinstance(value, dict):
        return {k: finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    return value


def silo_flow(run: RunFile, t_from: float | None = None, t_to: float | None = None) -> SiloFlow:
    """The flow rate of a silo file; InputFileError for a scene without a silo."""
    if not run.drains:
        raise InputFileError(f"{run.path}: not a silo scene (silo.enabled is false, no "
                             f"[[sinks]]), so it has no flow rate")
    count = run.observable("silo_count")
    try:
        return SiloFlow(t_from, t_to).compute(count.time, count.value)
    except ValueError as err:
        raise InputFileError(f"{run.path}: no flow rate: {err}") from None


@dataclass
class FileAnalysis:
    """The analysis objects of one file (kept for the plots) and the JSON-ready ``result``."""

    path: str
    result: dict = field(default_factory=dict)
    histograms: VelocityHistograms | None = None
    fits: dict[str, GaussianFit] = field(default_factory=dict)
    maxwell: MaxwellBoltzmann2D | None = None
    cooling: Cooling | None = None
    flow: SiloFlow | None = None
    budget: EnergyBudget | None = None
    clogging: object = None  # granmd.analysis.clogging.Clogging
    shear: object = None  # granmd.analysis.rheology.ShearRheology
    drum: object = None  # granmd.analysis.drum.DrumFlow
    polydisperse: bool = False
    aperture_unit: float | None = None  # σ per unit of silo.aperture (RunFile.aperture_unit)


def _summary(run: RunFile, budget: EnergyBudget) -> dict:
    out = {key: run.summary.get(key) for key in SUMMARY_KEYS}
    out["status"] = run.status
    temperature = run.observable("temperature")
    total = run.observable("total_energy")
    if out["steps"] is None:
        out["steps"] = int(temperature.step[-1])
    if out["time"] is None:
        out["time"] = float(temperature.time[-1])
    if out["final_temperature"] is None:
        out["final_temperature"] = float(temperature.value[-1])
    if out["final_total_energy"] is None and len(total):
        out["final_total_energy"] = float(total.value[-1])
    if out["n_particles"] is None:
        out["n_particles"] = run.n_particles
    if out["density"] is None:
        lx, ly = run.box
        out["density"] = run.n_particles / (lx * ly)
    out["neighbor_builds"] = run.group_attrs(layout.NEIGHBORS)
    out["counters"] = run.group_attrs(layout.COUNTERS)
    out["budget"] = budget.as_dict()
    if run.polydisperse:
        out["sizes"] = GrainSizes().compute(run.diameters(), run.masses()).as_dict()
    return out


def aperture_note(run: RunFile) -> str:
    """What the aperture of a silo of grains of several sizes is counted in."""
    unit = run.aperture_unit
    sizes = np.unique(run.diameters()).size
    return (f"silo: the grains are of {sizes} sizes, so the aperture D = {run.aperture:g} is "
            f"counted in number-mean diameters ⟨d⟩ = {unit:.5g} σ (a width of "
            f"{run.aperture * unit:.5g} σ), and so is Beverloo's k")


def _velocity(run: RunFile, analysis: FileAnalysis, t_from, t_to, notes: list[str]) -> dict:
    hists = analysis.histograms = velocity_histograms(run, t_from, t_to)
    out: dict = {"source": hists.source, "frames": hists.frames, "temperature": hists.temperature}
    for name in ("vx", "vy"):
        h = hists[name]
        try:
            fit = analysis.fits[name] = GaussianFit().compute(h.counts, h.edges)
        except (ValueError, RuntimeError) as err:
            notes.append(f"{name}: no Gaussian fit ({err})")
            out[name] = None
            continue
        out[name] = fit.as_dict()
        out[name]["sigma2_over_T"] = fit.sigma**2 / hists.temperature
        out[name]["samples"] = h.samples
    try:
        mb = analysis.maxwell = MaxwellBoltzmann2D(hists.temperature).compute(
            hists["speed"].counts, hists["speed"].edges)
        out["speed"] = {"maxwell_boltzmann": mb.as_dict()}
    except ValueError as err:
        notes.append(f"speed: no Maxwell–Boltzmann comparison ({err})")
        out["speed"] = None
    return out


#: Hard-disk area fraction up to which the kinetic theory is computed: the contact value
#: diverges at φ = 1 and disks jam near 0.84 (random close packing in 2D), so the theory of a
#: cooling gas says nothing beyond it (and its T(t) would not integrate).
GAS_AREA_FRACTION = 0.84


def _theory_law(run, notes: list[str]):
    """(e of a pair (s_ab, μ_ab, E), contact for HaffPrediction, what the theory assumes) of the
    run's contact law, or None when the theory has nothing to compare (no dissipation, or a hertz
    contact with a fixed dashpot, whose e moves with the speed)."""
    from granmd.analysis.kinetic_theory import hooke_restitution
    from granmd.restitution import restitution_at

    law = run.group_attrs(layout.CONTACT)
    model = str(law.get("model", "wca")) if law else "wca"
    if model == "wca":
        rec = run.group_attrs(layout.RESTITUTION)
        gamma = float(rec["gamma"]) if rec else float(run.parameter("dynamics.damping", 0.0))
        if gamma <= 0.0:
            return None
        dt = min(float(run.parameter("dynamics.dt", 1e-3)), 1e-4)
        rc = run.diameter

        def e_wca(sab, mu, energy):
            return restitution_at(rc, gamma, energy, dt, sab, mu)

        return e_wca, None, ("Barker–Henderson diameters of the WCA potential and e averaged "
                             "over the collisions at each T")
    kn, e = float(law["kn"]), float(law.get("restitution", 0.0))
    if e > 0.0:
        if int(law.get("limit_damping", 0)):
            notes.append(f"theory: contact.limit_damping raises e above {e:g} (by ~2e-3 at 0.9, "
                         f"the dashpot cut at the end of each contact); the theory uses {e:g}")
        return ((lambda sab, mu, energy: e), (model, kn),
                f"{model} contacts: e = {e:g} for every pair, Barker–Henderson distances of the "
                f"{model} spring")
    gamma = float(law.get("base_gamma_n", 0.0))
    if model != "hooke" or gamma <= 0.0:
        if gamma > 0.0:
            notes.append("theory: a hertz contact with a fixed dashpot (no dynamics.restitution) "
                         "has an e that moves with the speed: no kinetic-theory comparison")
        return None
    return ((lambda sab, mu, energy: hooke_restitution(gamma, mu, kn)), (model, kn),
            "hooke contacts with the fixed dashpot γ_n: each pair's e of the damped oscillator, "
            "Barker–Henderson distances of the hooke spring")


def haff_theory(run, cooling, temperature, notes: list[str]) -> dict:
    """The kinetic theory of inelastic hard disks for the run (granmd.analysis.kinetic_theory),
    for the run's contact law (``/granmd/contact``: WCA when absent): Haff's τ at its start, and
    the theory's T(t) fitted by the same Haff fit over the same window as the run's T
    (``haff_tau_theory``), with the fitted τ over it."""
    from granmd.analysis.kinetic_theory import HaffPrediction

    if run.parameter("silo.enabled", False):
        return {}
    law = _theory_law(run, notes)
    if law is None:
        return {}
    e_of, contact, assumed = law
    t0 = float(temperature.value[0])
    if not t0 > 0.0:
        notes.append(f"kinetic theory: none for a start at T = {t0:.6g}")
        return {}
    with np.errstate(all="ignore"):
        pred = HaffPrediction(e_of, contact=contact).compute(
            run.diameters(), run.masses(), run.box[0] * run.box[1], t0, run.diameter)
        phi = pred.area_fraction(t0)
    if not (math.isfinite(pred.tau) and pred.tau > 0.0 and phi < GAS_AREA_FRACTION):
        notes.append(f"kinetic theory: none for this box (hard-disk area fraction {phi:.3g}, "
                     f"Haff's τ {pred.tau:.3g}): the theory is of a gas, φ < "
                     f"{GAS_AREA_FRACTION}")
        return {}
    times = temperature.time - temperature.time[0]
    theory = Cooling(cooling.t_from, cooling.t_to).compute(temperature.time,
                                                          pred.temperature(times))
    if theory.haff_tau is None:
        return {"haff_tau_start_theory": pred.tau}
    return {"haff_tau_start_theory": pred.tau, "haff_tau_theory": theory.haff_tau,
            "haff_tau_over_theory": cooling.haff_tau / theory.haff_tau,
            "theory_area_fraction": pred.area_fraction(t0),
            "theory": f"inelastic hard disks, Enskog (Haff 1983; Jenkins & Mancini 1987 contact "
                      f"values; {assumed}): granmd/analysis/kinetic_theory.py"}


def clogging_section(run: RunFile, analysis: FileAnalysis, t_from, t_to, clog_time,
                     notes: list[str]) -> dict:
    """The ``clogging`` section of a silo file with an exit log (granmd.analysis.clogging), and
    the unclogging blasts when the run had them."""
    from granmd.analysis.clogging import Clogging, exit_times

    times, lo, hi = exit_times(run, t_from, t_to)
    clog = analysis.clogging = Clogging(clog_time).compute(times, lo, hi)
    out = clog.as_dict()
    out["blasts"] = None
    if run.has_events("unclog"):
        ev = run.events("unclog")
        keep = np.ones(ev["step"].shape, bool)
        clock = run.observable("temperature")
        when = np.interp(ev["step"].astype(float), clock.step.astype(float), clock.time)
        keep &= (when >= lo) & (when <= hi)
        after = run.parameter("silo.unclog_after")
        out["blasts"] = {"unclog_after": after,
                         "blasts": run.group_attrs(layout.COUNTERS).get("unclog_blasts"),
                         "blasts_with_grains": int(np.unique(ev["step"][keep]).size),
                         "grains_kicked": int(np.count_nonzero(keep)),
                         "energy": float(ev["energy"][keep].sum())}
        if after is not None and float(after) < clog.clog_time:
            notes.append(f"clogging: silo.unclog_after = {float(after):g} is shorter than the "
                         f"clog time {clog.clog_time:g}: an arch a blast broke is shorter than a "
                         f"clog and its avalanches merge; use --clog-time ≤ {float(after):g}")
    if clog.tail["samples"] < 5:
        notes.append(f"clogging: {clog.sizes.size} complete avalanche(s): too few for the "
                     f"exponential-tail fit")
    return out


def _shear(run: RunFile, analysis: FileAnalysis, t_from, t_to, notes: list) -> dict | None:
    """The ``shear`` section of a sheared run (granmd.analysis.rheology); None otherwise."""
    from granmd.analysis.rheology import ShearRheology, is_sheared

    if not is_sheared(run):
        return None
    notes.append("velocity: the histograms are of the lab-frame velocities, the shear profile "
                 "included; the shear section has the granular temperature about it")
    analysis.shear = ShearRheology(t_from, t_to).compute(run)
    notes.extend(analysis.shear.notes)
    return analysis.shear.as_dict()


def _drum(run: RunFile, analysis: FileAnalysis, t_from, t_to, notes: list) -> dict | None:
    """The ``drum`` section of a rotating-drum run (granmd.analysis.drum); None otherwise."""
    from granmd.analysis.drum import DrumFlow, is_drum

    if not is_drum(run):
        return None
    try:
        analysis.drum = DrumFlow(t_from, t_to).compute(run)
    except InputFileError as err:  # (a window too short for it: the rest is analysed)
        notes.append(f"drum: no analysis ({err})")
        return None
    notes.extend(analysis.drum.notes)
    return analysis.drum.as_dict()


def _overlaps(run: RunFile, t_from, t_to, notes: list) -> dict | None:
    """How squeezed the contacts of the window's last frame are (granmd.analysis.overlap), and
    the note when they are squeezed past a few per cent; None without a frame."""
    from granmd.analysis.overlap import contact_overlaps, overlap_note

    indices = run.frame_indices(t_from, t_to)
    if indices.size == 0:
        return None
    t, _, x, _ = run.frame(int(indices[-1]))
    found = contact_overlaps(x, run.diameters(), run.box, run.periodic)
    note = overlap_note(found, t, run.is_silo)
    if note:
        notes.append(note)
    return {"time": t, **found.as_dict()}


def analyse_file(path, t_from: float | None = None, t_to: float | None = None,
                 clog_time: float | None = None, clogging: bool = False) -> FileAnalysis:
    """Analyse one output file in the window [t_from, t_to] (whole run when None). A silo file
    with an exit log also gets its clogging statistics (clogs of at least ``clog_time``,
    default :data:`granmd.analysis.clogging.DEFAULT_CLOG_TIME`); ``clogging`` (or a
    ``clog_time``) asks for them: a file that has none is then an InputFileError."""
    from granmd.analysis.clogging import DEFAULT_CLOG_TIME, check_clog_time

    clog_time = check_clog_time(DEFAULT_CLOG_TIME if clog_time is None else clog_time)
    asked = clogging
    analysis = FileAnalysis(str(path))
    notes: list[str] = []
    with RunFile(path) as run:
        if asked and not run.drains:
            raise InputFileError(f"{path}: clogging statistics asked for a periodic run (not a "
                                 f"silo scene: silo.enabled is false, no [[sinks]])")
        if asked and not run.has_events("exit"):
            raise InputFileError(f"{path}: clogging statistics asked for, but the file has no "
                                 f"exit log (/granmd/events/exit; written by granmd since the "
                                 f"clogging analysis)")
        if run.partial:
            notes.append(f"partial file: the run did not finish (status '{run.status}'); "
                         f"analysing what was written")
        if not run.has_observable("temperature") or len(run.observable("temperature")) == 0:
            raise InputFileError(f"{path}: nothing to analyse (no temperature samples written)")
        temperature = run.observable("temperature").window(t_from, t_to)
        if len(temperature) == 0:
            raise InputFileError(f"{path}: no samples between t = {t_from} and t = {t_to}")
        analysis.budget = EnergyBudget(t_from, t_to).compute(run)
        analysis.polydisperse, analysis.aperture_unit = run.polydisperse, run.aperture_unit
        result = {"file": str(path), "status": run.status, "partial": run.partial,
                  "notes": notes, "summary": _summary(run, analysis.budget)}
        result["velocity"] = _velocity(run, analysis, t_from, t_to, notes)
        driven = [name for name in ("kicks", "silo", "shear")
                  if run.parameter(f"{name}.enabled", False)]
        analysis.cooling = Cooling(t_from, t_to, fit_haff=not driven).compute(
            temperature.time, temperature.value)
        if driven:
            notes.append(f"temperature: no Haff fit (the scene is driven: {', '.join(driven)})")
        elif analysis.cooling.haff_tau is None:
            notes.append("temperature: no Haff fit (T does not decay in the window)")
        result["temperature"] = analysis.cooling.as_dict()
        if not driven and analysis.cooling.haff_tau is not None:
            result["temperature"].update(haff_theory(run, analysis.cooling, temperature, notes))
        result["silo"] = None
        if run.drains:
            if run.polydisperse:
                notes.append(aperture_note(run))
            try:
                analysis.flow = silo_flow(run, t_from, t_to)
                result["silo"] = {"aperture": run.aperture, **analysis.flow.as_dict()}
            except InputFileError as err:
                notes.append(str(err))
        result["shear"] = _shear(run, analysis, t_from, t_to, notes)
        result["drum"] = _drum(run, analysis, t_from, t_to, notes)
        result["overlaps"] = _overlaps(run, t_from, t_to, notes)
        result["clogging"] = None
        if run.drains and run.has_events("exit"):
            try:
                result["clogging"] = clogging_section(run, analysis, t_from, t_to, clog_time,
                                                      notes)
            except InputFileError as err:
                if asked:
                    raise
                notes.append(str(err))
        elif run.drains:
            notes.append("clogging: no exit log in the file (written by granmd since the "
                         "clogging analysis)")
    analysis.result = finite_or_none(result)
    return analysis
