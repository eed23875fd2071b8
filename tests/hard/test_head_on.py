"""A head-on pair at KE 1000 each, γ = 0: one collision that the default step cannot resolve."""

import numpy as np
import pytest

from . import cases


@pytest.fixture(scope="module")
def adaptive():
    return cases.head_on(adaptive=True)


@pytest.mark.slow
def test_adaptive_step_conserves_energy_within_1e_3(adaptive):
    """The issue's target: |E − E0|/E0 < 1e-3 at every step of the collision (measured 2.7e-4:
    Verlet's excursion ≈ 0.6·η² of the pair's energy at η = 0.02)."""
    d = adaptive.data
    assert d["status"] == 0 and d["finite"]
    assert adaptive.energy_error < 1e-3
    # what is left after the collision is far smaller: the step-change asymmetry is predicted away
    assert d["after_error"] < 1e-4


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
def test_default_step_is_refused_with_the_step_that_would_resolve_it():
    """At the default dt the collision has ω·dt ≈ 1.35 at r_min (2.4 % of E would be lost in one
    collision): the run is refused before it starts, naming ω·dt, the closest approach, and a dt
    that passes; that dt is accepted and conserves the energy left after the collision."""
    with pytest.raises(cases.GranmdError) as err:
        cases.head_on(adaptive=False)
    text = str(err.value)
    assert "ω·dt = 1.35" in text and "r = 0.594σ" in text and "dynamics.adaptive" in text
    dt = float(text.rsplit("dynamics.dt ≤ ", 1)[1])
    assert 0.5e-3 < dt <= 0.7 / (1.353 / 1e-3)
    out = cases.head_on(adaptive=False, dt=dt)
    assert out.data["status"] == 0 and out.data["after_error"] < 1e-4


@pytest.mark.slow
def test_fixed_step_error_shrinks_as_dt_squared():
    """Without the adaptive step a fixed dt small enough is accurate: velocity Verlet's energy
    excursion ∝ dt², so dt = 1e-4 → 1e-5 must cut it by ≈ 100 (asserted > 50)."""
    a = cases.head_on(adaptive=False, dt=1e-4)
    b = cases.head_on(adaptive=False, dt=1e-5)
    assert a.energy_error < 1e-3
    assert a.energy_error / b.energy_error > 50


def test_the_check_counts_the_safeguards_and_the_gas_energy():
    """The turning point solves U_sf(r) = E; slow time down active there divides the step
    (accepted), and a two-grain gas cannot put more than its whole kinetic energy in a pair."""
    from granmd import resolution
    from granmd.effects.lj import shifted_force_energy

    rc = 2 ** (1 / 6)
    r = resolution.closest_approach(2000.0, rc)
    assert float(shifted_force_energy(r, rc)) == pytest.approx(2000.0, rel=1e-12)
    slow = cases.scene("system.n_particles=2", "system.lx=30", "system.ly=30",
                       "dynamics.damping=0", "system.initial_ke=1000",
                       "safeguards.slow_time_down=true", "safeguards.close_distance=0.7")
    v = np.array([[44.72, 0.0], [-44.72, 0.0]])
    resolution.check_resolution(slow, v)  # ω·dt/100 ≈ 0.014: accepted
    energy, why = resolution.hardest_collision(slow, v)
    assert energy == pytest.approx(2000.0, rel=1e-3) and "two fastest" in why
    plain = cases.scene("system.n_particles=2", "system.lx=30", "system.ly=30",
                        "dynamics.damping=0", "system.initial_ke=1000")
    with pytest.raises(cases.GranmdError):
        resolution.check_resolution(plain, v)
