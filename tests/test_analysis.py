"""Analysis objects on synthetic data of known answer, and ``granmd analyze`` on synthetic files.

Tolerances: a histogram of M samples fixes σ to a relative standard error 1/√(2M); with
M = 2·10⁵ that is 0.16 %, so the 2 % of issue 4 is a > 10-standard-error margin. Noise-free inputs
(binned exactly from the CDF, or an exact Haff curve) must be recovered to fit precision.
"""

from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from scipy.stats import norm

from granmd.io import layout
from granmd.analysis.beverloo import BeverlooFit, beverloo
from granmd.analysis.budget import EnergyBudget
from granmd.analysis.cooling import Cooling, haff
from granmd.analysis.flow import SiloFlow
from granmd.analysis.gaussian import GaussianFit
from granmd.analysis.maxwell import MaxwellBoltzmann2D
from granmd.analysis.sizes import GrainSizes
from granmd.io.reader import RunFile
from granmd.analysis.report import analyse_file
from granmd.errors import InputFileError
from synthetic import TWO_SIXTH, add_sizes, real_run, write_run


def _cli(*args):
    from granmd.cli import main

    return CliRunner().invoke(main, list(args))


# -- Gaussian fits -----------------------------------------------------------------------------
def test_gaussian_recovers_sigma_of_sampled_histogram_within_2_percent():
    rng = np.random.default_rng(4)
    sigma, mean = 0.7, 0.3
    edges = np.linspace(-4, 4, 81)
    counts = np.histogram(rng.normal(mean, sigma, 200_000), edges)[0]
    fit = GaussianFit().compute(counts, edges)
    assert fit.sigma == pytest.approx(sigma, rel=0.02)
    assert fit.params["mean"] == pytest.approx(mean, abs=0.02)
    assert fit.w == pytest.approx(2 * fit.sigma)
    assert fit.r2 > 0.99
    assert 0 < fit.errors["sigma"] < 0.01


def test_gaussian_recovers_offset_and_area_of_exact_histogram():
    edges = np.linspace(-5, 5, 201)
    sigma, area, p0 = 1.3, 0.8, 0.02
    # Exact bin averages of p0 + A·N(0, σ): no noise, so only the fit's precision remains.
    exact = p0 * np.diff(edges) + area * np.diff(norm.cdf(edges, 0.0, sigma))
    total = exact.sum()
    fit = GaussianFit().compute(exact, edges)
    # The fit sees the density normalised to unit area over the range.
    assert fit.params["p0"] == pytest.approx(p0 / total, rel=1e-3)
    assert fit.params["A"] == pytest.approx(area / total, rel=1e-3)
    assert fit.sigma == pytest.approx(sigma, rel=1e-3)
    assert fit.r2 == pytest.approx(1.0, abs=1e-8)


def test_gaussian_rejects_too_few_bins():
    with pytest.raises(ValueError, match="four non-empty bins"):
        GaussianFit().compute(np.array([0, 5, 3, 0, 0]), np.arange(6.0))


# -- Maxwell–Boltzmann --------------------------------------------------------------------------
def test_speed_histogram_matches_2d_maxwell_boltzmann_at_its_temperature_only():
    rng = np.random.default_rng(5)
    temperature = 1.7
    v = rng.normal(0.0, math.sqrt(temperature), (200_000, 2))
    edges = np.linspace(0, 8, 81)
    counts = np.histogram(np.hypot(v[:, 0], v[:, 1]), edges)[0]
    good = MaxwellBoltzmann2D(temperature).compute(counts, edges)
    # Multinomial noise of 80 bins and 2·10⁵ samples gives a TV distance of order 0.005.
    assert good.total_variation < 0.02
    assert good.r2 > 0.99
    assert good.mean_speed == pytest.approx(math.sqrt(math.pi * temperature / 2), rel=0.01)
    wrong = MaxwellBoltzmann2D(2 * temperature).compute(counts, edges)
    assert wrong.total_variation > 0.1


# -- cooling ------------------------------------------------------------------------------------
def test_haff_fit_recovers_tau_and_thresholds_of_exact_curve():
    t = np.linspace(0, 20, 2001)
    tau, t0 = 0.8, 2.0
    cooling = Cooling().compute(t, haff(t, t0, tau))
    assert cooling.haff_tau == pytest.approx(tau, rel=1e-6)
    assert cooling.haff_t0 == pytest.approx(t0, rel=1e-6)
    # T = T0/(1 + t/τ)² reaches f·T0 at t = τ(1/√f − 1); linear interpolation on a 0.01 grid.
    assert cooling.t_50pct == pytest.approx(tau * (math.sqrt(2) - 1), abs=1e-4)
    assert cooling.t_10pct == pytest.approx(tau * (math.sqrt(10) - 1), abs=1e-3)
    assert cooling.window[1] == pytest.approx(cooling.t_10pct)


def test_haff_fit_with_noise_and_a_later_window():
    rng = np.random.default_rng(6)
    t = np.linspace(0, 10, 1001)
    temperature = haff(t, 1.0, 0.5) * np.exp(rng.normal(0, 0.02, t.size))
    cooling = Cooling(t_from=1.0, t_to=8.0).compute(t, temperature)
    assert cooling.haff_tau == pytest.approx(0.5, rel=0.03)
    assert cooling.haff_tau_err < 0.02


def test_constant_temperature_reaches_no_threshold_and_gets_no_haff_fit():
    t = np.linspace(0, 5, 100)
    cooling = Cooling().compute(t, np.full(t.size, 3.0))
    assert cooling.t_50pct is None and cooling.t_10pct is None
    assert cooling.haff_tau is None


# -- silo flow and Beverloo ---------------------------------------------------------------------
def test_flow_rate_recovers_slope_after_transient():
    t = np.linspace(0, 50, 5001)
    rate, start = 3.2, 5.0
    count = np.round(1000 - np.where(t < start, 0.0, rate * (t - start)))
    flow = SiloFlow().compute(t, count)
    # Integer counts change the slope by less than 1/(rate·span) per grain.
    assert flow.flow_rate == pytest.approx(rate, rel=0.005)
    assert flow.window[0] > start
    assert flow.r2 > 0.999


def test_flow_rate_from_given_start_and_no_discharge():
    t = np.linspace(0, 10, 101)
    count = np.where(t < 4, 500.0, 500.0 - 10 * (t - 4))
    assert SiloFlow(t_from=4.0).compute(t, count).flow_rate == pytest.approx(10.0, rel=1e-9)
    # From t = 0 the flat start biases the line: the detected transient must be skipped.
    assert SiloFlow(t_from=0.0).compute(t, count).flow_rate < 9.0
    still = SiloFlow().compute(t, np.full(t.size, 500.0))
    assert still.flow_rate == 0.0


def test_grains_drained_counts_the_window_only():
    t = np.linspace(0, 10, 101)
    count = 500.0 - 10 * t  # ten grains leave every τ
    assert SiloFlow().compute(t, count).drained == 100
    assert SiloFlow(t_from=2.0, t_to=6.0).compute(t, count).drained == 40
    assert SiloFlow(t_to=5.0).compute(t, count).drained == 50
    assert SiloFlow(t_from=7.0).compute(t, count).drained == 30


def test_beverloo_recovers_c_and_k_and_exponent():
    d = np.array([3.0, 4, 5, 6, 8, 10, 12])
    c, k = 2.3, 1.4
    exact = BeverlooFit().compute(d, beverloo(d, c, k))
    assert exact.C == pytest.approx(c, rel=1e-6)
    assert exact.k == pytest.approx(k, abs=1e-6)
    assert exact.beta == pytest.approx(1.5, abs=1e-5)
    rng = np.random.default_rng(7)
    w = beverloo(d, c, k) * (1 + rng.normal(0, 0.01, d.size))
    noisy = BeverlooFit().compute(d, w, 0.01 * w)
    assert noisy.C == pytest.approx(c, rel=0.05)
    assert noisy.k == pytest.approx(k, abs=0.15)
    assert abs(noisy.beta - 1.5) < 3 * noisy.beta_err + 0.05


def test_beverloo_needs_three_apertures():
    fit = BeverlooFit().compute([3.0, 5.0], [1.0, 2.0])
    assert fit.C is None and fit.beta is None


# -- reading files ------------------------------------------------------------------------------
def test_energy_budget_conserved_sum(tmp_path):
    path = tmp_path / "cool.h5"
    write_run(path, haff_tau=1.0)
    with RunFile(path) as run:
        budget = EnergyBudget().compute(run)
    assert budget.conserved == pytest.approx(budget.conserved[0], abs=1e-12)
    assert budget.as_dict()["dissipated_work"] > 0


def test_bad_files_give_one_clear_error(tmp_path):
    text = tmp_path / "notes.h5"
    text.write_text("not hdf5")
    with pytest.raises(InputFileError, match="not an HDF5 file"):
        RunFile(text)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as h5:
        h5.create_group("h5md/creator").attrs["name"] = "lammps"
    with pytest.raises(InputFileError, match="not a granmd output file .*'lammps'"):
        RunFile(other)
    with pytest.raises(InputFileError, match="no such file"):
        RunFile(tmp_path / "missing.h5")


def test_partial_file_is_analysed_with_a_note(tmp_path):
    path = tmp_path / "killed.h5"
    write_run(path, status="running")
    analysis = analyse_file(path)
    assert analysis.result["partial"] is True
    assert any("partial" in note for note in analysis.result["notes"])
    assert analysis.result["velocity"]["vx"]["sigma"] == pytest.approx(1.0, rel=0.1)


def test_empty_partial_file_cannot_be_analysed(tmp_path):
    path = tmp_path / "empty.h5"
    write_run(path, status="running")
    with h5py.File(path, "a") as h5:
        for name in layout.CORE_OBSERVABLES:
            for dset in ("step", "time", "value"):
                h5[layout.observable(name)][dset].resize(0, axis=0)
    with pytest.raises(InputFileError, match="nothing to analyse"):
        analyse_file(path)


def test_window_recomputes_histograms_from_frames(tmp_path):
    path = tmp_path / "cool.h5"
    made = write_run(path, haff_tau=2.0, frames=40, samples=400)
    late = analyse_file(path, t_from=2.0)
    velocity = late.result["velocity"]
    assert velocity["source"] == "frames"
    with RunFile(path) as run:
        frames = run.frame_indices(2.0, None)
    assert velocity["frames"] == frames.size
    expected = np.mean([0.5 * np.mean(np.sum(made["velocities"][i] ** 2, axis=1)) for i in frames])
    assert velocity["temperature"] == pytest.approx(expected, rel=1e-12)
    whole = analyse_file(path).result["velocity"]
    assert whole["source"] == "stored"
    assert velocity["vx"]["sigma"] < whole["vx"]["sigma"]


# -- the command --------------------------------------------------------------------------------
def test_analyze_json_has_the_stable_keys(tmp_path):
    path = tmp_path / "silo.h5"
    write_run(path, silo=True, aperture=4.0, flow_rate=3.0)
    result = _cli("analyze", str(path), "--json")
    assert result.exit_code == 0, result.output
    doc = json.loads(result.output)
    for key in ("p0", "mean", "sigma", "A", "r2", "w", "p0_err", "mean_err", "sigma_err", "A_err"):
        assert key in doc["velocity"]["vx"] and key in doc["velocity"]["vy"]
    for key in ("t_50pct", "t_10pct", "haff_tau"):
        assert key in doc["temperature"]
    assert doc["silo"]["flow_rate"] == pytest.approx(3.0, rel=0.02)
    assert {"flow_rate_err", "r2", "aperture"} <= set(doc["silo"])
    assert doc["beverloo"] is None
    assert {"density", "steps", "time", "final_temperature", "budget", "counters",
            "neighbor_builds"} <= set(doc["summary"])


def _silos(tmp_path, apertures):
    files = []
    for i, d in enumerate(apertures):
        path = tmp_path / f"silo_{d:g}.h5"
        write_run(path, silo=True, aperture=d, flow_rate=1.5 * (d - 1.0) ** 1.5, seed=i, samples=400)
        files.append(str(path))
    return files


def test_analyze_several_silos_fits_beverloo_and_writes_csv(tmp_path):
    files = _silos(tmp_path, [3.0, 4.0, 6.0, 8.0])
    csv = tmp_path / "csv"
    result = _cli("analyze", *files, "--json", "--csv", str(csv))
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert len(doc["files"]) == 4
    # Counts are rounded to whole grains: C and k within 2 % and 0.05 grain diameters.
    assert doc["beverloo"]["C"] == pytest.approx(1.5, rel=0.02)
    assert doc["beverloo"]["k"] == pytest.approx(1.0, abs=0.05)
    assert doc["beverloo"]["beta"] == pytest.approx(1.5, abs=0.05)
    table = (csv / "silo_3_observables.csv").read_text().splitlines()
    assert table[0].startswith("step,time") and "silo_count" in table[0]
    assert len(table) == 401
    assert (csv / "beverloo.csv").read_text().splitlines()[0] == "aperture,flow_rate,flow_rate_err"


@pytest.mark.slow
def test_analyze_writes_every_plot(tmp_path):
    plots = tmp_path / "plots"
    result = _cli("analyze", *_silos(tmp_path, [3.0, 6.0]), "--plots", str(plots))
    assert result.exit_code == 0, result.output
    names = {p.name for p in plots.iterdir()}
    kinds = ("temperature", "velocity", "speed", "silo", "budget", "frame")
    assert names == {f"silo_{d}_{k}.png" for d in (3, 6) for k in kinds} | {"beverloo.png"}
    assert all((plots / name).stat().st_size > 10_000 for name in names)


def test_analyze_table_and_bad_inputs(tmp_path):
    periodic = tmp_path / "kicks.h5"
    write_run(periodic)
    silo = tmp_path / "silo.h5"
    write_run(silo, silo=True)
    ok = _cli("analyze", str(periodic))
    assert ok.exit_code == 0 and "σ =" in ok.output and "silo" not in ok.output.split("temperature")[-1]
    mixed = _cli("analyze", str(silo), str(periodic))
    assert mixed.exit_code == 2
    assert "not a silo scene" in mixed.output and "Traceback" not in mixed.output
    bad = tmp_path / "bad.h5"
    bad.write_bytes(b"\x00" * 64)
    result = _cli("analyze", str(bad))
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [f"granmd: error: {bad}: not an HDF5 file"]


# -- real runs ----------------------------------------------------------------------------------
@pytest.mark.slow
def test_real_nearly_elastic_kicked_run_has_sigma2_equal_to_its_temperature(tmp_path):
    """Kicks (one grain a step redrawn from a Maxwellian) with weak damping γ = 1: a gas close to
    equilibrium, so vx and vy are Gaussian with σ² = T. The histograms of the 600 frames after
    t = 10 (the initial T = 10 has relaxed to ≈ 5 by t ≈ 2) hold 4·10⁴ samples per axis, with
    frames 0.05 τ apart correlated over a collision time ~1 τ: about 3 000 independent ones, a
    σ² error of √(2/3000) ≈ 2.6 %, so 5 % is a two-standard-error bound.

    (With the seed's γ = 100 collisions are perfectly inelastic and the distribution is not
    Gaussian: overpopulated tails, kurtosis ≈ 3.4, σ²/T ≈ 0.85; docs/analysis.md.)"""
    path = real_run(tmp_path, "kicks", "run.steps=40000", "dynamics.damping=1",
                    "output.steps_per_display=50", "output.observables_every=10")
    result = analyse_file(path, t_from=10.0).result
    velocity = result["velocity"]
    assert velocity["frames"] == 601
    for axis in ("vx", "vy"):
        assert velocity[axis]["sigma2_over_T"] == pytest.approx(1.0, abs=0.05)
        assert abs(velocity[axis]["mean"]) < 0.1 * velocity[axis]["sigma"]
    assert velocity["speed"]["maxwell_boltzmann"]["total_variation"] < 0.05
    assert result["temperature"]["haff_tau"] is None


@pytest.mark.slow
def test_real_silo_and_cooling_runs(tmp_path):
    silo = real_run(tmp_path, "silo", "run.steps=20000", "output.steps_per_display=200",
                    "output.observables_every=10")
    flow = analyse_file(silo).result["silo"]
    assert flow["aperture"] == 5.0
    # The open silo drains: tens of grains through a 5-diameter aperture in 20 τ.
    assert flow["drained"] > 20 and flow["flow_rate"] > 0 and flow["r2"] > 0.9
    cooling = real_run(tmp_path, "default", "run.steps=3000", "output.steps_per_display=100")
    doc = analyse_file(cooling).result
    # Inelastic collisions only remove energy: T decays and the budget closes.
    assert doc["temperature"]["t_50pct"] is not None and doc["temperature"]["haff_tau"] > 0
    assert abs(doc["summary"]["budget"]["relative_drift"]) < 1e-3


# -- grains of several sizes --------------------------------------------------------------------
MIXTURE_NOTE = "counted in number-mean diameters ⟨d⟩"


def test_grain_sizes_and_their_mass_rules():
    d = np.repeat([1.0, 1.4, 2.0], [10, 20, 30])
    area = GrainSizes().compute(d, (d / 1.0) ** 2)
    assert (area.count, area.diameter_min, area.diameter_max) == (3, 1.0, 2.0)
    assert area.diameter_mean == pytest.approx((10 + 28 + 60) / 60, rel=1e-15)
    assert (area.mass_rule, area.mass_exponent) == ("power law", 2.0)
    assert area.mass_unit_diameter == pytest.approx(1.0, rel=1e-12)
    assert [row["grains"] for row in area.table] == [10, 20, 30]
    assert area.table[1]["mass"] == pytest.approx(1.96) and area.table[2]["fraction"] == 0.5
    volume = GrainSizes().compute(d, (d / 0.5) ** 3)
    assert volume.mass_exponent == 3.0 and volume.mass_unit_diameter == pytest.approx(0.5)
    equal = GrainSizes().compute(d, np.full(d.size, 2.0))
    assert (equal.mass_rule, equal.mass_exponent) == ("equal", None)
    scattered = np.where(np.arange(d.size) % 2, 1.0, 1.5) * d**2   # one size, two masses
    other = GrainSizes().compute(d, scattered)
    assert other.mass_rule == "per grain" and other.table[0]["mass"] is None
    spread = np.linspace(1.0, 1.5, 50)
    assert GrainSizes().compute(spread, spread**2).table is None   # more than 10 sizes


@pytest.mark.slow
def test_a_mixture_gets_its_sizes_in_the_summary_and_the_aperture_note(sized_run):
    path, diameters, _ = sized_run("silo")
    result = analyse_file(path).result
    sizes = result["summary"]["sizes"]
    assert sizes["sizes"] == 2
    assert sizes["diameter_min"] == TWO_SIXTH and sizes["diameter_max"] == 1.4 * TWO_SIXTH
    assert sizes["diameter_mean"] == pytest.approx(1.2 * TWO_SIXTH, rel=1e-15)
    assert sizes["mass_rule"] == "power law" and sizes["mass_exponent"] == 2.0
    assert sizes["mass_unit_diameter"] == pytest.approx(TWO_SIXTH, rel=1e-12)
    assert [(r["grains"], r["mass"]) for r in sizes["table"]] == [(32, 1.0), (32, pytest.approx(1.96))]
    (note,) = [n for n in result["notes"] if MIXTURE_NOTE in n]
    assert note == (f"silo: the grains are of 2 sizes, so the aperture D = 5 is counted in "
                    f"number-mean diameters ⟨d⟩ = {1.2 * TWO_SIXTH:.5g} σ (a width of "
                    f"{6 * TWO_SIXTH:.5g} σ), and so is Beverloo's k")
    with RunFile(path) as run:
        assert run.polydisperse and run.aperture_unit == pytest.approx(1.2 * TWO_SIXTH)
    text = _cli("analyze", str(path))
    assert text.exit_code == 0, text.output
    assert f"note: {note}" in text.output
    assert "grain sizes" in text.output and "m = (d/1.1225)^2" in text.output
    assert "aperture D / ⟨d⟩" in text.output
    doc = json.loads(_cli("analyze", str(path), "--json").output)
    assert doc["summary"]["sizes"] == json.loads(json.dumps(sizes))


@pytest.mark.slow
def test_a_periodic_mixture_gets_its_sizes_but_no_aperture_note(sized_run):
    path, _, _ = sized_run("periodic")
    result = analyse_file(path).result
    assert result["summary"]["sizes"]["sizes"] == 2
    assert not any(MIXTURE_NOTE in n for n in result["notes"])


def test_a_file_of_one_size_analyses_as_before(sized_run):
    """No datasets, or datasets of one size (r_c, mass 1): the same result, with no sizes and no
    note; the aperture in r_c."""
    plain, _, _ = sized_run("silo", sized=False)
    same, _, _ = sized_run("silo", name="one_size.h5", diameters=np.full(64, TWO_SIXTH),
                           masses=np.ones(64))
    results = [analyse_file(p).result for p in (plain, same)]
    for result in results:
        assert "sizes" not in result["summary"]
        assert not any(MIXTURE_NOTE in n for n in result["notes"])
    assert {**results[0], "file": None} == {**results[1], "file": None}
    with RunFile(same) as run:
        assert not run.polydisperse
        assert run.mean_diameter == TWO_SIXTH and run.aperture_unit == TWO_SIXTH
    text = [_cli("analyze", str(p)).output.replace(str(p), "FILE") for p in (plain, same)]
    assert text[0] == text[1] and "aperture D / r_c" in text[0]
    assert "grain sizes" not in text[0]


def test_beverloo_over_mixtures_says_what_d_is_counted_in(tmp_path):
    files = _silos(tmp_path, [3.0, 4.0, 6.0, 8.0])
    one_size = json.loads(_cli("analyze", *files, "--json").output)["beverloo"]
    assert "notes" not in one_size
    for path in files:
        add_sizes(path)
    mixtures = _cli("analyze", *files, "--json")
    assert mixtures.exit_code == 0, mixtures.output
    fit = json.loads(mixtures.output)["beverloo"]
    assert fit["notes"] == ["the grains are of several sizes: the apertures D and k are counted "
                            "in number-mean diameters ⟨d⟩"]
    assert {k: v for k, v in fit.items() if k != "notes"} == one_size
    add_sizes(files[0], ratio=2.0)          # another mixture: another ⟨d⟩
    text = _cli("analyze", *files).output
    assert f"the unit of D differs between the runs ({1.2 * TWO_SIXTH:.5g} … " \
           f"{1.5 * TWO_SIXTH:.5g} σ)" in text
    with h5py.File(files[1], "a") as h5:    # one file of one size among mixtures
        del h5[layout.DIAMETER], h5[layout.MASS]
    fit = json.loads(_cli("analyze", *files, "--json").output)["beverloo"]
    assert fit["notes"][0].startswith("3 of 4 runs are of grains of several sizes")


@pytest.mark.parametrize("bad,says", [
    (dict(diameters=np.full(32, TWO_SIXTH)), "/particles/all/diameter holds 32 value(s); it needs "
                                              "one per grain (system.n_particles = 64)"),
    (dict(diameters=np.full((64, 2), TWO_SIXTH)), "/particles/all/diameter holds an array of "
                                                  "shape (64, 2); it needs one per grain "
                                                  "(system.n_particles = 64)"),
    (dict(diameters=np.r_[np.full(10, TWO_SIXTH), np.nan, np.full(53, TWO_SIXTH)]),
     "/particles/all/diameter holds 1 value(s) that are not positive finite numbers "
     "(grain 10: nan)"),
    (dict(masses=np.zeros(64)), "/particles/all/mass holds 64 value(s) that are not positive "
                                "finite numbers (grain 0: 0.0)"),
])
def test_bad_sizes_get_one_clear_line(sized_run, bad, says):
    path, _, _ = sized_run("silo", **bad)
    for args in ((), ("--json",)):
        result = _cli("analyze", str(path), *args)
        assert result.exit_code == 2
        assert result.output.strip().splitlines() == [f"granmd: error: {path}: {says}"]


def test_counts_print_whole_and_left_out_exits_only_after_a_clog():
    from granmd.analysis.table import _num, clogging_rows

    assert _num(100000) == "100000" and _num(1234567) == "1234567"
    assert _num(68.0) == "68" and _num(3.14159265) == "3.1416"
    base = {"clog_time": 5.0, "exits": 571, "open_clog": None, "avalanches": 0,
            "incomplete_first": 571, "incomplete_last": 0, "mean_size": None,
            "mean_size_err": None, "size_median": None, "size_std": None, "size_max": None,
            "tail": {"from": 1, "decay_length": None, "decay_length_err": None, "p_clog": None,
                     "samples": 0},
            "clog_duration": {"mean": None, "median": None, "min": None, "max": None},
            "flow_rate": None, "flow_rate_err": None}
    text = "\n".join(clogging_rows({**base, "clogs": 0}))
    assert "left out" not in text and "no clog: the 571 exits are one flow" in text
    text = "\n".join(clogging_rows({**base, "clogs": 2, "avalanches": 1, "incomplete_first": 40,
                                    "incomplete_last": 9}))
    assert "left out: 40 exits before the first clog, 9 after the last" in text


def test_a_clogged_silo_in_a_beverloo_fit_gets_a_note():
    from types import SimpleNamespace

    from granmd.analysis.batch import unsteady_notes

    t = np.linspace(0, 50, 501)
    steady = SiloFlow().compute(t, 1000 - 6.0 * t)
    stopped = SiloFlow().compute(t, np.where(t < 10, 1000 - 6.0 * t, 940.0))
    assert stopped.r2 < 0.9 < steady.r2
    files = [SimpleNamespace(path="open.h5", flow=steady, clogging=None),
             SimpleNamespace(path="clogged.h5", flow=stopped, clogging=None),
             SimpleNamespace(path="clogs.h5", flow=steady, clogging=SimpleNamespace(n_clogs=3)),
             SimpleNamespace(path="cooling.h5", flow=None, clogging=None)]
    notes = unsteady_notes(files)
    assert len(notes) == 2
    assert notes[0].startswith("clogged.h5: not a steady discharge (flow-rate line R² ")
    assert notes[1].startswith("clogs.h5: not a steady discharge (3 clog(s), ")


def _lattice(spacing: float, rows: int = 8):
    """A triangular lattice of ``spacing``: each grain has six neighbours at that distance."""
    x = [((i + 0.5 * (j % 2)) * spacing, j * spacing * np.sqrt(3) / 2)
         for j in range(rows) for i in range(rows)]
    return np.array(x) + 2.0


def test_squeezed_contacts_get_the_overlap_note():
    from granmd.analysis.overlap import contact_overlaps, overlap_note

    d = np.full(64, 2 ** (1 / 6))
    squeezed = contact_overlaps(_lattice(0.9 * d[0]), d, (40.0, 40.0), periodic=False)
    assert squeezed.median == pytest.approx(0.9, rel=1e-9) and squeezed.contacts > 150
    note = overlap_note(squeezed, 12.0, silo=True)
    assert note.startswith("overlaps: at t = 12 the median contact is at 0.9 of its contact")
    assert "silo.gravity" in note
    assert "kicks.desired_ke" in overlap_note(squeezed, 12.0, silo=False)
    touching = contact_overlaps(_lattice(0.99 * d[0]), d, (40.0, 40.0), periodic=False)
    assert touching.median == pytest.approx(0.99) and overlap_note(touching, 1.0, True) is None
    apart = contact_overlaps(_lattice(1.5 * d[0]), d, (40.0, 40.0), periodic=False)
    assert apart.contacts == 0 and overlap_note(apart, 1.0, True) is None
    # across a periodic edge: two grains 0.8 r_c apart through x = 0
    pair = contact_overlaps(np.array([[0.1, 5.0], [39.9 - 0.8 * d[0] + 0.2, 5.0]]), d[:2],
                            (40.0, 40.0), periodic=True)
    assert pair.contacts == 1 and pair.median == pytest.approx(0.8)


def test_analyze_reports_the_last_frames_contacts(small_runs):
    a = analyse_file(small_runs["silo"]).result
    o = a["overlaps"]
    assert o["contacts"] >= 0 and o["time"] == pytest.approx(3.0)
    assert not any(n.startswith("overlaps:") for n in a["notes"])  # a loose 64-grain start
