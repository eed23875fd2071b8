"""e of a head-on pair measured by the engine itself, at every phase of the step.

A pair that starts touching (r = r_c) meets its first in-contact position a whole step's travel
u_rel·dt deep; one that starts a fraction p of that travel apart meets it (1 − p)·u_rel·dt
deep. Where in a step the contact begins changes how many steps the dashpot acts and so e, by
≈ 2γ·dt·e at most (1.3-3.3·10⁻³ at dt = 10⁻³, e = 0.93-0.80). A run of many grains meets every
phase, so the e that describes it is the average over the phase, measured here at K evenly
spaced starts p = k/K, k = 0 … K − 1 (:func:`kernel_restitution_phases`).

All K pairs run in one Simulation of 2K grains: pair k on its own row y_k of a periodic box,
its two grains on that row approaching along x. A pair's force lies along its own row (dy = 0
exactly), rows are at least 2·r_c apart, so no pair ever meets another and each pair's run is
bit for bit that of a lone pair (tests/test_restitution.py checks it); one kernel run gives all K
phases. With ``dynamics.adaptive`` the step is global — each step is the shortest any contact
needs — so there the K pairs share it, as the grains of an adaptive run do, and a pair's steps
are those its neighbours' contacts set as well as its own (measured at the default scene,
e = 0.9: each phase's e within 1.3·10⁻³ of a lone pair's, their average within 5·10⁻⁵; K lone
runs took 100× longer); the phase unit is then the first step's travel.
"""

from __future__ import annotations

import numpy as np

#: Longest time a two-grain collision is followed in the engine before the pair is called stuck.
T_MAX = 50.0
#: Distance between two pairs' rows, in units of the pair's contact distance.
ROW_SPACING = 2.0


def pair_scene(scene, largest: float = 1.0, pairs: int = 1):
    """The scene e(γ) is measured on: ``pairs`` head-on pairs (2·pairs grains) at ``scene``'s
    cutoff_factor, dt and adaptive step, damping on (its γ is set per run), a periodic box large
    enough that no pair meets another, no kicks, silo or safeguards, guards off, no sorting, no
    frames or observations between start and end. ``largest`` ≠ 1: a scene of several sizes (up
    to ``largest``·r_c)."""
    from granmd.config import MAX_GAMMA_DT, MAX_STEPS, Scene

    d = scene.dynamics
    rc = scene.cutoff
    big = max(largest, 1.0)
    side = 40.0 * rc * big
    grains = {} if largest == 1.0 else {"dispersity": "uniform", "min": 0.1, "max": 10.0,
                                        "mass": scene.grains.mass}
    return Scene.model_validate({
        "grains": grains,
        "system": {"n_particles": 2 * pairs, "lx": side,
                   "ly": max(side, pairs * ROW_SPACING * rc * big), "initial_ke": 0.0,
                   "cutoff_factor": scene.system.cutoff_factor},
        "dynamics": {"damping": min(1.0, MAX_GAMMA_DT / d.dt), "dt": d.dt,
                     "adaptive": d.adaptive, "max_move": d.max_move},
        "neighbors": {"radius_factor": 1.3, "sort_from": 0},
        "output": {"steps_per_display": MAX_STEPS, "observables_every": MAX_STEPS,
                   "flush_every": 1},
        "guards": {"ke_jump_factor": 0.0, "collision_resolution": 0.0}})


def _run_pairs(scene, gamma: float, speed: float, phases, t_max: float, sizes, notice=None):
    """e of one head-on pair per entry of ``phases`` (p: the pair starts p·u_rel·dt₀ apart from
    contact), all in one Simulation; 0 for a pair still together after ``t_max``."""
    from granmd.errors import GranmdError
    from granmd.scene import InitialState, masses_for
    from granmd.simulation import Simulation

    phases = np.asarray(phases, dtype=float)
    k = phases.size
    size = np.array(sizes if sizes is not None else (1.0, 1.0), dtype=float)
    pair = pair_scene(scene, float(size.max()) if sizes is not None else 1.0, k)
    rc, side, dt = pair.cutoff * float(size.mean()), pair.system.lx, pair.dynamics.dt
    m = masses_for(pair, size) if sizes is not None else np.ones(2)
    w = 2.0 * speed / (m[0] + m[1])
    v1, v2 = w * m[1], -w * m[0]  # relative speed 2u, centre of mass at rest
    dt0 = min(dt, pair.dynamics.max_move / max(abs(v1), abs(v2))) if pair.dynamics.adaptive \
        else dt
    half = 0.5 * (rc + phases * 2.0 * speed * dt0)
    c, rows = 0.5 * side, (np.arange(k) + 0.5) * (pair.system.ly / k)
    x = np.empty((2 * k, 2))
    x[0::2, 0], x[1::2, 0] = c - half, c + half
    x[0::2, 1] = x[1::2, 1] = rows
    v = np.zeros((2 * k, 2))
    v[0::2, 0], v[1::2, 0] = v1, v2
    if sizes is None:
        initial = InitialState(x, v, "pair")
    else:
        initial = InitialState(x, v, "pair", size=np.tile(size, k), mass=np.tile(m, k))
    sim = Simulation(pair, threads=1, initial=initial, notice=notice)
    sim.set_param("gamma", gamma)
    sim.start()
    chunk = max(1, int(0.25 * rc / (speed * dt)))  # a free grain moves ≤ r_c/4 in a chunk
    e = np.full(k, np.nan)
    step = 0
    while sim.time < t_max:
        step += chunk
        status = sim.run_until(step)
        if status.is_fault:
            raise GranmdError(f"dynamics.restitution: the two-grain run at γ = {gamma:g} "
                              f"stopped: {status.description}")
        x, v = sim.positions(), sim.velocities()
        dx = x[1::2, 0] - x[0::2, 0]
        dx -= side * np.rint(dx / side)
        dv = v[1::2, 0] - v[0::2, 0]
        apart = np.isnan(e) & (np.abs(dx) > rc) & (dx * dv > 0.0)
        # recorded once, at the first look after the pair separated: a receding pair moves
        # freely until it could come round the box, many chunks later
        e[apart] = np.copysign(dv[apart], dx[apart]) / (2.0 * speed)
        if not np.isnan(e).any():
            break
    return np.where(np.isnan(e), 0.0, e)


def kernel_restitution(scene, gamma: float, speed: float, t_max: float = T_MAX,
                       sizes: tuple[float, float] | None = None, phase: float = 0.0) -> float:
    """e of a head-on pair in the engine: two grains of :func:`pair_scene` start ``phase`` of
    one step's travel 2u·dt apart from contact (0: touching, r = r_c), each at ``speed``
    towards the other, with damping ``gamma``; the run goes on until they are apart (r > r_c)
    and receding, e = (v₂ − v₁)·x̂ / 2u. 0 when they are still together after ``t_max``
    (stuck). ``sizes``: the two grains' d/r_c (masses by ``grains.mass``), at contact
    (d₁ + d₂)/2, approaching at the relative speed 2u in their centre-of-mass frame."""
    return float(_run_pairs(scene, gamma, speed, [phase], t_max, sizes)[0])


def kernel_restitution_phases(scene, gamma: float, speed: float, phases: int,
                              t_max: float = T_MAX, sizes: tuple[float, float] | None = None,
                              notice=None) -> np.ndarray:
    """e of :func:`kernel_restitution` at the ``phases`` starts p = k/phases, k = 0 …
    phases − 1: one Simulation of 2·phases grains (with ``dynamics.adaptive`` sharing its step,
    see above). ``notice``: the compile notice of the Simulation."""
    return _run_pairs(scene, gamma, speed, np.arange(phases) / phases, t_max, sizes, notice)


__all__ = ["T_MAX", "pair_scene", "kernel_restitution", "kernel_restitution_phases"]
