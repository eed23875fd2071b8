"""Coefficient of restitution of a head-on pair: what a damping γ means.

Two grains approach along a line, each with kinetic energy KE (relative speed 2√(2KE)), from
contact at r = r_c. The separation r obeys r̈ = 2(F_sf(r) − γṙ) (m = 1, reduced mass ½), which
is integrated with the kernel's scheme: velocity Verlet with the damping evaluated from the
half-step velocity. e = ṙ_out/|ṙ_in| when the pair separates past r_c again; a pair that does not
get back to r_c within ``t_max`` is overdamped (e = 0).

The work is bounded: at most MAX_STEPS steps, so a step below t_max/MAX_STEPS (5·10⁻⁶ at the
default t_max) is replaced by that one. The scheme's e is then within 10⁻³ of the exact one
(tests/test_dynamics.py measures that at dt = 10⁻⁵), and the report takes ≤ 0.2 s at any dt.

The other way, restitution as an input (``dynamics.restitution = e``): γ is the damping with
which a head-on pair of grains, each approaching at the speed u = ``dynamics.restitution_speed``
in the pair's centre-of-mass frame (relative speed 2u; default u = √(2·initial_ke), a grain of
mass 1 with the scene's initial kinetic energy), separates with e = ṙ_out/|ṙ_in| — the normal
coefficient of restitution of LAMMPS ``pair granular`` (``damping coeff_restitution``) and of
MercuryDPM's ``setStiffnessAndRestitutionCoefficient``, there for a linear spring, here measured
for the WCA + dashpot contact. e(γ) is measured by the engine itself (:func:`kernel_restitution`:
a two-grain Simulation at the scene's dt, cutoff_factor and adaptive setting) and γ found by
bisection on log γ (:func:`choose_gamma`). e decreases with γ (the dashpot removes more of the
pair's energy); the search checks that on the values it measures instead of assuming it. At a
finite dt e(γ) has small jumps, ≈ 2γ·dt·e (measured: 1.3-3.3·10⁻³ at dt = 10⁻³, e = 0.93-0.80),
where the step on which the pair leaves r_c changes and the dashpot acts one step less; an e
inside such a jump is refused with it.

Grains of several sizes: γ is chosen on the pair of base-size grains (d = r_c, m = 1) and is the
same for every pair; e of a WCA + dashpot contact depends on the pair's size and mass (its
contact time scales as σ_ij·√μ while γ stays), so the report adds e of small–small, small–large
and large–large pairs (bidisperse: d = r_c and size_ratio·r_c; uniform: min and max; lognormal:
the 5 % and 95 % quantiles), each at the same relative speed 2u and the three speed factors, run
in the engine the same way (:func:`kernel_restitution` with ``sizes``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from granmd.effects.lj import lj_force

#: Most steps one collision is integrated with (≈ 20 ns each, measured): at most 0.2 s.
MAX_STEPS = 10_000_000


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


#: Longest time a two-grain collision is followed in the engine before the pair is called stuck.
T_MAX = 50.0
#: e is found to within this of the requested value (the bisection stops there or when γ's
#: bracket has shrunk to rounding).
E_TOLERANCE = 1e-7
#: The smallest γ tried, relative to the largest (the explicit damping's stability limit).
GAMMA_SPAN = 1e-12
#: Speeds of the report's table, in units of the impact speed.
TABLE_FACTORS = (0.25, 1.0, 4.0)


def impact_speed(scene) -> float:
    """u: each grain's speed in the pair's centre-of-mass frame (relative speed 2u):
    ``dynamics.restitution_speed``, or √(2·initial_ke) when that is 0."""
    u = scene.dynamics.restitution_speed
    return u if u > 0.0 else math.sqrt(2.0 * scene.system.initial_ke)


def pair_scene(scene, largest: float = 1.0):
    """The two-grain scene e(γ) is measured on: ``scene``'s cutoff_factor, dt and adaptive step,
    damping on (its γ is set per run), a periodic box large enough that the pair meets nobody, no
    kicks, silo or safeguards, guards off, no frames or observations between start and end.
    ``largest`` > 1 or < 1: the scene of a pair of several sizes (up to ``largest``·r_c)."""
    from granmd.config import MAX_GAMMA_DT, MAX_STEPS, Scene

    d = scene.dynamics
    rc = scene.cutoff
    side = 40.0 * rc * max(largest, 1.0)
    grains = {} if largest == 1.0 else {"dispersity": "uniform", "min": 0.1, "max": 10.0,
                                        "mass": scene.grains.mass}
    return Scene.model_validate({
        "grains": grains,
        "system": {"n_particles": 2, "lx": side, "ly": side, "initial_ke": 0.0,
                   "cutoff_factor": scene.system.cutoff_factor},
        "dynamics": {"damping": min(1.0, MAX_GAMMA_DT / d.dt), "dt": d.dt,
                     "adaptive": d.adaptive, "max_move": d.max_move},
        "neighbors": {"radius_factor": 1.3},
        "output": {"steps_per_display": MAX_STEPS, "observables_every": MAX_STEPS,
                   "flush_every": 1},
        "guards": {"ke_jump_factor": 0.0, "collision_resolution": 0.0}})


def kernel_restitution(scene, gamma: float, speed: float, t_max: float = T_MAX,
                       sizes: tuple[float, float] | None = None) -> float:
    """e of a head-on pair in the engine: two grains of ``pair_scene(scene)`` start touching
    (r = r_c), each at ``speed`` towards the other, with damping ``gamma``; the run goes on until
    they are apart (r > r_c) and receding, e = (v₂ − v₁)·x̂ / 2u. 0 when they are still together
    after ``t_max`` (stuck). ``sizes``: the two grains' d/r_c (masses by ``grains.mass``), at
    contact (d₁ + d₂)/2, approaching at the relative speed 2u in their centre-of-mass frame."""
    import numpy as np

    from granmd.errors import GranmdError
    from granmd.scene import InitialState, masses_for
    from granmd.simulation import Simulation

    size = np.array(sizes if sizes is not None else (1.0, 1.0), dtype=float)
    pair = pair_scene(scene, float(size.max()) if sizes is not None else 1.0)
    rc, side, dt = pair.cutoff * float(size.mean()), pair.system.lx, pair.dynamics.dt
    c = 0.5 * side
    x = np.array([[c - 0.5 * rc, c], [c + 0.5 * rc, c]])
    if sizes is None:
        v = np.array([[speed, 0.0], [-speed, 0.0]])
        initial = InitialState(x, v, "pair")
    else:
        m = masses_for(pair, size)
        w = 2.0 * speed / (m[0] + m[1])
        v = np.array([[w * m[1], 0.0], [-w * m[0], 0.0]])
        initial = InitialState(x, v, "pair", size=size, mass=m)
    sim = Simulation(pair, threads=1, initial=initial)
    sim.set_param("gamma", gamma)
    sim.start()
    chunk = max(1, int(0.25 * rc / (speed * dt)))  # a free grain moves ≤ r_c/4 in a chunk
    step = 0
    while sim.time < t_max:
        step += chunk
        status = sim.run_until(step)
        if status.is_fault:
            raise GranmdError(f"dynamics.restitution: the two-grain run at γ = {gamma:g} "
                              f"stopped: {status.description}")
        x, v = sim.positions(), sim.velocities()
        dx = x[1, 0] - x[0, 0]
        dx -= side * np.rint(dx / side)
        dv = v[1, 0] - v[0, 0]
        if abs(dx) > rc and dx * dv > 0.0:
            return float(math.copysign(dv, dx) / (2.0 * speed))
    return 0.0


@dataclass(frozen=True)
class Chosen:
    """The γ chosen for ``restitution`` at impact ``speed``, and what it gives: ``table`` rows
    (speed factor, speed, e), ``reachable`` = (e at the largest stable γ, e at γ = 0)."""

    restitution: float
    speed: float
    gamma: float
    achieved: float
    dt: float
    table: tuple
    reachable: tuple
    pair_table: tuple = ()  # (pair, d₁/r_c, d₂/r_c, speed factor, e) for several sizes

    def record(self) -> dict:
        """Attributes of the output's ``/granmd/restitution`` (granmd.io.layout)."""
        out = {"restitution": self.restitution, "achieved": self.achieved,
               "speed": self.speed, "relative_speed": 2.0 * self.speed, "gamma": self.gamma,
               "dt": self.dt, "table_speed_factor": [r[0] for r in self.table],
               "table_speed": [r[1] for r in self.table], "table_e": [r[2] for r in self.table],
               "reachable_min": self.reachable[0], "reachable_max": self.reachable[1],
               "method": "bisection on log γ of the kernel's two-grain head-on run",
               "pairs": "base-size grains (d = r_c, m = 1)"}
        if self.pair_table:
            out.update({"pair_name": [r[0] for r in self.pair_table],
                        "pair_size_1": [r[1] for r in self.pair_table],
                        "pair_size_2": [r[2] for r in self.pair_table],
                        "pair_speed_factor": [r[3] for r in self.pair_table],
                        "pair_e": [r[4] for r in self.pair_table]})
        return out


_CHOSEN: dict = {}


def _key(scene) -> tuple:
    d = scene.dynamics
    return (d.restitution, impact_speed(scene), d.dt, scene.system.cutoff_factor, d.adaptive,
            d.max_move if d.adaptive else 0.0, size_pairs(scene), scene.grains.mass)


def size_pairs(scene) -> tuple:
    """(name, d₁/r_c, d₂/r_c) of the pairs whose e the report shows: none for one size."""
    g = scene.grains
    if g.dispersity == "bidisperse":
        small, large = 1.0, g.size_ratio
    elif g.dispersity == "uniform":
        small, large = g.min, g.max
    elif g.dispersity == "lognormal":
        s = math.sqrt(math.log1p(g.spread**2))
        small, large = math.exp(-0.5 * s * s - 1.645 * s), math.exp(-0.5 * s * s + 1.645 * s)
    else:
        return ()
    return (("small-small", small, small), ("small-large", small, large),
            ("large-large", large, large))


def choose_gamma(scene) -> Chosen:
    """γ with which the kernel's head-on pair at :func:`impact_speed` separates with
    e = ``dynamics.restitution`` (to E_TOLERANCE), once per (e, speed, dt, cutoff, adaptive)
    in a process. γ lies between 0 and the explicit damping's stability limit MAX_GAMMA_DT/dt;
    a restitution outside what that range gives is refused (ConfigError) with the range."""
    key = _key(scene)
    if key not in _CHOSEN:
        _CHOSEN[key] = _search(scene)
    return _CHOSEN[key]


def _search(scene) -> Chosen:
    from granmd.config import MAX_GAMMA_DT
    from granmd.errors import ConfigError

    target, u, dt = scene.dynamics.restitution, impact_speed(scene), scene.dynamics.dt
    seen = []  # (γ, e) measured, to check e decreases with γ

    def e_of(gamma):
        e = kernel_restitution(scene, gamma, u)
        seen.append((gamma, e))
        ordered = sorted(seen)
        for a, b in zip(ordered, ordered[1:]):
            if b[1] > a[1] + E_TOLERANCE:
                raise ConfigError(
                    f"dynamics.restitution = {target:g}: the scheme's e rises with γ at dt = "
                    f"{dt:g} (e({a[0]:.6g}) = {a[1]:.7f} < e({b[0]:.6g}) = {b[1]:.7f}), so no "
                    f"unique γ: a smaller dynamics.dt, or set dynamics.damping")
        return e

    g_max = MAX_GAMMA_DT / dt
    e_free, e_stiff = e_of(0.0), e_of(g_max)

    def refuse(why):
        raise ConfigError(
            f"dynamics.restitution = {target:g} cannot be reached at impact speed "
            f"{u:.6g} (dynamics.restitution_speed; relative {2 * u:.6g}) with dt = {dt:g}: {why}; "
            f"reachable: {e_stiff:.6f} (γ = {g_max:.6g}, the stability limit 1/(6·dt)) < e < "
            f"{e_free:.6f} (γ → 0, the scheme's own)")

    if target >= e_free:
        refuse("above what γ → 0 gives")
    if target < e_stiff:
        refuse("below what the largest stable γ gives" if e_stiff > 0.0 else
               "the pair sticks")
    lo, hi, e_lo, e_hi = None, g_max, None, e_stiff  # e(lo) > target ≥ e(hi)
    g = g_max
    while lo is None:
        g *= 0.1
        if g < g_max * GAMMA_SPAN:
            refuse(f"closer to e(γ → 0) than γ ≥ {g_max * GAMMA_SPAN:.3g} resolves")
        e = e_of(g)
        if e > target:
            lo, e_lo = g, e
        else:
            hi, e_hi = g, e
    best = (hi, e_hi) if abs(e_hi - target) < abs(e_lo - target) else (lo, e_lo)
    while abs(best[1] - target) > E_TOLERANCE and hi / lo - 1.0 > 1e-14:
        mid = math.sqrt(lo * hi)
        e = e_of(mid)
        if e > target:
            lo, e_lo = mid, e
        else:
            hi, e_hi = mid, e
        if abs(e - target) < abs(best[1] - target):
            best = (mid, e)
    gamma, achieved = best
    if abs(achieved - target) > 1e-6:
        if e_hi == 0.0:
            refuse(f"e jumps from {e_lo:.6f} to 0 at γ = {gamma:.6g} (the pair sticks beyond it)")
        refuse(f"the scheme's e jumps from {e_lo:.6f} to {e_hi:.6f} at γ = {gamma:.6g} (the "
               f"step on which the pair leaves r_c changes, and with it one step of the dashpot: "
               f"a jump ≈ 2γ·dt·e, so a smaller dynamics.dt narrows it)")
    table = tuple((f, f * u, kernel_restitution(scene, gamma, f * u)) for f in TABLE_FACTORS)
    pairs = tuple((name, a, b, f, kernel_restitution(scene, gamma, f * u, sizes=(a, b)))
                  for name, a, b in size_pairs(scene) for f in TABLE_FACTORS)
    return Chosen(target, u, gamma, achieved, dt, table, (e_stiff, e_free), pairs)


def damping_gamma(scene) -> float:
    """The damping γ of ``scene``'s kernel: ``dynamics.damping``, or the γ chosen for
    ``dynamics.restitution`` when that is set. The one place a scene's γ is read."""
    if scene.dynamics.restitution > 0.0:
        return choose_gamma(scene).gamma
    return scene.dynamics.damping


def fixed_damping(scene):
    """``scene`` with its restitution replaced by the γ chosen for it (unchanged when it sets
    damping): the same equations at any dt, for studies that vary dt."""
    if scene.dynamics.restitution == 0.0:
        return scene
    dyn = scene.dynamics.model_copy(update={"damping": damping_gamma(scene), "restitution": 0.0,
                                            "restitution_speed": 0.0})
    return scene.model_copy(update={"dynamics": dyn})


def describe(scene) -> str:
    """Line(s) for the start of a run: what the scene's γ does to a head-on pair; for a
    restitution scene, the γ chosen and a table of e at TABLE_FACTORS × the impact speed."""
    if scene.dynamics.restitution > 0.0:
        c = choose_gamma(scene)
        lines = [f"restitution: e = {c.restitution:g} at impact speed {c.speed:.6g} (each grain, "
                 f"centre-of-mass frame; relative {2 * c.speed:.6g}) gives γ = {c.gamma:.8g} "
                 f"(the kernel's two-grain run at dt = {c.dt:g}: e = {c.achieved:.7f}); a pair "
                 f"of base-size grains",
                 "  speed factor   speed        e"]
        lines += [f"  {f:<12g}   {v:<10.6g}   {e:.6f}" for f, v, e in c.table]
        if c.pair_table:
            lines.append("  pair          d1/r_c  d2/r_c  speed factor   e")
            lines += [f"  {name:<12}  {a:<6.4g}  {b:<6.4g}  {f:<12g}   {e:.6f}"
                      for name, a, b, f, e in c.pair_table]
        return "\n".join(lines)
    gamma = scene.dynamics.damping
    ke = scene.system.initial_ke
    if ke <= 0.0:
        return "restitution: no initial kinetic energy to collide with"
    e, t = restitution(scene.cutoff, gamma, ke, min(scene.dynamics.dt, 1e-4))
    if gamma == 0.0:
        return f"restitution: γ = 0, elastic collisions (e = {e:.4f})"
    if t < 0:
        return (f"restitution: γ = {gamma:g} is overdamped at KE {ke:g}: a head-on pair does not "
                f"separate (e = 0)")
    return f"restitution: γ = {gamma:g} gives e = {e:.3f} for a head-on pair at KE {ke:g} each"


__all__ = ["restitution", "restitution_reference", "describe", "impact_speed", "pair_scene",
           "kernel_restitution", "Chosen", "choose_gamma", "damping_gamma", "fixed_damping"]
