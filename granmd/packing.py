"""``initial.protocol``: dense packings on demand, for a fresh start in a periodic box.

**jam** — the protocol of C. S. O'Hern, L. E. Silbert, A. J. Liu & S. R. Nagel, "Jamming at zero
temperature and zero applied stress: the epitome of disorder", Phys. Rev. E 68, 011306 (2003):
N grains at uniformly random positions (the run's generator: x then y of each grain, overlaps
allowed, any area fraction up to 0.95), their energy minimised by FIRE (E. Bitzek et al.,
Phys. Rev. Lett. 97, 170201 (2006), standard parameters; :mod:`granmd.relax`) with the scene's
own repulsive contact — the engine's force code on the conservative copy of the scene (WCA,
hooke or hertz springs; no dashpot, no friction: a tangential spring has no energy to
minimise) — until no grain feels more than ``initial.force_tolerance``. Below the jamming point
φ_J (≈ 0.84 for disks of two sizes 1 : 1.4) the minimum has no overlaps and zero energy; above
it the grains are jammed, each contact compressed, and the coordination of the grains that are
not rattlers approaches the isostatic 2d = 4 as φ → φ_J⁺ (:mod:`granmd.analysis.coordination`).

**compress** — a slow isotropic compression with the scene's full contact law (its dashpot,
friction and rolling resistance included) and a Stokes drag F = −b·v on every grain
(``initial.compression_drag``, set as the scene's ``drag.coefficient``): random insertion without
overlaps at area fraction φ₀ = min(φ, START_AREA_FRACTION) in a box enlarged by √(φ/φ₀), then
every CHUNK steps the box and the positions shrink affinely so that φ grows at
``initial.compression_rate`` (the step's list rebuilt at once), until the scene's box; then it
runs on until at rest — no grain feels a net contact force above ``initial.force_tolerance``
and none moves faster than force_tolerance/b — or refuses after HOLD_TIME. The packing of a
frictional scene is held by tangential forces; the run starts from its positions with fresh
contacts (zero tangential springs), so it settles a little at its start.

Either way the run then starts from the packing with the velocities the scene draws (as after
random insertion), and the file's ``/granmd/relax`` group records what the protocol did.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numba import njit

from granmd import rng as _rng
from granmd.jit import locked_cache
from granmd.errors import InputFileError
from granmd.relax import JAM_ITERATIONS, Relaxation, relax

#: compress starts from random insertion at this area fraction (or the scene's, if lower).
START_AREA_FRACTION = 0.4
#: compress shrinks the box every this many steps.
CHUNK = 100
#: compress refuses a packing not at rest after this long at the scene's box (τ).
HOLD_TIME = 2000.0


@locked_cache
@njit(cache=True)
def _uniform_positions(n, lx, ly, state):
    """N positions uniform in the box, x then y of each grain."""
    x = np.empty((n, 2))
    for i in range(n):
        x[i, 0] = lx * _rng.uniform(state)
        x[i, 1] = ly * _rng.uniform(state)
    return x


def jammed_positions(scene, state, size, kernel=None) -> tuple[np.ndarray, Relaxation]:
    """``jam`` (module text): the packing's positions and what FIRE did."""
    s = scene.system
    x = _uniform_positions(s.n_particles, s.lx, s.ly, state)
    x, done = relax(scene, x, kernel, size, JAM_ITERATIONS, what="initial.protocol = 'jam'")
    return x, dataclasses.replace(done, protocol="jam")


def _compression_scene(scene, lx: float, ly: float):
    """The scene the compression runs: the box ``lx`` × ``ly``, the drag on, no kicks, nothing
    recorded, no stop."""
    big = 10**12
    return scene.model_copy(update={
        "system": scene.system.model_copy(update={"lx": lx, "ly": ly}),
        "kicks": scene.kicks.model_copy(update={"enabled": False}),
        "drag": scene.drag.model_copy(update={"coefficient": scene.initial.compression_drag}),
        "initial": scene.initial.model_copy(update={"protocol": "insert"}),
        "output": scene.output.model_copy(update={"steps_per_display": big,
                                                  "observables_every": big}),
        "run": scene.run.model_copy(update={"steps": big, "stop_temperature_fraction": 0.0})})


def _at_rest(sim, tol: float, drag: float) -> tuple[bool, float]:
    """Whether no grain feels a net contact force above ``tol`` nor moves faster than tol/b;
    and the largest such force."""
    f = float(np.max(np.hypot(sim.f[:, 0], sim.f[:, 1]))) if sim.n else 0.0
    v = float(np.max(np.hypot(sim.v[:, 0], sim.v[:, 1]))) if sim.n else 0.0
    return f < tol and drag * v < tol, f


def compressed_positions(scene, state, size) -> tuple[np.ndarray, Relaxation]:
    """``compress`` (module text): the packing's positions (original order) and a record of the
    compression (its steps, largest net force and pair energy, before and after)."""
    from granmd.scene import InitialState, initial_positions, masses_for
    from granmd.simulation import Simulation

    s, ini = scene.system, scene.initial
    target = scene.area_fraction
    phi = min(target, START_AREA_FRACTION)
    grow = math.sqrt(target / phi)
    cscene = _compression_scene(scene, s.lx * grow, s.ly * grow)
    x, _, _ = initial_positions(cscene, state, size)
    mass = None if size is None else masses_for(scene, size)
    start = InitialState(x, np.zeros_like(x), "random", size=size, mass=mass)
    sim = Simulation(cscene, initial=start)
    sim.start()
    e0 = sim.energies()["potential_energy"]
    f0 = float(np.max(np.hypot(sim.f[:, 0], sim.f[:, 1])))
    dt = scene.dynamics.dt
    while phi < target:
        phi_next = min(target, phi + ini.compression_rate * CHUNK * dt)
        factor = math.sqrt(target / phi_next)  # the box over the scene's (1 at the target)
        _shrink(sim, factor / grow, s.lx * factor, s.ly * factor)
        grow, phi = factor, phi_next
        _advance(sim, sim.step + CHUNK)
    hold_steps = int(HOLD_TIME / dt)
    end = sim.step + hold_steps
    rest, fmax = _at_rest(sim, ini.force_tolerance, ini.compression_drag)
    while not rest and sim.step < end:
        _advance(sim, sim.step + CHUNK)
        rest, fmax = _at_rest(sim, ini.force_tolerance, ini.compression_drag)
    if not rest:
        raise InputFileError(
            f"initial.protocol = 'compress': the packing is not at rest {HOLD_TIME:g} τ after "
            f"reaching area fraction {target:.4g} (largest net force {fmax:.3g} ε/σ, tolerance "
            f"{ini.force_tolerance:g}); raise initial.compression_drag or the damping")
    done = Relaxation(int(sim.step), fmax, sim.energies()["potential_energy"], f0, e0,
                      ini.force_tolerance, int(sim.step), "compression", "compress")
    return sim.positions(), done


def _shrink(sim, k: float, lx: float, ly: float) -> None:
    """Positions scaled by ``k`` into the box ``lx`` × ``ly``, the list rebuilt at the next
    step."""
    x = sim.grains.x
    x *= k
    np.minimum(x, np.nextafter(np.array([lx, ly]), 0.0), out=x)  # (rounding: x < L)
    sim.set_param("lx", lx)
    sim.set_param("ly", ly)
    sim.books.icnt[sim.kernel.slots.counter["since_build"]] = 10**9


def _advance(sim, end: int) -> None:
    """Run the compression to step ``end``; a fault of the engine refuses the protocol."""
    status = sim.run_until(end)
    if status.is_fault:
        raise InputFileError(f"initial.protocol = 'compress': the compression failed at step "
                             f"{sim.step} ({status.description}); lower "
                             f"initial.compression_rate or dynamics.dt")


def packed_positions(scene, state, size, kernel=None) -> tuple[np.ndarray, str, str, Relaxation]:
    """(positions, placement, note, record) of ``initial.protocol`` jam or compress."""
    if scene.initial.protocol == "jam":
        x, done = jammed_positions(scene, state, size, kernel)
    else:
        x, done = compressed_positions(scene, state, size)
    note = (f"{scene.initial.protocol}: area fraction {scene.area_fraction:.4g}, "
            f"{done.iterations} {'FIRE iterations' if done.method == 'FIRE' else 'steps'}, "
            f"pair energy {done.energy:.4g} ε")
    return x, scene.initial.protocol, note, done
