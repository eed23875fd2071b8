"""The effect contract: what an effect declares, so that nothing else in granmd names it.

An effect is one module with one :class:`Effect` subclass, listed once in
``granmd.effects.REGISTRY``. It declares:

- ``enabled(scene)``: whether the scene calls for it (a disabled effect leaves no code in the
  kernel);
- ``params`` and ``parameter_values(scene)``: its run-time numbers (slots of ``prm``);
- ``counters`` and ``accumulators``: integer and float slots it keeps (reported in the summary);
- ``observables``: time series it adds to each row (:class:`Observable`: name, unit, what the
  value is read from, its sign in the energy budget);
- ``events``: an event log it writes (:class:`EventLog`), one row per event;
- ``key(scene)``: what of the scene changes its compiled code (part of the kernel's cache key);
- one or more hooks, each a factory ``hook(slots, scene)`` returning a jitted function::

    ``pair_term``         → f(dx, dy, r2, dvx, dvy, prm) -> (fx, fy, u, fdx, fdy) on i from j
                            (r_ij = (dx, dy), v_ij = (dvx, dvy), r < r_c): conservative force, pair
                            energy U_ij, dissipative force (an effect with ``dissipative = True``;
                            the engine books its work as ``dissipated_work``).
    ``pair_filter``       → f(dx, dy, prm) -> bool: True means the pair feels no force; the
                            filtered pairs are counted in the counter ``filter_counter`` names.
    ``pair_dt_limit``     → f(dx, dy, r2, dvx, dvy, prm) -> largest dt this pair allows.
    ``particle_dt_limit`` → f(vx, vy, prm) -> largest dt this grain allows.
    ``external``          → f(x, y, prm) -> (fx, fy, u): a one-body force and its potential.
    ``wall``              → f(x, y, vx, vy, prm, lx, ly, dt, fy) -> (x, y, vx, vy, exited), after
                            the drift, with the half-step velocity and the conservative F_y(n)
                            (one provider at most).
    ``relocate(s, scene, pair_energy)`` → f(i, x, prm, rng, lx, ly, facc, icnt) -> ok: move grain
                            i, which left through an opening, and book what that changes (one
                            provider at most).
    ``end_of_step``       → f(step, x, v, prm, rng, facc, icnt, events) after the final half kick.

Every hook receives the :class:`Slots` that index the arrays. How to write one:
docs/write_an_effect.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from granmd.jit import jit


@dataclass(frozen=True)
class Slots:
    """Indices of the run-time numbers in ``prm``, of the counters and accumulators, and of the
    event logs (the value in an event row's last column)."""

    prm: dict
    counter: dict
    accumulator: dict
    event_log: dict


@dataclass(frozen=True)
class Observable:
    """A time series an effect adds to each row of observables.

    ``source``: ``"accumulator"`` or ``"counter"`` (the slot named ``slot``, default the
    observable's name) or ``"external_potential"`` (Σ of the one-body potentials). A term of the
    energy budget has ``budget_sign``: the conserved sum is
    ``total_energy + Σ budget_sign·value``."""

    name: str
    unit: str
    description: str
    source: str
    slot: str = ""
    budget_sign: float | None = None

    @property
    def dtype(self):
        return np.int64 if self.source == "counter" else np.float64


@dataclass(frozen=True)
class EventLog:
    """An effect's event log, written to ``/granmd/events/<name>``: per event its step, the
    grain (original index) and one value named ``value``."""

    name: str
    value: str
    description: str


class Effect:
    """Base of all effects: declarations; the hooks are defined by subclasses."""

    name: str = ""
    params: tuple[str, ...] = ()
    counters: tuple[str, ...] = ()
    accumulators: tuple[str, ...] = ()
    observables: tuple[Observable, ...] = ()
    events: EventLog | None = None

    @staticmethod
    def enabled(scene) -> bool:
        """Whether ``scene`` calls for this effect."""
        return False

    def parameter_values(self, scene) -> dict[str, float]:
        """Run-time numbers of this effect for ``scene`` (names as in ``params``)."""
        return {}

    def key(self, scene) -> tuple:
        """What of the scene is structural for this effect (part of the kernel's cache key)."""
        return (self.name,)


@jit(inline="always")
def log_event(events, icnt, pending, log, step, grain, value):
    """Append one event row (step, grain, value, log) at the pending count ``icnt[pending]``;
    the engine stops a chunk before the log could overflow."""
    k = icnt[pending]
    events[k, 0] = step
    events[k, 1] = grain
    events[k, 2] = value
    events[k, 3] = log
    icnt[pending] = k + 1
