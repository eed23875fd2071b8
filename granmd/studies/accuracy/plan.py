"""What every run of a study shares: the settings, the scene made for measuring, the common
time grid and the initial state."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from granmd.errors import ConfigError, GranmdError
from granmd.studies.accuracy.kicks import kick_sequence

#: Time steps of the sweep, in units of the scene's dt; and the reference's.
DT_FACTORS = (2.0, 1.0, 0.5, 0.25, 0.125)
REFERENCE_FACTOR = 1.0 / 16.0
#: The neighbour grid at the scene's dt.
RADIUS_FACTORS = (1.3, 2.0, 3.0)
INTERVALS = (1, 10, 100)
#: Position samples (log-spaced over the horizon) per run.
POSITION_SAMPLES = 80
#: Most observation rows per run (the cadence is a whole number of coarsest steps).
OBSERVATION_ROWS = 2000


@dataclass(frozen=True)
class Setting:
    """One run: dt in units of the scene's dt, neighbour radius, rebuild interval, safety."""

    dt_factor: float
    radius_factor: float
    interval: int
    safe: bool = True

    def label(self) -> str:
        f = self.dt_factor
        frac = f"1/{round(1 / f)}" if f < 1 else f"{f:g}"
        s = f"dt×{frac} r×{self.radius_factor:g} every {self.interval}"
        return s if self.safe else s + " unsafe"


def _with(section, **values):
    return section.model_copy(update=values)


class Plan:
    """The study's common ground for ``scene`` over about ``horizon`` τ.

    Every run covers the same horizon, a whole number of ``units`` (one step of the coarsest
    run), and is observed and sampled on that grid, so runs at different dt compare row by row.
    """

    def __init__(self, scene, horizon: float, dt_factors):
        from granmd.restitution import fixed_damping
        from granmd.simulation import Simulation

        # a restitution scene runs every setting with the γ chosen at its own dt: the same
        # equations at every dt, so the study measures the step's error alone
        scene = fixed_damping(scene)
        # the coarse steps of the ladder are measurements of what a step costs in accuracy: the
        # resolution check (granmd.resolution), which refuses such a step for a run, is off
        self.scene = scene.model_copy(update={
            "run": _with(scene.run, stop_temperature_fraction=0.0, threads=1),
            "guards": _with(scene.guards, collision_resolution=0.0)})
        self.dt_factors = dt_factors
        self.dt0 = scene.dynamics.dt
        self.coarsest = max(dt_factors)
        self.unit = self.coarsest * self.dt0  # one step of the coarsest run
        self.units = max(2, round(horizon / self.unit))
        self.horizon = self.units * self.unit
        if self.units * self.coarsest / REFERENCE_FACTOR > 2e8:
            raise GranmdError(f"--horizon {self.horizon:g}: the reference would need more than 2e8 "
                              f"steps; shorten it")
        self.obs_units = max(1, math.ceil(self.units / OBSERVATION_ROWS))
        self.sample_units = np.unique(np.round(
            np.geomspace(1, self.units, POSITION_SAMPLES)).astype(np.int64))
        self.kind = ("flow rate" if scene.silo.enabled else
                     "velocity σ" if scene.kicks.enabled else "cooling T(t)")
        self.periodic = not scene.silo.enabled
        start = Simulation(self.scene, threads=1)
        self.initial = start.initial
        self.kicks = (kick_sequence(scene, self.horizon, start.books.rng)
                      if scene.kicks.enabled else None)

    @property
    def sample_times(self) -> np.ndarray:
        return self.sample_units * self.unit

    def steps_per_unit(self, s: Setting) -> int:
        return round(self.coarsest / s.dt_factor)

    def scene_for(self, s: Setting, *, damping=None, native: bool = False):
        """The scene of one setting: its dt and neighbour keys; observation cadence on the common
        time grid; kicks off unless ``native`` (they are applied from Python)."""
        sc = self.scene
        dyn = {"dt": s.dt_factor * self.dt0}
        if damping is not None:
            dyn["damping"] = damping
        steps_per_unit = self.steps_per_unit(s)
        total = self.units * steps_per_unit
        out = {"observables_every": total + 1 if native else self.obs_units * steps_per_unit,
               "steps_per_display": total + 1}
        update = {"dynamics": _with(sc.dynamics, **dyn),
                  "neighbors": _with(sc.neighbors, radius_factor=s.radius_factor,
                                     interval=s.interval),
                  "output": _with(sc.output, **out)}
        if not native:
            update["kicks"] = _with(sc.kicks, enabled=False)
        return sc.model_copy(update=update)

    def allowed(self, s: Setting) -> str:
        """'' when granmd run accepts the setting, else why not."""
        from granmd.config import cross_check

        if not s.safe:
            return "safety off (not a run option)"
        try:
            cross_check(self.scene_for(s, native=True), "setting")
        except ConfigError as err:
            return str(err).split(": ", 1)[-1]
        return ""

    def settings(self, neighbors: bool) -> list[tuple[str, Setting]]:
        """(group, setting) of every run: the dt sweep, and with ``neighbors`` the neighbour
        grid and the unsafe runs at the scene's dt; each setting once."""
        nb = self.scene.neighbors
        out = [("dt", Setting(f, nb.radius_factor, nb.interval)) for f in self.dt_factors]
        if neighbors:
            out += [("neighbours", Setting(1.0, r, i)) for r in RADIUS_FACTORS for i in INTERVALS]
            out += [("unsafe", Setting(1.0, r, i, safe=False))
                    for r in RADIUS_FACTORS for i in INTERVALS]
        seen, unique = set(), []
        for group, s in out:
            if s not in seen:
                seen.add(s)
                unique.append((group, s))
        return unique

    def reference_setting(self) -> Setting:
        nb = self.scene.neighbors
        return Setting(REFERENCE_FACTOR, nb.radius_factor, nb.interval)

    def shaken(self, size: float, stream: int):
        """The shared start with every position moved by ``size`` (RMS, random directions)."""
        gen = np.random.default_rng([self.scene.run.seed, stream])
        x = self.initial.x + size / math.sqrt(2) * gen.standard_normal(self.initial.x.shape)
        s = self.scene.system
        if self.periodic:
            x[:, 0] %= s.lx
            x[:, 1] %= s.ly
        else:
            x[:, 0] = np.clip(x[:, 0], 0.0, s.lx)
            x[:, 1] = np.clip(x[:, 1], 0.0, s.ly)
        return type(self.initial)(x, self.initial.v.copy(), self.initial.placement)
