"""``granmd accuracy``: integrator order, missed pairs, kicks at the scene's rate, the command.

Runs are short (≤ 0.5 τ of 64 grains); the kernels come from the on-disk cache after the first
test session.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from granmd.studies.accuracy import AccuracyStudy, Setting, fitted_order, pareto_front
from granmd.cli import main
from conftest import scene


@pytest.fixture(scope="module")
def default_study():
    """The dt sweep of the default scene over 0.5 τ (one timed run each)."""
    return AccuracyStudy(horizon=0.5, repeats=1, neighbors=False).compute(scene())


@pytest.mark.slow
def test_energy_error_at_zero_damping_is_second_order(default_study):
    # Velocity Verlet is symplectic and second order: with γ = 0 the energy error about E(0)
    # scales as dt² (the shifted-force potential has a continuous force, so no O(dt) kick at r_c).
    # Five halvings span a factor 1000 in error, so a slope outside 1.8–2.2 is not noise.
    assert 1.8 <= default_study.order["energy"] <= 2.2
    rows = [r for r in default_study.rows if r["group"] in ("dt", "reference")]
    errs = [r["energy_rms"] for r in sorted(rows, key=lambda r: -r["dt"])]
    assert all(a > b for a, b in zip(errs, errs[1:]))


@pytest.mark.slow
def test_damping_scheme_is_first_order_or_better_in_temperature(default_study):
    # The damping force uses the half-step velocity v(n+½), an O(dt) error in the force, and it
    # switches on abruptly at r_c: T(t) before chaos (t ≤ t_p) must converge at least linearly
    # (measured ≈ 1.0–1.1); 0.9 leaves room for the scatter of collisions resolved at other
    # phases of a step.
    assert default_study.order["early_temperature"] >= 0.9


@pytest.mark.slow
def test_position_horizon_is_one_lyapunov_time(default_study):
    st = default_study
    if st.lyapunov > 0:
        assert st.position_horizon <= 1.0 / st.lyapunov + 1e-12
    else:
        assert st.position_horizon == pytest.approx(st.horizon)
    assert st.position_horizon in set(st.sample_times)


@pytest.mark.slow
def test_safety_never_misses_a_pair_and_a_stale_list_does():
    # Hot grains (T = 50, speed ≈ 10σ/τ) and the thinnest skin (radius 1.3 r_c, half skin
    # 0.17σ): in 100 steps of 0.001 a grain moves ≈ 1σ, far beyond the half skin, so a list
    # rebuilt only every 100 steps must miss interacting pairs; with the displacement safety the
    # list is rebuilt in time and misses none (Allen & Tildesley §5.3).
    sc = scene("system.initial_ke=50", "system.n_particles=120", "dynamics.damping=0")
    st = AccuracyStudy(horizon=0.2, repeats=1)
    st._prepare(sc)
    safe = st.trajectory(Setting(1.0, 1.3, 100), missed=True, samples=False)
    unsafe = st.trajectory(Setting(1.0, 1.3, 100, safe=False), missed=True, samples=False)
    assert safe.missed_samples > 100 and safe.ok
    assert safe.missed == 0 and safe.pairs > 0
    # the stale list misses pairs from its first samples on (and the run may then blow up: the
    # seed's failure mode, grains passing into each other until the KE guard stops it)
    assert unsafe.missed_samples > 10 and unsafe.missed > 0


def test_python_kicks_keep_the_energy_budget():
    # Kicks applied from Python at the scene's rate are booked in the budget: at γ = 0 the
    # budget E − E_kicks is conserved to the integrator's accuracy (≈ 1e-5 at dt = 0.001 for
    # this gas, see the default study), although the kicks themselves move E by O(E).
    sc = scene("kicks.enabled=true", "kicks.desired_ke=5.05")
    st = AccuracyStudy(horizon=0.3, repeats=1)
    st._prepare(sc)
    tr = st.trajectory(Setting(1.0, 3.0, 10), damping=0.0, samples=False)
    assert len(tr.kick_steps) == 300
    assert abs(tr.kick_energy.sum()) > 1.0
    assert st.energy_errors(tr)["energy_rms"] < 1e-3
    # the same kicks land at the same times in a run with half the step
    half = st.trajectory(Setting(0.5, 3.0, 10), damping=0.0, samples=False)
    assert np.array_equal(half.kick_steps, 2 * tr.kick_steps)


def test_fitted_order_recovers_a_known_order():
    h = np.array([2.0, 1.0, 0.5, 0.25, 0.125])
    assert fitted_order(h, 3.0 * h**2) == pytest.approx(2.0, abs=1e-6)
    # the reference's own error removed: err = C(h − h_ref)
    assert fitted_order(h, 0.5 * (h - 0.0625), 0.0625) == pytest.approx(1.0, abs=1e-6)
    assert math.isnan(fitted_order(h[:2], h[:2]))


def test_pareto_front():
    cost = [1.0, 2.0, 3.0, 4.0, math.nan]
    err = [0.5, 0.6, 0.1, 0.05, 0.001]
    assert pareto_front(cost, err).tolist() == [0, 2, 3]


@pytest.mark.slow
def test_command_json_and_plot(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text("[system]\nn_particles = 32\n")
    res = CliRunner().invoke(main, ["accuracy", str(path), "--horizon", "0.1", "--repeats", "1",
                                    "--tol", "0.5", "--json", "--plots", str(tmp_path / "p")])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    groups = {r["group"] for r in doc["rows"]}
    assert {"dt", "neighbours", "unsafe", "reference"} <= groups
    assert len([r for r in doc["rows"] if r["group"] == "unsafe"]) == 9
    assert all(r["cost"] is None or r["cost"] > 0 for r in doc["rows"])
    rec = doc["recommendation"]
    assert rec is not None and rec["dt"] > 0
    assert (tmp_path / "p" / "accuracy.png").stat().st_size > 10_000


def test_command_rejects_a_bad_horizon(tmp_path):
    res = CliRunner().invoke(main, ["accuracy", "configs/default.toml", "--horizon", "-1"])
    assert res.exit_code == 2
    assert res.output.strip().count("\n") == 0 and "--horizon" in res.output


@pytest.mark.slow
def test_replayed_kicks_are_the_kernels_own():
    """The study replays the kicks the kernel draws: at the scene's dt, unsorted, a run kicked from
    Python equals the kernel's kicked run bit for bit (the kernel kicks after the second half
    kick, the replay right after the step returns: the same point of the step)."""
    from granmd.simulation import Simulation
    from granmd.studies.accuracy.kicks import apply_kicks, kick_sequence, kick_steps

    kicked = scene("kicks.enabled=true", "output.steps_per_display=1000")
    native = Simulation(kicked, threads=1)
    kicks = kick_sequence(kicked, 0.2, native.books.rng)
    native.start()
    native.run_until(200)
    quiet = Simulation(scene("kicks.enabled=false", "output.steps_per_display=1000"), threads=1,
                       initial=native.initial)
    quiet.start()
    steps = kick_steps(len(kicks[0]), kicked.dynamics.dt, kicked.dynamics.dt)
    energy = np.zeros(len(steps))
    k = 0
    for step in range(1, 201):
        quiet.run_until(step)
        k = apply_kicks(quiet, kicks, steps, step, k, energy)
    assert k == 200 and native.counter("kicks") == 200
    assert np.array_equal(quiet.x, native.x) and np.array_equal(quiet.v, native.v)
