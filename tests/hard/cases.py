"""The hard cases of issue 6, each a function that runs granmd and returns what happened.

The tests in this directory assert on these outcomes; ``scripts/hard_cases.py`` runs every one
(the slow ones too) and prints the table in docs/hard_cases.md. Keeping one definition of each
case means the table shows exactly what the tests check.

Energy error, as reported: for γ = 0 the largest |E(t) − E(0)| / E(0) over every observation;
with damping, kicks, gravity or re-feeds the same for the budget
B = E + U_grav + W_dissipated − E_kicks + E_safeguard − E_refeed (``granmd.io.layout.BUDGET_SIGNS``),
divided by the largest |E| + |U_grav| the run reached.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field

import h5py
import numpy as np
from scipy.spatial import cKDTree

from granmd import config
from granmd.engine import Status
from granmd.io import layout
from granmd.effects.lj import shifted_force_energy, shifted_force_force
from granmd.errors import GranmdError
from granmd.simulation import Simulation
from rows import COLUMNS, wide

#: Columns of the rows a Tally reads (``conftest.COLUMNS``) by name.
COL = {name: i for i, name in enumerate(COLUMNS)}
#: Budget terms and their signs, as columns of the observables rows.
BUDGET = [(COL[name], sign) for name, sign in layout.BUDGET_SIGNS.items()]


@dataclass
class Outcome:
    """What one case did: a phrase for the table, its energy error, wall time and details."""

    case: str
    action: str = ""
    energy_error: float | None = None
    wall: float = 0.0
    data: dict = field(default_factory=dict)


def scene(*overrides):
    return config.load_scene(None, list(overrides))


# --- running a simulation and reducing its observables ------------------------------------------
class Tally:
    """Running reductions over observables rows: energy and budget extremes, no kept rows."""

    def __init__(self, keep=()):
        self.keep = [COL[name] for name in keep]
        self.kept: list[np.ndarray] = []
        self.u_max = 0.0
        self.rows = 0
        self.e0 = self.b0 = None
        self.e_max_dev = 0.0
        self.b_max_dev = 0.0
        self.e_max = -math.inf
        self.scale = 0.0
        self.finite = True
        self.last = None
        self.first = None

    def add(self, obs: np.ndarray) -> None:
        if not len(obs):
            return
        self.finite &= bool(np.isfinite(obs).all())
        e = obs[:, COL["total_energy"]]
        b = e.copy()
        for c, sign in BUDGET:
            b += sign * obs[:, c]
        if self.e0 is None:
            self.e0, self.b0, self.first = e[0], b[0], obs[0].copy()
        self.e_max_dev = max(self.e_max_dev, float(np.abs(e - self.e0).max()))
        self.b_max_dev = max(self.b_max_dev, float(np.abs(b - self.b0).max()))
        self.e_max = max(self.e_max, float(e.max()))
        self.scale = max(self.scale, float((np.abs(e) + np.abs(obs[:, COL["gravitational_energy"]])).max()))
        self.u_max = max(self.u_max, float(obs[:, COL["potential_energy"]].max()))
        if self.keep:
            self.kept.append(obs[:, self.keep].copy())
        self.rows += len(obs)
        self.last = obs[-1].copy()

    def column(self, k: int) -> np.ndarray:
        """The k-th kept column over every row."""
        return np.concatenate([rows[:, k] for rows in self.kept])

    @property
    def energy_error(self) -> float:
        """|E − E0| / E0 (conservative scenes)."""
        return self.e_max_dev / abs(self.e0)

    @property
    def budget_error(self) -> float:
        """|B − B0| / max(|E| + |U_grav|) (any scene)."""
        return self.b_max_dev / self.scale


def run(sim: Simulation, end: int, every: int = 0, visit=None, tally: Tally | None = None,
        frames=None) -> int:
    """Start ``sim`` (if not started) and advance it to step ``end``.

    Stops also at each multiple of ``every`` (> 0) and calls ``visit(sim)`` there; every
    observables row goes to ``tally``, every frame chunk to ``frames(step, time, x, v)``.
    Returns the last status: END, STOP_TEMPERATURE or a fault."""
    tally = tally if tally is not None else Tally()
    if sim.initial_temperature is None:
        sim.start()
        tally.add(wide(sim, sim.take_observables()))
        if frames is not None:
            frames(*sim.take_frames())
        else:
            sim.take_frames()
        if visit is not None:
            visit(sim)

    def drained(batch):
        tally.add(wide(sim, batch.rows))
        if frames is not None:
            frames(*batch.frames)

    status = Status.END
    while sim.step < end:
        target = end if every <= 0 else min(end, (sim.step // every + 1) * every)
        status = sim.run_until(target, drained)
        if status == Status.STOP_TEMPERATURE or status.is_fault:
            return status
        if visit is not None and every > 0 and sim.step % every == 0:
            visit(sim)
    return status


# --- checks shared by several cases -------------------------------------------------------------
def _tree(x: np.ndarray, lx: float, ly: float, periodic: bool) -> cKDTree:
    if periodic:
        return cKDTree(np.mod(x, [lx, ly]), boxsize=[lx, ly])
    return cKDTree(x)


def close_pairs(x: np.ndarray, lx: float, ly: float, periodic: bool, r: float) -> np.ndarray:
    """Every pair (i, j), i < j, closer than ``r`` (minimum image when periodic), by a k-d tree
    that knows nothing of granmd's cell list."""
    pairs = _tree(x, lx, ly, periodic).query_pairs(r, output_type="ndarray")
    return np.sort(pairs, axis=1) if len(pairs) else np.zeros((0, 2), np.int64)


def closest_distance(x: np.ndarray, lx: float, ly: float, periodic: bool) -> float:
    """The distance of the closest pair."""
    d, _ = _tree(x, lx, ly, periodic).query(np.mod(x, [lx, ly]) if periodic else x, k=2)
    return float(d[:, 1].min())


def displacements(x, i, j, lx, ly, periodic):
    d = x[i] - x[j]
    if periodic:
        d[:, 0] -= lx * np.rint(d[:, 0] / lx)
        d[:, 1] -= ly * np.rint(d[:, 1] / ly)
    return d


def missed_pairs(sim: Simulation) -> int:
    """Pairs closer than r_c (brute force) that the kernel's current neighbour list lacks.

    Pair (i, j), i < j, is listed when j is in row i, ``nbr[i, :nnb[i]]`` (rows hold the
    neighbours j > i)."""
    sc = sim.scene
    pairs = close_pairs(sim.x, sc.system.lx, sc.system.ly, not sc.silo.enabled, sc.cutoff)
    missed = 0
    for a, b in pairs:
        i, j = min(a, b), max(a, b)
        if j not in sim.nbr[i, :sim.nnb[i]]:
            missed += 1
    return missed


def brute_force(sim: Simulation) -> np.ndarray:
    """F(n) from every pair (no list), with the damping at v(n−½) = v(n) − ½dt·F(n) as the kernel
    evaluated it; the kernel's sim.f is F(n) after a completed step."""
    sc = sim.scene
    periodic = not sc.silo.enabled
    lx, ly = sc.system.lx, sc.system.ly
    dt = sim.accumulator("dt_current")  # the step just taken, when the limits left dt unchanged
    v_half = sim.v - 0.5 * dt * sim.f
    pairs = close_pairs(sim.x, lx, ly, periodic, sc.cutoff)
    i, j = pairs[:, 0], pairs[:, 1]
    d = displacements(sim.x, i, j, lx, ly, periodic)
    r = np.hypot(d[:, 0], d[:, 1])
    fr = shifted_force_force(r, sc.cutoff)[:, None] * d / r[:, None]
    gamma = sc.dynamics.damping
    if gamma > 0:
        dv = v_half[i] - v_half[j]
        fr += (-gamma * np.einsum("ij,ij->i", dv, d) / r**2)[:, None] * d
    f = np.zeros_like(sim.x)
    np.add.at(f, i, fr)
    np.add.at(f, j, -fr)
    if sc.silo.enabled:
        f[:, 1] -= sc.silo.gravity
    return f


def file_report(path: str) -> dict:
    """Every floating-point dataset and attribute of an output file: which hold non-finite values."""
    bad: list[str] = []
    checked = 0
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            nonlocal checked
            for key, val in obj.attrs.items():
                a = np.asarray(val)
                if a.dtype.kind in "fc":
                    checked += 1
                    if not np.isfinite(a).all():
                        bad.append(f"{name}@{key}")
            if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "fc":
                checked += 1
                if not np.isfinite(obj[()]).all():
                    bad.append(name)

        f.visititems(visit)
        status = f[layout.SUMMARY].attrs["status"]
        status = status.decode() if isinstance(status, bytes) else str(status)
        fault = f[layout.SUMMARY].attrs.get("fault", "")
        fault = fault.decode() if isinstance(fault, bytes) else str(fault)
        frames = f[layout.POSITION + "/value"].shape[0]
        frame_steps = f[layout.POSITION + "/step"][()]
        vmax = float(np.abs(f[layout.VELOCITY + "/value"][()]).max())
        summary = {k: v for k, v in f[layout.SUMMARY].attrs.items()}
    return {"non_finite": bad, "checked": checked, "status": status, "fault": fault,
            "frames": frames, "frame_steps": frame_steps, "vmax": vmax, "summary": summary}


def empty_scene(workdir: str) -> str:
    """An empty scene file (every key at its default) for ``granmd run`` with ``--set``s."""
    path = os.path.join(workdir, "empty.toml")
    open(path, "w").close()
    return path


def cli(args: list[str], cwd: str) -> subprocess.CompletedProcess:
    """``python -m granmd ...`` in ``cwd``; stdout and stderr captured as text."""
    env = dict(os.environ)
    return subprocess.run([sys.executable, "-m", "granmd", *args], cwd=cwd, capture_output=True,
                          text=True, env=env, timeout=600)


# --- 1. head-on pair at KE 1000 each, γ = 0 -----------------------------------------------------
def head_on(adaptive: bool, dt: float = 0.001, ke: float = 1000.0) -> Outcome:
    """Two grains 3σ apart in a 30σ box approach head on, each at KE ``ke``; run until they are
    3σ apart again (one collision, before either meets the other's periodic image)."""
    t0 = time.perf_counter()
    sc = scene("system.n_particles=2", "system.lx=30", "system.ly=30", "dynamics.damping=0",
               f"dynamics.dt={dt}", f"dynamics.adaptive={str(adaptive).lower()}",
               f"system.initial_ke={ke}", "output.steps_per_display=1")
    sim = Simulation(sc, threads=1)
    v0 = math.sqrt(2.0 * ke)
    flight = {"dev": 0.0, "samples": 0, "contact": False, "dts": []}

    def frames(step, t, x, v):
        # before first contact grain 0 flies freely: x = 13.5 + v0·t exactly if t is the sum of
        # the steps taken (velocity Verlet is exact for a free particle)
        for k in range(len(step)):
            gap = x[k, 1, 0] - x[k, 0, 0]
            if gap < sc.cutoff:
                flight["contact"] = True
            if not flight["contact"]:
                flight["dev"] = max(flight["dev"], abs(x[k, 0, 0] - (13.5 + v0 * t[k])))
                flight["samples"] += 1
        flight["dts"].append(np.diff(t))

    sim.x[:] = [[15.0 - 1.5, 15.0], [15.0 + 1.5, 15.0]]
    sim.v[:] = [[v0, 0.0], [-v0, 0.0]]
    tally = Tally()
    status = Status.END
    step_cap = 10_000_000
    # the pair is apart again when the gap is back to 3σ and opening (velocities exchanged)
    while True:
        status = run(sim, sim.step + 50, tally=tally, frames=frames)
        gap = abs(sim.x[1, 0] - sim.x[0, 0])
        if status.is_fault or sim.step > step_cap:
            break
        if sim.v[0, 0] < 0.0 and gap >= 3.0:
            break
    slowed = sim.counter("slowed_steps") if adaptive else 0
    err = tally.energy_error
    # closest approach of a head-on pair with 2·ke in the centre-of-mass frame: U_sf(r) = 2·ke
    rs = np.linspace(0.3, sc.cutoff, 200001)
    r_min = float(rs[np.argmin(np.abs(shifted_force_energy(rs, sc.cutoff) - 2.0 * ke))])
    return Outcome(
        "head-on pair, KE 1000 each, γ = 0" + (", adaptive" if adaptive else f", fixed dt = {dt:g}"),
        energy_error=err, wall=time.perf_counter() - t0,
        data={"status": status, "steps": sim.step, "time": sim.time, "slowed": slowed,
              "u_max": tally.u_max, "v_after": sim.v.copy(), "v0": v0, "r_min": r_min,
              "after_error": abs(tally.last[COL["total_energy"]] - tally.e0) / tally.e0,
              "free_flight_dev": flight["dev"], "free_flight_samples": flight["samples"],
              "dts": np.concatenate(flight["dts"]),
              "finite": tally.finite and bool(np.isfinite(sim.x).all())})


# --- 2. random start at area fraction 0.8 ---------------------------------------------------------
def dense_start(steps: int = 10_000) -> Outcome:
    """N = 324 in 20 × 20 (area fraction 0.8015): random insertion cannot reach it, the start is the
    jittered lattice; default damping and dt."""
    t0 = time.perf_counter()
    sc = scene("system.n_particles=324", "output.steps_per_display=1000")
    sim = Simulation(sc, threads=1)
    start_min = closest_distance(sim.x, 20.0, 20.0, True)
    tally = Tally()
    closest = [math.inf]

    def visit(s):
        closest[0] = min(closest[0], closest_distance(s.x, 20.0, 20.0, True))

    status = run(sim, steps, every=100, visit=visit, tally=tally)
    return Outcome("random start at area fraction 0.80 (N = 324)",
                   energy_error=tally.budget_error, wall=time.perf_counter() - t0,
                   data={"status": status, "steps": sim.step, "placement": sim.initial.placement,
                         "note": sim.initial.note, "area_fraction": sc.area_fraction,
                         "start_min": start_min, "closest": closest[0], "cutoff": sc.cutoff,
                         "e0": tally.e0, "e_max": tally.e_max, "finite": tally.finite,
                         "missed": missed_pairs(sim)})


# --- 3. N = 4 096 at area fraction 0.7 ----------------------------------------------------------
def big_dense(steps: int = 100_000, n: int = 4096, every: int = 10_000) -> Outcome:
    """N grains at area fraction 0.70 (lattice start), default damping and dt, observables every
    100 steps; the list is checked against brute force every ``every`` steps."""
    t0 = time.perf_counter()
    rc = config.TWO_SIXTH
    side = math.sqrt(n * math.pi * rc * rc / 4.0 / 0.7)
    sc = scene(f"system.n_particles={n}", f"system.lx={side:.6f}", f"system.ly={side:.6f}",
               "output.steps_per_display=100000", "output.observables_every=100")
    sim = Simulation(sc, threads=1)
    tally = Tally()
    missed = [0]
    checks = [0]

    def visit(s):
        missed[0] += missed_pairs(s)
        checks[0] += 1

    status = run(sim, steps, every=every, visit=visit, tally=tally)
    return Outcome(f"N = {n}, area fraction 0.70, {steps:.0e} steps".replace("e+0", "e"),
                   energy_error=tally.budget_error, wall=time.perf_counter() - t0,
                   data={"status": status, "steps": sim.step, "area_fraction": sc.area_fraction,
                         "placement": sim.initial.placement, "e0": tally.e0,
                         "e_max": tally.e_max, "finite": tally.finite, "missed": missed[0],
                         "checks": checks[0]})


# --- 4. γ = 1000 with the default dt -------------------------------------------------------------
def large_damping(steps: int = 5_000, gamma: float = 1000.0) -> Outcome:
    """γ = 1000 at the default dt = 0.001 is refused; the refusal names a dt. The largest dt
    validation accepts, 1/(6γ) (``config.MAX_GAMMA_DT``), is then run on the dense lattice of
    case 2 (most grains touching six others: the Gershgorin bound's worst case)."""
    t0 = time.perf_counter()
    refusal = ""
    try:
        scene(f"dynamics.damping={gamma}")
    except GranmdError as err:
        refusal = str(err)
    named = float(refusal.rsplit("dynamics.dt ≤", 1)[1].strip()) if "dynamics.dt ≤" in refusal else None
    named_accepted = None
    if named is not None:
        try:
            scene(f"dynamics.damping={gamma}", f"dynamics.dt={named}")
            named_accepted = True
        except GranmdError:
            named_accepted = False
    dt = config.MAX_GAMMA_DT / gamma * (1.0 - 1e-9)

    def sc_overrides(gamma):
        damping = [f"dynamics.damping={gamma}", f"dynamics.dt={dt!r}"] if gamma else []
        return damping + ["system.n_particles=324", "output.steps_per_display=100000"]

    sc = scene(*sc_overrides(gamma))
    sim = Simulation(sc, threads=1)
    tally = Tally(keep=("total_energy",))
    status = run(sim, steps, tally=tally)
    e = tally.column(0)
    # the refused scene itself, validation bypassed: γ set in the kernel's numbers at dt = 0.001
    forced = Simulation(scene(*sc_overrides(gamma=None)), threads=1)
    forced.set_param("gamma", gamma)
    forced_tally = Tally()
    forced_status = run(forced, steps, tally=forced_tally)
    return Outcome(f"γ = {gamma:g} at the default dt", energy_error=tally.budget_error,
                   wall=time.perf_counter() - t0,
                   data={"refusal": refusal, "named_dt": named, "named_accepted": named_accepted,
                         "dt_run": dt, "status": status, "steps": sim.step, "e0": tally.e0,
                         "e_max": tally.e_max, "e_final": float(e[-1]),
                         "largest_rise": float(np.diff(e).max()), "finite": tally.finite,
                         "forced_status": forced_status, "forced_step": forced.step,
                         "forced_e_max": forced_tally.e_max})


# --- 5. silo: clogging and flood ------------------------------------------------------------------
def silo(aperture: float, steps: int = 100_000, lx: float = 20.0) -> Outcome:
    """The default silo (N = 64, γ = 100, g = 1) with ``aperture`` grain diameters in a box ``lx``
    wide; every frame is checked: all grains inside the box, each re-fed grain at least r_c from
    every other, the number of re-fed grains in each step equal to the growth of ``exited``."""
    t0 = time.perf_counter()
    sc = scene("silo.enabled=true", f"silo.aperture={aperture}", f"system.lx={lx}",
               "output.steps_per_display=1", "output.flush_every=4096")
    sim = Simulation(sc, threads=1)
    ly = sc.system.ly
    stats = {"outside": 0, "refed": 0, "overlaps": 0, "closest_refeed": math.inf,
             "non_finite": 0, "frames": 0}
    refed_at: dict[int, int] = {}
    prev: list[np.ndarray] = []

    def frames(step, t, x, v):
        if not len(step):
            return
        stats["frames"] += len(step)
        stats["non_finite"] += int((~np.isfinite(x)).sum() + (~np.isfinite(v)).sum())
        stats["outside"] += int(((x[..., 0] < 0) | (x[..., 0] > lx) | (x[..., 1] < 0)
                                 | (x[..., 1] > ly)).any(axis=1).sum())
        seq = np.concatenate([prev[-1][None], x]) if prev else x
        steps_of = step if prev else step[1:]  # the step each frame-to-frame change ends at
        # a re-fed grain jumps up by far more than any grain moves in one step
        jumps = np.diff(seq[..., 1], axis=0) > 0.25 * ly
        for k in np.nonzero(jumps.any(axis=1))[0]:
            frame = seq[k + 1]
            refed_at[int(steps_of[k])] = int(jumps[k].sum())
            for i in np.nonzero(jumps[k])[0]:
                d = np.hypot(*(frame - frame[i]).T)
                d[i] = np.inf
                stats["closest_refeed"] = min(stats["closest_refeed"], float(d.min()))
                stats["overlaps"] += int(d.min() < sc.cutoff)
        stats["refed"] += int(jumps.sum())
        prev[:] = [x[-1].copy()]

    tally = Tally(keep=("step", "silo_count", "exited"))
    status = run(sim, steps, tally=tally, frames=frames)
    obs_step, count, exited = tally.column(0), tally.column(1), tally.column(2)
    growth = np.diff(exited)
    # per step: the grains seen re-fed in the frames against the growth of `exited`
    stats["mismatch"] = int(sum(refed_at.get(int(s), 0) != g for s, g in zip(obs_step[1:], growth)))
    exited_final = int(exited[-1])
    half = len(exited) // 2
    late = int(exited[-1] - exited[half])
    return Outcome(f"silo, aperture {aperture:g} (Lx = {lx:g}), {steps:.0e} steps".replace("e+0", "e"),
                   energy_error=tally.budget_error, wall=time.perf_counter() - t0,
                   data={"status": status, "steps": sim.step, "exited": exited_final,
                         "count_is_minus_exited": bool(np.array_equal(count, -exited)),
                         "exited_monotone": bool((growth >= 0).all()),
                         "exited_second_half": late, "finite": tally.finite,
                         "cutoff": sc.cutoff, **stats})


# --- 6. kicks with desired_ke = 10^4 -------------------------------------------------------------
def read_budget(path: str) -> tuple[float, int]:
    """(budget error, rows) of an output file's observables (definition in the module docstring)."""
    with h5py.File(path, "r") as f:
        obs = f[layout.OBSERVABLES]
        e = obs["total_energy/value"][()]
        b = e.copy()
        for name, sign in layout.BUDGET_SIGNS.items():
            if name in obs:
                b += sign * obs[name + "/value"][()]
        ug = obs["gravitational_energy/value"][()] if "gravitational_energy" in obs else 0.0
    return float(np.abs(b - b[0]).max() / (np.abs(e) + np.abs(ug)).max()), len(e)


def kicks(workdir: str, adaptive: bool, steps: int = 20_000, desired_ke: float = 1e4) -> Outcome:
    """The default scene with kicks at ``desired_ke`` (a kicked grain moves ≈ 0.14σ in one
    default step), run by the runner to a file."""
    from granmd.run.runner import Run

    t0 = time.perf_counter()
    out = os.path.join(workdir, f"kicks_{'adaptive' if adaptive else 'fixed'}.h5")
    sc = scene("kicks.enabled=true", f"kicks.desired_ke={desired_ke}", f"run.steps={steps}",
               f"dynamics.adaptive={str(adaptive).lower()}", "output.steps_per_display=1000",
               f"output.path='{out}'")
    label = (f"kicks, desired_ke = {desired_ke:.0e}".replace("e+0", "e")
             + (", adaptive" if adaptive else ""))
    try:
        result = Run(sc, quiet=True, force=True).execute()
    except GranmdError as err:
        return Outcome(label, wall=time.perf_counter() - t0,
                       data={"status": "refused", "exit_code": err.exit_code, "message": str(err),
                             "file_left": os.path.exists(out)})
    err, rows = read_budget(out)
    s = result.summary
    return Outcome(label, energy_error=err, wall=time.perf_counter() - t0,
                   data={"status": result.status, "exit_code": result.exit_code,
                         "message": result.message, "steps": s["steps"], "time": s["time"],
                         "temperature": s["final_temperature"], "rows": rows,
                         "counters": result.extra.get("counters", {}), **file_report(out)})


# --- 7. overlapping initial.file --------------------------------------------------------------------
def write_start(path: str, x: np.ndarray, v: np.ndarray, box=(20.0, 20.0)) -> None:
    with h5py.File(path, "w") as f:
        f[layout.POSITION + "/value"] = x[None]
        f[layout.VELOCITY + "/value"] = v[None]
        f[layout.BOX + "/edges"] = np.asarray(box, dtype=float)


def overlapping_file(workdir: str, distance: float = 0.5) -> Outcome:
    """A 64-grain start (a valid lattice) whose grains 0 and 1 are ``distance`` apart, run by
    the CLI: refused, with no output file left."""
    t0 = time.perf_counter()
    g = (np.arange(8) + 0.5) * 2.5
    x = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2).copy()
    x[1] = x[0] + [distance, 0.0]
    v = np.zeros_like(x)
    start = os.path.join(workdir, f"start_{distance:g}.h5")
    out = os.path.join(workdir, f"out_{distance:g}.h5")
    write_start(start, x, v)
    toml = os.path.join(workdir, "scene.toml")
    with open(toml, "w") as fh:
        fh.write(f"[initial]\nfile = '{start}'\n[run]\nsteps = 2000\n[dynamics]\ndamping = 0\n")
    p = cli(["run", toml, "-q", "-o", out], workdir)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    out_data = {"exit_code": p.returncode, "stderr_lines": lines, "output_exists": os.path.exists(out),
                "start": start, "out": out}
    if p.returncode == 0:
        out_data.update(file_report(out))
        with h5py.File(out, "r") as f:
            e = f[layout.observable("total_energy") + "/value"][()]
        err = float(np.abs(e - e[0]).max() / abs(e[0]))
    else:
        err = None
    return Outcome(f"initial.file with a pair at {distance:g}σ", energy_error=err,
                   wall=time.perf_counter() - t0, data=out_data)


def coincident_large(workdir: str, n: int = 20_001) -> Outcome:
    """An initial.file of N = 20 001 grains (a lattice in 200 × 200) whose grains 0 and 1 are
    1e-25σ apart, run by the CLI for 10 steps."""
    t0 = time.perf_counter()
    g = np.arange(142) * 1.4 + 0.5
    x = np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)[:n].copy()
    x[0] = [1e-25, 0.5]
    x[1] = [2e-25, 0.5]
    start = os.path.join(workdir, "big_start.h5")
    write_start(start, x, np.zeros_like(x), box=(200.0, 200.0))
    out = os.path.join(workdir, "big_out.h5")
    p = cli(["run", empty_scene(workdir), "-q", "--force", "-o", out, "--set",
             f"system.n_particles={n}", "--set", "system.lx=200", "--set", "system.ly=200",
             "--set", f"initial.file='{start}'", "--set", "run.steps=10",
             "--set", "dynamics.damping=0"], workdir)
    data = {"exit_code": p.returncode,
            "stderr_lines": [ln for ln in p.stderr.splitlines() if ln.strip()]}
    if os.path.exists(out):
        data.update(file_report(out))
    return Outcome(f"initial.file, N = {n}, two grains 1e-25σ apart", wall=time.perf_counter() - t0,
                   data=data)


# --- 8. 10^6 steps of the default scene ------------------------------------------------------------
def default_long(steps: int = 1_000_000, every: int = 997, overrides=()) -> Outcome:
    """The default scene (observables every step, as by default); every ``every`` steps (997: prime,
    so the samples fall at every phase of the list's 10-step schedule) the neighbour list is checked
    against brute force and the kernel's forces against a list-free evaluation."""
    t0 = time.perf_counter()
    sc = scene("output.steps_per_display=100000", *overrides)
    sim = Simulation(sc, threads=1)
    tally = Tally()
    worst = {"missed": 0, "checks": 0, "force_dev": 0.0, "non_finite_state": 0}

    def visit(s):
        worst["checks"] += 1
        worst["missed"] += missed_pairs(s)
        if s.step > 0:
            f = brute_force(s)
            scale = max(float(np.abs(f).max()), 1.0)
            worst["force_dev"] = max(worst["force_dev"], float(np.abs(s.f - f).max()) / scale)
        worst["non_finite_state"] += int((~np.isfinite(s.x)).sum() + (~np.isfinite(s.v)).sum())

    status = run(sim, steps, every=every, visit=visit, tally=tally)
    return Outcome(f"default scene, {steps:.0e} steps".replace("e+0", "e"),
                   energy_error=tally.budget_error, wall=time.perf_counter() - t0,
                   data={"status": status, "steps": sim.step, "e0": tally.e0, "e_max": tally.e_max,
                         "finite": tally.finite, "rows": tally.rows,
                         "t_final": float(tally.last[COL["temperature"]]), **worst})


# --- 9. an exploding scene through the CLI ----------------------------------------------------------
def explode(workdir: str, extra=(), refuse: bool = False) -> Outcome:
    """dt = 0.05 at KE 1000, γ = 0 (grains jump 2.2σ a step): the resolution check refuses it
    (``refuse``); with the check off the runtime guards must stop it, exit 3, and leave a file
    with only finite values."""
    t0 = time.perf_counter()
    toml = os.path.join(workdir, "explode.toml")
    out = os.path.join(workdir, "explode.h5")
    with open(toml, "w") as fh:
        fh.write("[system]\ninitial_ke = 1000.0\n[dynamics]\ndamping = 0.0\ndt = 0.05\n"
                 "[run]\nsteps = 2000\n"
                 + ("" if refuse else "[guards]\ncollision_resolution = 0.0\n"))
    args = ["run", toml, "-q", "--force", "-o", out]
    for item in extra:
        args += ["--set", item]
    p = cli(args, workdir)
    lines = [ln for ln in p.stderr.splitlines() if ln.strip()]
    data = {"exit_code": p.returncode, "stderr_lines": lines, "out": out}
    if os.path.exists(out):
        data.update(file_report(out))
    label = "dt = 0.05 at KE 1000 (exploding)" + (f", {', '.join(extra)}" if extra else "")
    return Outcome(label, wall=time.perf_counter() - t0, data=data)
