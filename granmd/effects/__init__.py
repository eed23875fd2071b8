"""Effects: one physical effect per module, each a small set of jitted hooks.

An effect declares the run-time numbers it reads (``params``), the integer counters and float
accumulators it keeps (``counters``, ``accumulators``), and implements one or more hooks. The
engine (``granmd.engine``) asks :func:`enabled_effects` which effects a scene calls for and
assembles their hooks into one kernel; an effect that is off is never asked for a hook, so it
leaves no code in the kernel.

Hooks (each a factory taking a :class:`Slots` and returning a jitted function):

``pair_term(s)``     → f(dx, dy, r2, dvx, dvy, prm) -> (fx, fy, u, fdx, fdy)
                       on i from j (r_ij = (dx, dy), v_ij = (dvx, dvy), r < r_c): the
                       conservative force, the pair energy U_ij, and the dissipative force (an
                       effect with ``dissipative = True``; the engine books the work it does).
``pair_filter(s)``   → f(dx, dy, prm) -> bool: True means the pair feels no force.
``pair_dt_limit(s)`` → f(dx, dy, r2, dvx, dvy, prm) -> largest dt this pair allows.
``particle_dt_limit(s)`` → f(vx, vy, prm) -> largest dt this grain allows.
``external(s)``      → f(x, y, prm) -> (fx, fy, u): a one-body force and its potential.
``wall(s)``          → f(x, y, vx, vy, prm, lx, ly, dt, fy) -> (x, y, vx, vy, exited), after
                       the drift, with the half-step velocity and the conservative F_y(n)
``relocate(s, pair_energy)`` → f(i, x, prm, rng, lx, ly) -> (ok, energy change)
``end_of_step(s)``   → f(step, x, v, prm, rng, facc, icnt, events) after the final half-kick.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Slots:
    """Indices of an effect's run-time numbers in ``prm`` and of its counters and accumulators."""

    prm: dict
    counter: dict
    accumulator: dict


class Effect:
    """Base of all effects: declarations only; hooks are defined by subclasses."""

    name: str = ""
    params: tuple[str, ...] = ()
    counters: tuple[str, ...] = ()
    accumulators: tuple[str, ...] = ()

    def parameter_values(self, scene) -> dict[str, float]:
        """Run-time numbers of this effect for ``scene`` (names as in ``params``)."""
        return {}

    def key(self, scene) -> tuple:
        """What of the scene is structural for this effect (part of the kernel's cache key)."""
        return (self.name,)


def enabled_effects(scene) -> list[Effect]:
    """The effects ``scene`` calls for, in the order their hooks are applied."""
    from granmd.effects.close_cutoff import CloseCutoff
    from granmd.effects.damping import PairDamping
    from granmd.effects.gravity import Gravity
    from granmd.effects.kicks import RandomKicks
    from granmd.effects.lj import ShiftedForceLJ
    from granmd.effects.adaptive_step import AdaptiveStep
    from granmd.effects.refeed import Refeed
    from granmd.effects.slow_time_down import SlowTimeDown
    from granmd.effects.temperature_reduction import TemperatureReduction
    from granmd.effects.walls import SiloWalls

    out: list[Effect] = [ShiftedForceLJ()]
    if scene.dynamics.damping > 0.0:
        out.append(PairDamping())
    if scene.silo.enabled:
        out += [Gravity(), SiloWalls(), Refeed()]
    if scene.kicks.enabled:
        out.append(RandomKicks())
    sg = scene.safeguards
    if sg.close_cutoff:
        out.append(CloseCutoff())
    if sg.temperature_reduction:
        out.append(TemperatureReduction())
    if sg.slow_time_down:
        out.append(SlowTimeDown())
    if scene.dynamics.adaptive:
        out.append(AdaptiveStep())
    return out
