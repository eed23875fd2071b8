"""Adhesion with a range beyond contact (granmd/effects/adhesion.py): the force and potential of
a pair at every distance, the list reaching the pull's range, energy conserved across capture
and escape, the contact law kept within contact, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from granmd.config import load_scene
from granmd.errors import ConfigError
from granmd.scene import InitialState
from granmd.simulation import Simulation

RC = 2 ** (1 / 6)
QUIET = ["output.steps_per_display=1000000", "output.observables_every=1000000"]
F, K = 2.0, 4.0  # a pull of 2 ε/σ that reaches f/k = 0.5σ beyond contact (skin: 0.34σ)


def scene(*overrides):
    return load_scene(None, ['contact.model="hooke"', "contact.kn=1000", "dynamics.restitution=1",
                             "system.initial_ke=1", "system.n_particles=2", f"adhesion.max_force={F}",
                             f"adhesion.stiffness={K}", *QUIET, *overrides])


def _pair(sc, r, v_rel=0.0):
    x = np.array([[10.0, 10.0], [10.0 + r, 10.0]])
    v = np.array([[0.5 * v_rel, 0.0], [-0.5 * v_rel, 0.0]])
    sim = Simulation(sc, initial=InitialState(x, v, "file"))
    f, u, _ = sim.evaluate_forces()[:3]
    return f[0, 0], u


@pytest.mark.slow
@pytest.mark.parametrize("gap", [-0.01, 0.0, 0.1, 0.45, 0.49, 0.51, 0.8])
def test_the_pull_and_its_potential_at_every_distance(gap):
    """Grain 0 at the left; a positive F_x pulls it towards grain 1. Overlap 0.01: hooke's
    k_n δ = 10 against the pull f = 2; gaps 0.1–0.49: −(f + kδ) pulls, δ = −gap — 0.45 and 0.49
    lie beyond the skin (0.34σ), so the list must reach the pull's range; 0.51 and 0.8: beyond
    f/k, nothing. U: −f²/2k − fδ (in contact), −(f + kδ)²/2k (in range)."""
    fx, u = _pair(scene(), RC + gap)
    delta = -gap
    if delta >= 0.0:
        want_f = F - 1000.0 * delta  # pull minus the spring
        want_u = -F * F / (2 * K) - F * delta + 0.5 * 1000.0 * delta**2
    elif gap < F / K:
        want_f = F + K * delta
        want_u = -((F + K * delta) ** 2) / (2 * K)
    else:
        want_f = want_u = 0.0
    assert fx == pytest.approx(want_f, rel=1e-12, abs=1e-13)
    assert u == pytest.approx(want_u, rel=1e-12, abs=1e-13)


@pytest.mark.slow
def test_the_force_is_minus_the_gradient_of_the_potential():
    """Central differences of U over r, across the contact point and inside the range:
    F = −dU/dr to 1e-7 (the step 1e-5 gives O(h²) = 1e-10 errors away from the kinks at δ = 0
    and δ = −f/k, which the samples avoid)."""
    for r in (RC - 0.02, RC + 0.05, RC + 0.3):
        h = 1e-5
        u_plus, u_minus = _pair(scene(), r + h)[1], _pair(scene(), r - h)[1]
        fx = _pair(scene(), r)[0]
        assert -fx == pytest.approx(-(u_plus - u_minus) / (2 * h), rel=1e-7)


def _head_on(speed, *extra):
    """Two base grains 2σ apart approaching head on at relative speed ``speed``; after 20 τ:
    (their gap beyond contact, the largest |KE + U − KE₀| on the way, KE at the end)."""
    sc = scene("dynamics.dt=1e-4", "system.lx=40", "system.ly=40", *extra)
    x = np.array([[10.0, 10.0], [10.0 + RC + 2.0, 10.0]])
    v = np.array([[0.5 * speed, 0.0], [-0.5 * speed, 0.0]])
    sim = Simulation(sc, initial=InitialState(x, v, "file"))
    sim.start()
    ke0 = 0.25 * speed**2
    worst = 0.0
    for step in range(2000, 200001, 2000):
        sim.run_until(step)
        ke = 0.5 * float(np.sum(sim.v**2))
        worst = max(worst, abs(ke + float(sim.scratch.pe.sum()) - ke0))
    gap = abs(sim.x[1, 0] - sim.x[0, 0]) - RC
    return gap, worst, ke, ke0


@pytest.mark.slow
@pytest.mark.parametrize("speed", [0.3, 3.0])
def test_an_elastic_adhesive_pair_conserves_energy_and_leaves(speed):
    """e = 1 (no dashpot): the pull is conservative, so however deep its well (f²/2k = 0.5 ε at
    contact) the pair falls through it, rebounds and climbs out with its speed: it leaves, and
    KE + U is conserved to 2e-4 of its kinetic energy at dt = 1e-4."""
    gap, worst, ke, ke0 = _head_on(speed)
    assert gap > F / K
    assert worst < 2e-4 * ke0
    assert ke == pytest.approx(ke0, rel=2e-4)


@pytest.mark.slow
@pytest.mark.parametrize("speed, captured", [(0.3, True), (3.0, False)])
def test_a_dissipative_adhesive_pair_is_captured_when_slow(speed, captured):
    """e = 0.5: the dashpot takes 1 − e² = 3/4 of the impact's energy at the bottom of the
    well, so a slow pair (KE 0.02 ε against a 0.5 ε well) cannot climb out — it stays within
    the pull's reach — while a fast one (KE 2.25 ε) escapes."""
    gap = _head_on(speed, "dynamics.restitution=0.5")[0]
    assert (gap < F / K) == captured


@pytest.mark.slow
def test_friction_is_bounded_by_the_contact_law_alone():
    """An adhesive contact near the overlap where hooke's spring balances the pull (k_n δ = f),
    sliding (μ = 0.5, relative tangential speed 1, the spring's ξ past the bound after a few
    steps): its whole normal force k_n δ − f is near 0, yet the tangential force is μ·k_n δ,
    the bound of the contact law's own normal force (MercuryDPM's), not μ|k_n δ − f|."""
    sc = scene("friction.enabled=true", "friction.mu=0.5", "friction.kt=1000",
               "friction.gamma_t=0")
    delta = F / 1000.0
    x = np.array([[10.0, 10.0], [10.0 + RC - delta, 10.0]])
    v = np.array([[0.0, 0.5], [0.0, -0.5]])
    sim = Simulation(sc, initial=InitialState(x, v, "file"))
    sim.start()
    sim.run_until(5)
    d = sim.x[0] - sim.x[1]
    r = float(np.hypot(*d))
    n = d / r
    t = np.array([-n[1], n[0]])
    f = sim.grains.f[0]
    spring = 1000.0 * (RC - r)
    assert abs(f @ n - (spring - F)) < 1e-9 and abs(spring - F) < 0.05
    assert abs(f @ t) == pytest.approx(0.5 * spring, rel=1e-9)


def test_without_adhesion_the_kernel_has_no_reach():
    from granmd.effects import pair_reach

    assert pair_reach(load_scene(None, [])) == 0.0
    assert pair_reach(scene()) == pytest.approx(F / K)


@pytest.mark.parametrize("overrides, says", [
    (["adhesion.max_force=-1"], "adhesion.max_force"),
    (["adhesion.max_force=1"], "adhesion.stiffness > 0"),
    (["adhesion.stiffness=-2"], "adhesion.stiffness"),
    (["adhesion.max_force=10", "adhesion.stiffness=1", "system.lx=12", "system.ly=12"],
     "reach"),
])
def test_bad_adhesion_keys_are_refused_in_one_line(overrides, says):
    with pytest.raises(ConfigError, match=says) as err:
        load_scene(None, overrides)
    assert "\n" not in str(err.value)
