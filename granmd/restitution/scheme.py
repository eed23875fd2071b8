"""The head-on collision integrated apart from the engine: what a damping γ means.

Two grains approach along a line, each with kinetic energy KE (relative speed 2√(2KE)), from
contact at r = r_c. The separation r obeys r̈ = 2(F_sf(r) − γṙ) (m = 1, reduced mass ½), which
is integrated with the kernel's scheme: velocity Verlet with the damping evaluated from the
half-step velocity. e = ṙ_out/|ṙ_in| when the pair separates past r_c again; a pair that does not
get back to r_c within ``t_max`` is overdamped (e = 0).

The work is bounded: at most MAX_STEPS steps, so a step below t_max/MAX_STEPS (5·10⁻⁶ at the
default t_max) is replaced by that one. The scheme's e is then within 10⁻³ of the exact one
(tests/test_dynamics.py measures that at dt = 10⁻⁵), and the report takes ≤ 0.2 s at any dt.
"""

from __future__ import annotations

import math

from numba import njit

from granmd.effects.lj import lj_force
from granmd.jit import locked_cache

#: Most steps one collision is integrated with (≈ 20 ns each, measured): at most 0.2 s.
MAX_STEPS = 10_000_000


@locked_cache
@njit(cache=True)
def _head_on(rc, f_rc, gamma, v_rel, dt, t_max, sij=1.0, inv_mu=2.0):
    """r̈ = (F_sf(r/s)/s − γṙ)/μ from contact r = s·r_c; (e, contact time)."""
    rc = rc * sij
    r = rc
    u = -v_rel  # ṙ < 0: approaching

    def force(r, u):
        ir2 = sij * sij / (r * r)
        ir6 = ir2 * ir2 * ir2
        fr = 24.0 * ir6 * (2.0 * ir6 - 1.0) / r - f_rc / sij
        return inv_mu * (fr - gamma * u)

    uh = u
    a = force(r, uh)
    t = 0.0
    while t < t_max:
        uh = u + 0.5 * dt * a
        r = r + dt * uh
        t += dt
        if r >= rc and uh > 0.0:
            return uh / v_rel, t
        a = force(r, uh)
        u = uh + 0.5 * dt * a
    return 0.0, -1.0


def restitution(rc: float, gamma: float, ke: float, dt: float, t_max: float = 50.0):
    """(e, contact time) of a head-on collision; contact time −1 when the pair never separates.

    The returned velocity is the half-step velocity of the step that crosses r_c, where the
    force (zero at r_c) no longer acts. The step is at least t_max/MAX_STEPS.
    """
    if ke <= 0.0:
        return math.nan, -1.0
    v_rel = 2.0 * math.sqrt(2.0 * ke)
    e, t = _head_on(rc, lj_force(rc), gamma, v_rel, max(dt, t_max / MAX_STEPS), t_max)
    return float(e), float(t)


def restitution_at(rc: float, gamma: float, energy: float, dt: float, sij: float = 1.0,
                   mu: float = 0.5, t_max: float = 50.0) -> float:
    """e of a head-on collision of a pair of size s_ij = σ_ij/σ and reduced mass μ with
    ``energy`` in its centre-of-mass frame (½μ·v_rel²), by the same scheme as
    :func:`restitution` (which is the pair of base grains, μ = ½, energy 2·KE)."""
    if energy <= 0.0:
        return math.nan
    v_rel = math.sqrt(2.0 * energy / mu)
    return float(_head_on(rc, lj_force(rc), gamma, v_rel, max(dt, t_max / MAX_STEPS), t_max,
                          sij, 1.0 / mu)[0])


def restitution_reference(rc: float, gamma: float, ke: float, t_max: float = 50.0,
                          rtol: float = 1e-11) -> float:
    """The same collision integrated by scipy's DOP853 to high accuracy (tests' reference)."""
    from scipy.integrate import solve_ivp

    f_rc = lj_force(rc)
    v_rel = 2.0 * math.sqrt(2.0 * ke)

    def rhs(t, y):
        r, u = y
        return [u, 2.0 * (lj_force(r) - f_rc - gamma * u)]

    def out(t, y):
        return y[0] - rc

    out.terminal = True
    out.direction = 1.0
    sol = solve_ivp(rhs, (0.0, t_max), [rc * (1 - 1e-12), -v_rel], method="DOP853", rtol=rtol,
                    atol=1e-13, events=out)
    if not sol.t_events[0].size:
        return 0.0
    return float(sol.y_events[0][0][1] / v_rel)
