"""A head-on pair at KE 1000 each, γ = 0: one collision that the default step cannot resolve."""

import numpy as np
import pytest

from . import cases


@pytest.fixture(scope="module")
def adaptive():
    return cases.head_on(adaptive=True)


def test_adaptive_step_conserves_energy_within_1e_3(adaptive):
    """The issue's target: |E − E0|/E0 < 1e-3 at every step of the collision (measured 2.7e-4:
    Verlet's excursion ≈ 0.6·η² of the pair's energy at η = 0.02)."""
    d = adaptive.data
    assert d["status"] == 0 and d["finite"]
    assert adaptive.energy_error < 1e-3
    # what is left after the collision is far smaller: the step-change asymmetry is predicted away
    assert d["after_error"] < 1e-4


def test_adaptive_step_resolves_the_turning_point_and_exchanges_velocities(adaptive):
    """Equal masses head on: the grains swap velocities; at the turning point all 2000 ε of the
    pair is potential energy (its largest sampled U within 0.5 % of 2000 ε shows steps short enough
    to land near r_min ≈ 0.594σ)."""
    d = adaptive.data
    v0 = d["v0"]
    np.testing.assert_allclose(d["v_after"], [[-v0, 0.0], [v0, 0.0]], rtol=0, atol=1e-3 * v0)
    assert d["u_max"] == pytest.approx(2000.0, rel=5e-3)
    assert 0.59 < d["r_min"] < 0.60
    # every step was shortened: max_move = 0.01σ at |v| = 44.7 already asks dt ≤ 2.2e-4
    assert d["slowed"] == d["steps"]


def test_adaptive_time_is_the_sum_of_the_steps(adaptive):
    """Before contact grain 0 flies freely at v0 with steps of varying length (dt ≤ 0.01σ/|v|);
    velocity Verlet moves a free grain exactly, so x = 13.5 + v0·t holds to rounding (1e-12σ)
    only if the output's t is the exact sum of the steps taken. The steps return to no more than
    the scene's dt and shrink to ≈ η/ω(r_min) = 1.5e-5 at the turning point."""
    d = adaptive.data
    assert d["free_flight_samples"] > 50
    assert d["free_flight_dev"] < 1e-12
    dts = d["dts"]
    assert dts.max() <= 0.001
    omega_min = np.sqrt(2 * 4 * (156 * d["r_min"] ** -14 - 42 * d["r_min"] ** -8))
    assert dts.min() == pytest.approx(0.02 / omega_min, rel=0.2)


@pytest.mark.xfail(strict=True, reason=(
    "gap (config.py/engine): at the default dt the collision has ω·dt ≈ 1.3 at r_min; granmd "
    "neither refuses the scene nor stops it: the run completes with a 3.7 % energy excursion and "
    "2.4 % left after one collision; the KE-jump guard (factor 100) cannot see a few per cent"))
def test_default_step_is_refused_guarded_or_accurate():
    try:
        out = cases.head_on(adaptive=False)
    except cases.GranmdError:
        return  # refused: acceptable
    assert out.data["status"] >= 10 or out.energy_error < 1e-3


def test_fixed_step_error_shrinks_as_dt_squared():
    """Without the adaptive step a fixed dt small enough is accurate: velocity Verlet's energy
    excursion ∝ dt², so dt = 1e-4 → 1e-5 must cut it by ≈ 100 (asserted > 50)."""
    a = cases.head_on(adaptive=False, dt=1e-4)
    b = cases.head_on(adaptive=False, dt=1e-5)
    assert a.energy_error < 1e-3
    assert a.energy_error / b.energy_error > 50
