"""Restitution as an input (``dynamics.restitution``): the γ found by the kernel's own two-grain
run, checked by an independent head-on run, against granmd/restitution/scheme.py's integrator, the
refusals, a sweep point and the output's metadata; scenes without it are covered by
tests/test_golden.py (bit-identical)."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from granmd import restitution as R
from granmd.config import load_scene
from granmd.errors import ConfigError
from granmd.io import layout
from granmd.simulation import Simulation
from granmd.studies.sweep import SweepFile
from granmd.studies.sweep.cluster import _tasks
from granmd.studies.sweep.point import run_point

ROOT = Path(__file__).parents[1]


def _head_on(gamma: float, dt: float, speed: float, steps: int, x=None, side=40.0) -> float:
    """e of a pair set up by hand in a side × side box (touching, or at the positions ``x``),
    run ``steps`` steps (well past the contact), measured from the velocities: an independent
    check of kernel_restitution."""
    sc = load_scene(None, ["system.n_particles=2", f"system.lx={side!r}", f"system.ly={side!r}",
                           f"dynamics.damping={gamma!r}", f"dynamics.dt={dt!r}",
                           "output.steps_per_display=10000000", "guards.collision_resolution=0"])
    sim = Simulation(sc, threads=1)
    rc, c = sc.cutoff, side / 2
    sim.x[:] = x if x is not None else [[c - rc / 2, c], [c + rc / 2, c]]
    sim.v[:] = [[speed, 0], [-speed, 0]]
    sim.start()
    sim.run_until(steps)
    assert sim.x[1, 0] - sim.x[0, 0] > rc  # apart
    return (sim.v[1, 0] - sim.v[0, 0]) / (2 * speed)


def test_chosen_gamma_gives_the_requested_phase_averaged_e():
    """e = 0.9 at the default scene's speed √(2·10): the search's phase average is 0.9 to 1e-4
    (it gets there to 1e-7 here), it is the mean of the K phases measured again, and a
    two-grain run set up by hand, touching (phase 0), gives that phase's e exactly and lies
    within the phases' scatter."""
    sc = load_scene(None, ["dynamics.restitution=0.9"])
    c = R.choose_gamma(sc)
    assert c.speed == math.sqrt(20.0)
    assert c.phases >= 16
    assert abs(c.achieved - 0.9) <= 1e-4
    e = R.kernel_restitution_phases(sc, c.gamma, c.speed, c.phases)
    assert e.mean() == c.achieved and (e.min(), e.max()) == c.achieved_range
    by_hand = _head_on(c.gamma, sc.dynamics.dt, c.speed, 2000)  # contact ≈ 83 steps
    assert by_hand == e[0]
    assert c.achieved_range[0] <= by_hand <= c.achieved_range[1]
    assert [r[0] for r in c.table] == [0.25, 1.0, 4.0]
    assert c.table[1][2] == c.achieved
    assert c.table[0][2] < c.table[1][2] < c.table[2][2]  # harder impacts are less damped
    assert all(lo <= m <= hi for _, _, m, lo, hi in c.table)


@pytest.mark.parametrize("target", [0.5, 0.8, 0.95])
def test_default_scene_takes_the_common_restitutions(target):
    """configs/default.toml: e = 0.8 was refused (inside a jump of the phase-0 e(γ)); now each
    is met by the phase average to 1e-4, and that average is the phase average: 4 096 phases
    give the same to 1e-4 (measured: within 6·10⁻⁵)."""
    sc = load_scene(str(ROOT / "configs" / "default.toml"), [f"dynamics.restitution={target}"])
    c = R.choose_gamma(sc)
    assert abs(c.achieved - target) <= 1e-4
    fine = R.kernel_restitution_phases(sc, c.gamma, c.speed, 4096)
    assert abs(fine.mean() - target) <= 1e-4


def test_a_pair_started_at_another_phase_is_within_the_scatter():
    """The chosen γ (e = 0.8) in a pair set up by hand from another start, x = 8 and 12 in a
    20 × 20 box approaching at ±√20 (the impact speed; the issue's ±√10 is another speed, whose
    e the speed table covers), and at phases between the K measured ones: each e lies within
    the phases' scatter, widened by the largest change of e between two neighbouring phases
    (an e between two measured phases can pass the extremes by at most that)."""
    sc = load_scene(None, ["dynamics.restitution=0.8"])
    c = R.choose_gamma(sc)
    e = R.kernel_restitution_phases(sc, c.gamma, c.speed, c.phases)
    # neighbouring phases' changes, round the step: a few jumps (where the step on which the
    # pair leaves contact changes, ~3e-3) and the continuous pieces (~5e-6), told apart by size
    d = np.abs(np.diff(np.r_[e, e[0]]))
    slack = float(d[d < 10.0 * np.median(d)].max())
    assert slack < 0.01 * (e.max() - e.min())
    lo, hi = c.achieved_range
    by_hand = _head_on(c.gamma, sc.dynamics.dt, c.speed, 2000, [[8.0, 10.0], [12.0, 10.0]], 20.0)
    assert lo - slack <= by_hand <= hi + slack
    assert abs(by_hand - 0.8) < 4e-3  # the start gave 0.797660 with the phase-0 γ
    for phase in (0.123, 0.5 + 0.5 / c.phases, 0.987654):
        assert lo - slack <= R.kernel_restitution(sc, c.gamma, c.speed, phase=phase) <= hi + slack


@pytest.mark.slow
def test_all_phases_in_one_run_are_each_a_lone_pair_bit_for_bit():
    """The K pairs of one Simulation never meet: each gives what a lone pair at its phase
    gives, bit for bit (one size and several, at the speed factors of the table)."""
    sc = load_scene(None, ["dynamics.damping=1"])
    u = math.sqrt(20.0)
    many = R.kernel_restitution_phases(sc, 1.0, u, 8)
    lone = [R.kernel_restitution(sc, 1.0, u, phase=k / 8) for k in range(8)]
    np.testing.assert_array_equal(many, lone)
    many = R.kernel_restitution_phases(sc, 1.0, 4 * u, 4, sizes=(1.0, 1.4))
    lone = [R.kernel_restitution(sc, 1.0, 4 * u, sizes=(1.0, 1.4), phase=k / 4) for k in range(4)]
    np.testing.assert_array_equal(many, lone)


def test_the_phase_average_falls_with_gamma_on_the_values_measured():
    """Between two γ the search brackets, every phase-averaged e measured is below those of
    smaller γ (the search refuses otherwise; here checked on a scan of its own)."""
    sc = load_scene(None, ["dynamics.restitution=0.8"])
    c = R.choose_gamma(sc)
    gammas = c.gamma * np.linspace(0.98, 1.02, 9)
    means = [R.kernel_restitution_phases(sc, g, c.speed, c.phases).mean() for g in gammas]
    assert all(b < a for a, b in zip(means, means[1:]))
    # and continuous: no step between neighbours larger than the K phases' jumps allow
    assert max(abs(np.diff(means))) < 2e-3


@pytest.mark.parametrize("gamma", [1.0, 10.0])
def test_kernel_restitution_agrees_with_the_integrator_of_restitution_py(gamma):
    """At dt = 1e-5 restitution/scheme.py's scheme is within 1e-3 of the exact e (its stated
    accuracy, tests/test_dynamics.py); the kernel's two-grain run must agree with it to that."""
    sc = load_scene(None, ["dynamics.dt=0.00001"])
    u = math.sqrt(20.0)
    e_kernel = R.kernel_restitution(sc, gamma, u)
    e_py, _ = R.restitution(sc.cutoff, gamma, 10.0, 1e-5)
    assert e_kernel > 0
    assert abs(e_kernel - e_py) < 1e-3


def test_damping_scenes_report_as_before():
    sc = load_scene(None, ["dynamics.damping=1"])
    assert R.damping_gamma(sc) == 1.0
    assert R.describe(sc).startswith("restitution: γ = 1 gives e = 0.")


@pytest.mark.slow
def test_restitution_and_a_changed_damping_is_one_config_line(tmp_path):
    done = subprocess.run([sys.executable, "-m", "granmd", "run", "--set",
                           "dynamics.restitution=0.9", "--set", "dynamics.damping=5", "-q",
                           str(Path(__file__).parents[1] / "configs" / "default.toml"),
                           "-o", "x.h5"], cwd=tmp_path, capture_output=True, text=True)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "dynamics.restitution" in lines[0] \
        and "dynamics.damping" in lines[0]
    assert not list(tmp_path.iterdir())


def test_restitution_needs_an_impact_speed():
    with pytest.raises(ConfigError, match="restitution_speed"):
        load_scene(None, ["dynamics.restitution=0.9", "system.initial_ke=0"])


def test_e_below_what_the_largest_stable_gamma_gives_is_refused_with_the_range():
    """dt = 0.01, speed 8: γ ≤ 1/(6·dt) = 16.7 gives a phase-averaged e = 0.004734 at least
    (measured; the phase-0 start alone gave 0.0356)."""
    sc = load_scene(None, ["dynamics.restitution=0.003", "dynamics.dt=0.01",
                           "dynamics.restitution_speed=8"])
    with pytest.raises(ConfigError, match=r"reachable: 0\.00473\d+ \(γ = 16\.6667") as err:
        R.choose_gamma(sc)
    assert "\n" not in str(err.value)


def test_a_rise_of_e_with_gamma_is_found_not_assumed_away():
    """dt = 0.005 near sticking: measured phase-averaged e(10.7292) = 0.0097187 <
    e(10.73) = 0.0097224."""
    sc = load_scene(None, ["dynamics.restitution=0.0097", "dynamics.dt=0.005",
                           "dynamics.restitution_speed=2"])
    with pytest.raises(ConfigError, match="phase-averaged e rises with γ"):
        R.choose_gamma(sc)


def test_e_inside_a_jump_of_one_phase_is_met():
    """At dt = 1e-3 the phase-0 e(γ) jumps from 0.898789 to 0.897049 near γ = 0.968, and 0.898
    was refused; the phase average passes it continuously."""
    c = R.choose_gamma(load_scene(None, ["dynamics.restitution=0.898"]))
    assert abs(c.achieved - 0.898) <= 1e-4


@pytest.mark.slow
def test_phases_are_doubled_where_the_average_jumps():
    """dt = 0.01 at speed 8 (ω·dt coarse): one phase's e spans 0.74-1.05 and the 64 phases'
    average has jumps wider than 1e-4 near e = 0.05; the search doubles K until it meets it."""
    sc = load_scene(None, ["dynamics.restitution=0.05", "dynamics.dt=0.01",
                           "dynamics.restitution_speed=8"])
    c = R.choose_gamma(sc)
    assert c.phases > R.PHASES and abs(c.achieved - 0.05) <= 1e-4


def test_restitution_scene_runs_and_records_gamma(tmp_path):
    sc = load_scene(None, ["dynamics.restitution=0.9", "run.steps=50",
                           f"output.path={str(tmp_path / 'r.h5')!r}"])
    from granmd.run.runner import Run

    lines = []
    assert Run(sc, echo=lines.append).execute().status == "complete"
    c = R.choose_gamma(sc)
    assert any(f"γ = {c.gamma:.8g}" in line for line in lines)
    with h5py.File(tmp_path / "r.h5", "r") as f:
        a = f[layout.RESTITUTION].attrs
        assert a["gamma"] == c.gamma and a["restitution"] == 0.9
        np.testing.assert_array_equal(a["table_e"], [r[2] for r in c.table])
        np.testing.assert_array_equal(a["table_e_min"], [r[3] for r in c.table])
        np.testing.assert_array_equal(a["table_e_max"], [r[4] for r in c.table])
        assert a["phases"] == c.phases and "phase-averaged" in a["method"]
        assert a["achieved_min"] <= a["achieved"] <= a["achieved_max"]
    text = "\n".join(lines)
    assert "phase min–max" in text
    lo, hi = c.table[0][3:]
    assert f"{c.table[0][2]:.6f}   {lo:.6f}–{hi:.6f}" in text


def test_a_mixtures_pair_table_carries_the_phase_scatter():
    sc = load_scene(str(ROOT / "configs" / "bidisperse-cooling.toml"))
    c = R.choose_gamma(sc)
    rec = c.record()
    assert rec["pair_name"][:3] == ["small-small"] * 3
    assert all(lo <= e <= hi for e, lo, hi in zip(rec["pair_e"], rec["pair_e_min"],
                                                   rec["pair_e_max"]))
    assert all(hi - lo > 0 for lo, hi in zip(rec["pair_e_min"], rec["pair_e_max"]))
    text = R.describe(sc)
    assert text.count("phase min–max") == 2 and "large-large" in text


def test_a_restitution_run_says_what_it_does_and_counts_the_whole_wall(tmp_path):
    """A fresh process: the calibration says on stderr what it does before it starts and its
    time after (the stdout table unchanged in form), e = 0.8 is accepted, and the summary's wall
    time counts from the process's start, so it holds the calibration."""
    t0 = time.monotonic()
    done = subprocess.run([sys.executable, "-m", "granmd", "run", "--set",
                           "dynamics.restitution=0.8", "--set", "run.steps=100",
                           str(ROOT / "configs" / "default.toml"), "-o", "x.h5"],
                          cwd=tmp_path, capture_output=True, text=True)
    elapsed = time.monotonic() - t0
    assert done.returncode == 0, done.stderr
    err = done.stderr.splitlines()
    assert err[0].startswith("restitution: choosing γ for e = 0.8 at impact speed 4.47214")
    m = re.search(r"restitution: γ = ([0-9.]+) chosen in ([0-9.]+) s", done.stderr)
    assert m and float(m.group(2)) > 0
    assert f"gives γ = {m.group(1)}" in done.stdout
    wall = float(re.search(r"of ([0-9.e+]+) s wall", done.stdout).group(1))
    assert float(m.group(2)) < wall <= elapsed


def test_the_result_wall_counts_from_started(tmp_path):
    from granmd.run.runner import Run

    sc = load_scene(None, ["run.steps=10", f"output.path={str(tmp_path / 'w.h5')!r}"])
    result = Run(sc, quiet=True, started=time.monotonic() - 100.0).execute()
    assert result.wall_seconds >= 100.0


@pytest.mark.slow
def test_a_sweep_grid_over_restitution_finds_each_points_gamma(tmp_path):
    (tmp_path / "base.toml").write_text("[run]\nsteps = 30\n[output]\nsteps_per_display = 1000\n")
    (tmp_path / "sweep.toml").write_text('base = "base.toml"\n[grid]\n'
                                         '"dynamics.restitution" = [0.85, 0.9]\n')
    spec = SweepFile.load(tmp_path / "sweep.toml")
    tasks, invalid = _tasks(spec, tmp_path / "out", print)
    assert not invalid
    (tmp_path / "out").mkdir()
    gammas = []
    for task in tasks:
        out = run_point(task)
        assert out.ok, out.error
        with h5py.File(task.path, "r") as f:
            gammas.append(f[layout.RESTITUTION].attrs["gamma"])
        assert gammas[-1] == R.choose_gamma(task.scene).gamma
    assert gammas[0] > gammas[1]  # less restitution, more damping


def test_accuracy_plan_runs_the_chosen_gamma():
    from granmd.studies.accuracy.plan import Plan

    sc = load_scene(None, ["dynamics.restitution=0.9"])
    plan = Plan(sc, 0.05, (1.0, 0.5))
    assert plan.scene.dynamics.restitution == 0.0
    assert plan.scene.dynamics.damping == R.choose_gamma(sc).gamma


@pytest.mark.slow
def test_an_adaptive_scenes_pairs_share_the_step_and_keep_the_average():
    """dynamics.adaptive: the K pairs of one run share the global step (as an adaptive run's
    grains do), so each differs from a lone pair by the steps the others shorten (measured
    ≤ 1.3e-3), but their average is the lone pairs' average to 1e-4 (measured 4.4e-5)."""
    sc = load_scene(None, ["dynamics.restitution=0.9", "dynamics.adaptive=true"])
    c = R.choose_gamma(sc)
    assert abs(c.achieved - 0.9) <= 1e-4
    lone = [R.kernel_restitution(sc, c.gamma, c.speed, phase=k / c.phases)
            for k in range(c.phases)]
    assert abs(np.mean(lone) - c.achieved) <= 1e-4
