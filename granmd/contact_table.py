"""The coefficient of restitution a scene's contact law gives, measured in the engine: a head-on
pair of two grains of given sizes, run by the scene's own kernel (its law, dt and damping),
from touching until apart. For the hooke and hertz laws with ``dynamics.restitution`` the
result should be e for every pair and speed (the point of those laws); the table shows how
close the integrator comes. For WCA see granmd/restitution.py, whose γ it chooses.
"""

from __future__ import annotations

import math

import numpy as np

#: Speeds of the table, in units of the scene's impact speed (as granmd.restitution's).
TABLE_FACTORS = (0.25, 1.0, 4.0)
#: Longest a collision is followed before the pair is called stuck.
T_MAX = 50.0


def pair_scene(scene, sizes: tuple[float, float]):
    """``scene`` reduced to two grains of d/r_c = ``sizes`` in a periodic box that holds them
    alone: its contact law, dynamics, cutoff and grain masses; no kicks, silo, friction,
    safeguards or output between start and end."""
    from granmd.config import MAX_STEPS, Scene

    small, large = min(sizes), max(sizes)
    side = 40.0 * scene.cutoff * max(large, 1.0)
    grains = {} if small == large == 1.0 else {"dispersity": "uniform", "min": small,
                                               "max": large, "mass": scene.grains.mass}
    d = scene.dynamics
    return Scene.model_validate({
        "grains": grains,
        "system": {"n_particles": 2, "lx": side, "ly": side, "initial_ke": 0.0,
                   "cutoff_factor": scene.system.cutoff_factor},
        "contact": scene.contact.model_dump(),
        "dynamics": {"damping": d.damping, "restitution": d.restitution,
                     "restitution_speed": _speed(scene), "dt": d.dt},
        "output": {"steps_per_display": MAX_STEPS, "observables_every": MAX_STEPS,
                   "flush_every": 1},
        "guards": {"ke_jump_factor": 0.0, "collision_resolution": 0.0}})


def _speed(scene) -> float:
    u = scene.dynamics.restitution_speed
    return u if u > 0.0 else math.sqrt(2.0 * scene.system.initial_ke)


def head_on(scene, speed: float, sizes: tuple[float, float] = (1.0, 1.0),
            phase: float = 0.0) -> float:
    """e of two grains of d/r_c = ``sizes`` (masses by ``grains.mass``) that approach at
    relative speed 2·``speed`` in their centre-of-mass frame, in ``scene``'s kernel, starting
    ``phase`` (0–1) of one step's relative travel apart from touching (where in a step the
    contact begins): (v₂ − v₁)·x̂ / 2u once they are apart and receding; 0 if still together
    after T_MAX."""
    from granmd.scene import InitialState, masses_for
    from granmd.simulation import Simulation

    size = np.array(sizes, dtype=float)
    pair = pair_scene(scene, sizes)
    contact = pair.cutoff * float(size.mean())
    side, dt = pair.system.lx, pair.dynamics.dt
    c = 0.5 * side
    gap = contact + phase * 2.0 * speed * dt
    x = np.array([[c - 0.5 * gap, c], [c + 0.5 * gap, c]])
    if not pair.sized:
        initial = InitialState(x, np.array([[speed, 0.0], [-speed, 0.0]]), "pair")
    else:
        m = masses_for(pair, size)
        w = 2.0 * speed / (m[0] + m[1])
        initial = InitialState(x, np.array([[w * m[1], 0.0], [-w * m[0], 0.0]]), "pair",
                               size=size, mass=m)
    sim = Simulation(pair, threads=1, initial=initial)
    sim.start()
    chunk = max(1, int(0.25 * contact / (speed * dt)))
    step = 0
    while sim.time < T_MAX:
        step += chunk
        sim.run_until(step)
        xs, vs = sim.positions(), sim.velocities()
        dx = xs[1, 0] - xs[0, 0]
        dx -= side * np.rint(dx / side)
        dv = vs[1, 0] - vs[0, 0]
        if abs(dx) > contact and dx * dv > 0.0:
            return float(math.copysign(dv, dx) / (2.0 * speed))
    return 0.0


def size_pairs(scene) -> tuple:
    """(name, d₁/r_c, d₂/r_c) of the small–small, small–large and large–large pairs (one pair
    of base grains for one size)."""
    from granmd.restitution import size_pairs as pairs

    return pairs(scene) or (("base-base", 1.0, 1.0),)


def table(scene) -> list[tuple]:
    """(pair, d₁/r_c, d₂/r_c, speed factor, speed, e) for each size pair and TABLE_FACTORS."""
    u = _speed(scene)
    return [(name, a, b, f, f * u, head_on(scene, f * u, (a, b)))
            for name, a, b in size_pairs(scene) for f in TABLE_FACTORS]
