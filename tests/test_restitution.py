"""Restitution as an input (``dynamics.restitution``): the γ found by the kernel's own two-grain
run, checked by an independent head-on run, against granmd/restitution.py's integrator, the
refusals, a sweep point and the output's metadata; scenes without it are covered by
tests/test_golden.py (bit-identical)."""

from __future__ import annotations

import math
import subprocess
import sys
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


def _head_on(gamma: float, dt: float, speed: float, steps: int) -> float:
    """e of a pair started touching by hand in a 40 × 40 box, run ``steps`` steps (well past
    the contact), measured from the velocities: an independent check of kernel_restitution."""
    sc = load_scene(None, ["system.n_particles=2", "system.lx=40", "system.ly=40",
                           f"dynamics.damping={gamma!r}", f"dynamics.dt={dt!r}",
                           "output.steps_per_display=10000000", "guards.collision_resolution=0"])
    sim = Simulation(sc, threads=1)
    rc = sc.cutoff
    sim.x[:] = [[20 - rc / 2, 20], [20 + rc / 2, 20]]
    sim.v[:] = [[speed, 0], [-speed, 0]]
    sim.start()
    sim.run_until(steps)
    assert sim.x[1, 0] - sim.x[0, 0] > rc  # apart
    return (sim.v[1, 0] - sim.v[0, 0]) / (2 * speed)


@pytest.mark.slow
def test_chosen_gamma_gives_the_requested_e_in_a_hand_made_head_on_run():
    """e = 0.9 at the default scene's speed √(2·10): the chosen γ, used as dynamics.damping in a
    two-grain run set up by hand, gives e within 1e-4 (the search claims 1e-6)."""
    sc = load_scene(None, ["dynamics.restitution=0.9"])
    c = R.choose_gamma(sc)
    assert c.speed == math.sqrt(20.0)
    assert abs(c.achieved - 0.9) <= 1e-6
    e = _head_on(c.gamma, sc.dynamics.dt, c.speed, 2000)  # contact ≈ 83 steps
    assert abs(e - 0.9) < 1e-4
    assert [f for f, _, _ in c.table] == [0.25, 1.0, 4.0]
    assert c.table[1][2] == c.achieved
    assert c.table[0][2] < c.table[1][2] < c.table[2][2]  # harder impacts are less damped


@pytest.mark.parametrize("gamma", [1.0, 10.0])
def test_kernel_restitution_agrees_with_the_integrator_of_restitution_py(gamma):
    """At dt = 1e-5 restitution.py's scheme is within 1e-3 of the exact e (its stated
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
    """dt = 0.01, speed 8: γ ≤ 1/(6·dt) = 16.7 gives e = 0.0356 at least (measured)."""
    sc = load_scene(None, ["dynamics.restitution=0.01", "dynamics.dt=0.01",
                           "dynamics.restitution_speed=8"])
    with pytest.raises(ConfigError, match=r"reachable: 0\.0356\d+ \(γ = 16\.6667") as err:
        R.choose_gamma(sc)
    assert "\n" not in str(err.value)


def test_a_rise_of_e_with_gamma_is_found_not_assumed_away():
    """dt = 0.005 near sticking: measured e(10.8536) = 0.009643 < e(10.878) = 0.009765."""
    sc = load_scene(None, ["dynamics.restitution=0.0097", "dynamics.dt=0.005",
                           "dynamics.restitution_speed=2"])
    with pytest.raises(ConfigError, match="rises with γ"):
        R.choose_gamma(sc)


def test_e_inside_a_jump_of_the_scheme_is_refused():
    """At dt = 1e-3 the scheme's e(γ) jumps from 0.898789 to 0.897049 near γ = 0.968."""
    with pytest.raises(ConfigError, match="jumps from 0.8987"):
        R.choose_gamma(load_scene(None, ["dynamics.restitution=0.898"]))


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
        np.testing.assert_array_equal(a["table_e"], [e for _, _, e in c.table])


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
