"""Clogging: the clog detector on synthetic exit times, the exponential-tail fit and ⟨s⟩ on
synthetic geometric avalanche sizes, the ⟨s⟩ ∝ (D_c − D)^(−γ) fit, ``granmd analyze`` on a real
silo and its bad input, and the unclogging effect (its kick, its energy booking, nothing of it
in the kernel when it is off)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from conftest import run_scene, scene
from granmd.analysis.clogging import Clogging, exponential_tail
from granmd.config import ConfigError
from granmd.effects import enabled_effects
from granmd.engine import structure_of
from granmd.simulation import Simulation


def _cli(*args):
    from granmd.cli import main

    return CliRunner().invoke(main, [str(a) for a in args])


# -- the clog detector --------------------------------------------------------------------------
def _synthetic_exits(rng, sizes, clogs, clog_time, start=3.0):
    """Exit times of avalanches of ``sizes`` (the first and the last incomplete ones included)
    separated by clogs of the durations ``clogs``; the gaps within an avalanche are exponential
    of mean 0.3 τ, redrawn while ≥ clog_time."""
    times, t = [], start
    for k, s in enumerate(sizes):
        for j in range(s):
            if j:
                gap = rng.exponential(0.3)
                while gap >= clog_time:
                    gap = rng.exponential(0.3)
                t += gap
            times.append(t)
        if k < len(clogs):
            t += clogs[k]
    return np.array(times)


def test_clog_detector_finds_every_clog_and_avalanche_of_synthetic_exits():
    """Exact: the clogs, the sizes between them, the incomplete first and last avalanches, the
    clog durations and the flow rate over the flowing gaps are what the exits were made of."""
    rng = np.random.default_rng(7)
    sizes = [12, 5, 1, 30, 8, 2, 17]  # the first and the last are incomplete
    clogs = [6.0, 5.0, 40.0, 5.5, 9.0, 12.0]  # 5.0 = clog_time: a clog (≥)
    t = _synthetic_exits(rng, sizes, clogs, clog_time=5.0)
    end = t[-1] + 2.0
    c = Clogging(5.0).compute(t, 0.0, end)
    assert c.n_clogs == 6 and c.open_clog is None
    assert c.sizes.tolist() == sizes[1:-1]
    assert (c.first_incomplete, c.last_incomplete) == (12, 17)
    np.testing.assert_allclose(c.clog_durations, clogs, rtol=0, atol=1e-9)
    flowing = np.diff(t)[np.diff(t) < 5.0]
    assert flowing.size == sum(sizes) - len(sizes)
    assert c.flow_rate == pytest.approx(flowing.size / flowing.sum(), rel=1e-12)
    assert c.mean_size == pytest.approx(np.mean(sizes[1:-1]))
    assert c.mean_size_err == pytest.approx(np.std(sizes[1:-1], ddof=1) / math.sqrt(5))
    # a window ending 7 τ after the last exit: the last avalanche is closed by an open clog
    c = Clogging(5.0).compute(t, 0.0, t[-1] + 7.0)
    assert c.n_clogs == 7 and c.open_clog == pytest.approx(7.0)
    assert c.sizes.tolist() == sizes[1:] and c.clog_durations.size == 6
    # a window from the 3rd exit of the 30: those 28 are an incomplete first avalanche
    c = Clogging(5.0).compute(t, t[sum(sizes[:2]) + 3], end)
    assert c.sizes.tolist() == sizes[4:-1] and c.first_incomplete == 28


def test_clog_time_splits_only_gaps_at_least_that_long():
    t = np.array([0.0, 1.0, 2.0, 6.0, 7.0, 12.5, 13.0, 20.0])  # gaps 1 1 4 1 5.5 .5 7
    assert Clogging(5.0).compute(t, 0.0, 21.0).sizes.tolist() == [2]
    assert Clogging(4.0).compute(t, 0.0, 21.0).sizes.tolist() == [2, 2]
    assert Clogging(0.75).compute(t, 0.0, 21.0).sizes.tolist() == [1, 1, 1, 1, 2, 1]  # 21 − 20 ≥ 0.75: open


# -- the exponential tail and ⟨s⟩ ---------------------------------------------------------------
def test_exponential_tail_recovers_the_clogging_probability_of_geometric_sizes():
    """Sizes geometric with p = 0.05 (each grain clogs the outlet with probability p):
    λ = −1/ln(1 − p) = 19.50 and ⟨s⟩ = 1/p = 20. Over 200 independent sets of 300 avalanches,
    the reported errors must cover the truth as standard errors do: |estimate − truth| < 2σ in
    95.4 % of the sets (binomial spread over 200 sets: ±1.5 %; accepted 90–99.5 %), and the
    spread of the estimates must match the mean reported error within 15 % (the error of a
    standard deviation from 200 sets is 5 %)."""
    p = 0.05
    lam_true = -1.0 / math.log1p(-p)
    rng = np.random.default_rng(11)
    lam, lam_err, mean, mean_err = [], [], [], []
    for _ in range(200):
        s = rng.geometric(p, 300)
        tail = exponential_tail(s)
        lam.append(tail["decay_length"])
        lam_err.append(tail["decay_length_err"])
        c = Clogging(1.0)
        c.sizes = s
        mean.append(c.mean_size)
        mean_err.append(c.mean_size_err)
        assert tail["from"] == int(np.floor(np.median(s)))
    for est, err, truth in ((lam, lam_err, lam_true), (mean, mean_err, 1.0 / p)):
        est, err = np.array(est), np.array(err)
        cover = np.mean(np.abs(est - truth) < 2.0 * err)
        assert 0.90 < cover < 0.995, cover
        assert np.std(est) == pytest.approx(err.mean(), rel=0.15)
        assert abs(est.mean() - truth) < 3.0 * np.std(est) / math.sqrt(len(est))
    assert exponential_tail(rng.geometric(p, 300))["p_clog"] == pytest.approx(p, rel=0.2)


def test_exponential_tail_needs_sizes_beyond_its_start():
    assert math.isnan(exponential_tail([3, 4, 5])["decay_length"])  # fewer than 5 in the tail
    assert math.isnan(exponential_tail([4] * 20)["decay_length"])  # all at the start: λ = 0


def test_critical_aperture_fit_recovers_dc_and_gamma():
    """⟨s⟩ = A(D_c − D)^(−γ) exactly at 5 apertures with 5 % errors: D_c and γ to 1e-6; with
    the values scattered by their errors, within 3 of their standard errors."""
    from granmd.analysis.clogging import CriticalApertureFit

    d = np.array([2.0, 2.25, 2.5, 2.75, 3.0])
    s = 4.0 * (3.6 - d) ** -2.5
    fit = CriticalApertureFit().compute(d, s, 0.05 * s)
    assert fit.d_c == pytest.approx(3.6, abs=1e-6) and fit.gamma == pytest.approx(2.5, abs=1e-6)
    rng = np.random.default_rng(3)
    noisy = s * (1 + 0.05 * rng.standard_normal(d.size))
    fit = CriticalApertureFit().compute(d, noisy, 0.05 * noisy)
    assert abs(fit.d_c - 3.6) < 3 * fit.d_c_err and abs(fit.gamma - 2.5) < 3 * fit.gamma_err
    assert CriticalApertureFit().compute(d[:3], s[:3], s[:3] * 0.05).gamma is None


# -- granmd analyze on a real silo --------------------------------------------------------------
@pytest.fixture(scope="module")
def silo_run(tmp_path_factory):
    path = tmp_path_factory.mktemp("clog") / "silo.h5"
    result = run_scene(scene("silo.enabled=true", "run.steps=20000", "output.steps_per_display=5000",
                             "output.observables_every=10", path=path))
    assert result.status == "complete", result.message
    return path


@pytest.mark.slow
def test_analyze_reports_clogging_of_a_real_silo_with_tables_and_plots(silo_run, tmp_path):
    """Every exit is accounted for: the complete avalanches plus the incomplete first and last
    ones add up to the exits the run counted."""
    csv, plots = tmp_path / "csv", tmp_path / "plots"
    result = _cli("analyze", silo_run, "--json", "--clog-time", 0.6, "--csv", csv,
                  "--plots", plots)
    assert result.exit_code == 0, result.output
    c = json.loads(result.stdout)["clogging"]
    exited = json.loads(result.stdout)["summary"]["counters"]["exited"]
    assert c["exits"] == exited > 50 and c["clog_time"] == 0.6
    assert sum(np.array(c["distribution"]["size"]) * c["distribution"]["count"]) + \
        c["incomplete_first"] + c["incomplete_last"] == exited
    assert c["clogs"] >= 2 and c["avalanches"] == sum(c["distribution"]["count"])
    assert c["blasts"] is None
    stem = silo_run.stem
    avalanches = (csv / f"{stem}_avalanches.csv").read_text().splitlines()
    assert avalanches[0] == "start,end,size,duration,clog_after,clog_after_open"
    assert len(avalanches) == c["avalanches"] + 1
    assert (csv / f"{stem}_clogs.csv").read_text().splitlines()[0] == "start,end,duration,open"
    assert (plots / f"{stem}_avalanches.png").stat().st_size > 10_000


@pytest.mark.parametrize("args,message", [
    (("--clog-time", 0), "--clog-time 0.0: must be a finite time > 0"),
    (("--clog-time", -2), "--clog-time -2.0: must be a finite time > 0"),
    (("--clog-time", "nan"), "--clog-time nan: must be a finite time > 0"),
])
def test_bad_clog_time_is_one_line_and_writes_nothing(silo_run, tmp_path, args, message):
    out = tmp_path / "csv"
    result = _cli("analyze", silo_run, *args, "--csv", out, "--plots", out)
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [f"granmd: error: {message} (in τ)"]
    assert not out.exists()


@pytest.mark.parametrize("args", [("--clogging",), ("--clog-time", 5)])
@pytest.mark.slow
def test_clogging_asked_for_a_periodic_run_is_one_line_and_writes_nothing(small_runs, tmp_path,
                                                                          args):
    out = tmp_path / "csv"
    result = _cli("analyze", small_runs["periodic"], *args, "--csv", out)
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [
        f"granmd: error: {small_runs['periodic']}: clogging statistics asked for a periodic run "
        f"(not a silo scene: silo.enabled is false, no [[sinks]])"]
    assert not out.exists()


# -- the unclogging effect ----------------------------------------------------------------------
def test_unclog_is_no_code_when_off_and_needs_a_silo():
    silo = scene("silo.enabled=true")
    assert "unclog" not in [e.name for e in enabled_effects(silo)]
    assert structure_of(scene("silo.enabled=true", "silo.unclog=false"), False) == \
        structure_of(silo, False)
    assert "unclog" in [e.name for e in enabled_effects(scene("silo.enabled=true",
                                                              "silo.unclog=true"))]
    with pytest.raises(ConfigError, match="silo.unclog = true needs silo.enabled = true"):
        scene("silo.unclog=true")


@pytest.mark.parametrize("extra", [(), ('grains.dispersity="bidisperse"',),
                                   ('grains.dispersity="bidisperse"', "friction.enabled=true")])
@pytest.mark.slow
def test_a_blast_kicks_the_grains_near_the_aperture_with_its_energy(extra):
    """Grains at rest without gravity, none touching: after unclog_after (0.1 τ = 100 steps)
    without an exit the three within the radius get kicks of kinetic energy E = 3 ε in total
    (exactly: they were at rest), logged one row each at step 100; the fourth, farther, stays
    at rest; the next blast comes 100 steps later. The blast is the last hook of step 100, so
    the energy is read right after it, before the damping (on, γ = 5, as in the budget test
    below, whose kernels the two-size cases share; it pulls nothing on grains at rest) acts on
    the kicked grains."""
    sc = scene("silo.enabled=true", "silo.gravity=0", "dynamics.damping=5", "system.n_particles=4",
               "system.lx=20", "system.ly=20", "system.initial_ke=0", "silo.aperture=1",
               "silo.unclog=true", "silo.unclog_after=0.1", "silo.unclog_radius=4",
               "silo.unclog_energy=3", "output.steps_per_display=1000", *extra)
    sim = Simulation(sc, threads=1)
    unit = sc.cutoff * sc.mean_size
    sim.x[:] = [[10.0, 1.0 * unit], [10.0 - 2.0 * unit, 2.0 * unit], [11.0 + unit, 0.5 * unit],
                [10.0, 6.0 * unit]]
    sim.v[:] = 0.0
    sim.start()
    events = []
    sim.run_until(99, lambda b: events.append(b.events))
    assert sim.counter("unclog_blasts") == 0 and not np.any(sim.velocities())
    sim.run_until(100, lambda b: events.append(b.events))
    ev = np.concatenate(events)
    ev = ev[ev[:, 3] == sim.kernel.slots.event_log["unclog"]]
    assert ev[:, 0].tolist() == [100.0] * 3 and sorted(ev[:, 1].tolist()) == [0.0, 1.0, 2.0]
    m = sim.masses()
    ke = 0.5 * m * (sim.velocities() ** 2).sum(1)
    assert ke[:3].sum() == pytest.approx(3.0, rel=1e-12) and ke[3] == 0.0
    assert ev[:, 2].sum() == pytest.approx(3.0, rel=1e-12)
    assert sim.accumulator("unclog_energy_injected") == pytest.approx(3.0, rel=1e-12)
    assert sim.counter("unclog_blasts") == 1 and sim.counter("unclog_kicked") == 3
    sim.run_until(199)
    assert sim.counter("unclog_blasts") == 1
    sim.run_until(200)
    assert sim.counter("unclog_blasts") == 2


@pytest.mark.parametrize("extra", [(), ("friction.enabled=true",),
                                   ("friction.enabled=true", "silo.wall_friction=0.5")])
@pytest.mark.slow
def test_unclog_energy_booking_closes_the_budget(extra):
    """A closed silo (aperture 0.5: almost nothing leaves) of 60 grains of two sizes, blasted
    every 0.5 τ with 5 ε: over 20 τ the blasts inject ≈ 180 ε, 0.2 of the energy scale. The
    conserved sum with ``unclog_energy_injected`` (sign −1) stays within 2e-3 of the scale (the
    tolerance of tests/test_effects.py's budget: VV's collision error and wall reflections;
    measured 2e-4, 3e-5 with frictional walls); left out, it would be off by ≈ 0.2."""
    sc = scene("silo.enabled=true", "system.n_particles=60", "system.lx=14", "system.ly=20",
               'grains.dispersity="bidisperse"', "dynamics.damping=5", "system.initial_ke=1",
               "silo.aperture=0.5", "silo.unclog=true", "silo.unclog_after=0.5",
               "silo.unclog_radius=4", "silo.unclog_energy=5", "output.observables_every=10",
               "output.steps_per_display=1000000", *extra)
    sim = Simulation(sc, threads=1)
    sim.start()
    rows = [sim.take_observables()]
    sim.run_until(20_000, lambda b: rows.append(b.rows))
    r = np.concatenate(rows)
    col = {k: r[:, i] for i, k in enumerate(sim.observable_columns)}
    signs = {o.name: o.budget_sign for o in sim.observables() if o.budget_sign is not None}
    assert signs["unclog_energy_injected"] == -1.0
    conserved = col["total_energy"] + sum(s * col[k] for k, s in signs.items())
    scale = abs(conserved[0])
    injected = col["unclog_energy_injected"][-1]
    assert sim.counter("unclog_blasts") > 20 and injected > 0.1 * scale
    assert np.abs(conserved - conserved[0]).max() < 2e-3 * scale


@pytest.mark.slow
def test_a_silo_with_unclogging_resumes_bit_for_bit_from_its_state():
    """The exit stash, the blast clock and the generator are all in the saved state: a run cut in
    two by state()/restore() ends with the same grains, counters and event rows, bit for bit."""
    sc = scene("silo.enabled=true", "system.n_particles=60", "system.lx=14", "system.ly=20",
               "dynamics.damping=5", "silo.aperture=1.8", "silo.unclog=true",
               "silo.unclog_after=0.3", "silo.unclog_radius=4", "silo.unclog_energy=5",
               "neighbors.sort_from=2", "output.steps_per_display=1000000")

    def events(sim, steps, out):
        sim.run_until(steps, lambda b: out.append(b.events))

    whole, ev_whole = Simulation(sc, threads=1), []
    whole.start()
    events(whole, 6000, ev_whole)
    first, ev_cut = Simulation(sc, threads=1), []
    first.start()
    events(first, 3000, ev_cut)
    second = Simulation(sc, threads=1)
    second.restore({k: np.array(v) for k, v in first.state().items()})
    events(second, 6000, ev_cut)
    assert whole.counter("unclog_blasts") > 3 and whole.counter("exited") > 3
    np.testing.assert_array_equal(second.positions(), whole.positions())
    np.testing.assert_array_equal(second.velocities(), whole.velocities())
    np.testing.assert_array_equal(np.concatenate(ev_cut), np.concatenate(ev_whole))
    assert second.counters() == whole.counters()
