"""What accuracy costs in time: a scene run at several time steps and neighbour-list settings,
each timed and compared with a reference run from the same initial state.

Settings (``granmd accuracy SCENE.toml``):

* dt = 2, 1, ½, ¼, ⅛ × the scene's dt at the scene's neighbour settings, and the reference at
  dt/16 (:data:`DT_FACTORS`, :data:`REFERENCE_FACTOR`);
* at the scene's dt: ``radius_factor`` ∈ {1.3, 2, 3} × ``interval`` ∈ {1, 10, 100} with the
  displacement safety on, and the three intervals at the scene's radius with the safety off
  (``half_skin2`` = ∞: the list is rebuilt only every ``interval`` steps).

Cost: wall seconds per simulated time unit τ of the scene's own kernel, compile excluded (the
kernel is built by ``Simulation.start``; only ``advance`` is timed), nothing written, median of
``repeats`` runs over the whole horizon.

Errors, each against the reference unless stated:

(a) energy, in a twin run with γ = 0 (no reference needed): the conserved budget
    E_b(t) = E_kin + U + E_grav + W_diss + E_safeguard − E_kicks − E_refeed (``layout.BUDGET_SIGNS``)
    gives the drift |slope·T|/E and the RMS fluctuation about the fitted line, std/E, with
    E = max(|E_b(0)|, max_t E_kin(t)); the order fit uses RMS(E_b(t) − E_b(0))/E.
(b) position: RMS minimum-image distance to the reference positions at the horizon t_p. Two
    reference runs 10⁻³ r_c apart separate as δ(t) ∝ e^{λt}; the position horizon is one
    Lyapunov time t_p = 1/λ: before it the error is the sum of the integrator's local errors,
    after it their exponential amplification by chaos (:data:`LYAPUNOV_TIMES`). Cut at the
    horizon, and the whole horizon when the runs do not separate (λ ≤ 0: strong damping
    contracts phase space).
(c) the scene's observable: for a silo the flow rate (−slope of silo_count, ``SiloFlow``); for a
    kicked scene the σ of a Gaussian fitted to the v_x histogram of the second half of the run
    (``GaussianFit``); otherwise the cooling curve, RMS of (T(t) − T_ref(t))/T_ref(t). After a
    few Lyapunov times every run is another realisation of the same physics, so the observable
    has a noise floor: its difference between the reference and a reference started 10⁻³ r_c
    away. Errors below it are not resolved, so the tolerance on (c) is max(tol, floor). The
    deterministic error of the damping scheme is T(t)'s error for t ≤ t_p (its order is fitted).
(d) missed pairs, for every neighbour run: at random steps (no aliasing with the rebuild
    interval) the pairs within r_c of a fresh list that the list in use does not hold.

Kicks replace one grain's velocity every *step*, so a kicked scene at another dt would be another
physical scene (kick rate 1/dt). For the errors the kicks are therefore applied from Python at the
scene's rate 1/dt_scene, the same grains and velocities in every run; the cost runs use the
scene's own kernel with its per-step kicks.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from granmd import engine
from granmd.errors import ConfigError, GranmdError

#: Time steps of the sweep, in units of the scene's dt; and the reference's.
DT_FACTORS = (2.0, 1.0, 0.5, 0.25, 0.125)
REFERENCE_FACTOR = 1.0 / 16.0
#: The neighbour grid at the scene's dt.
RADIUS_FACTORS = (1.3, 2.0, 3.0)
INTERVALS = (1, 10, 100)
#: A physically negligible change of the start (in r_c, RMS per grain), of the size of the
#: position errors the runs make in their first steps. Its growth gives the Lyapunov-like rate λ
#: at the scale of those errors (a finite-size exponent; infinitesimal perturbations can grow
#: far slower, e.g. when kicks reset the velocities), and chaos turns it into a statistically
#: equivalent run within a few 1/λ: the observable's noise floor.
NOISE_PERTURBATION = 1e-3
#: The position horizon in Lyapunov times: t_p = LYAPUNOV_TIMES/λ. An error e(t) made of local
#: errors ℓ amplified by chaos, e(t) ≈ ∫ℓ(s)e^{λ(t−s)}ds, is their sum for t ≲ 1/λ and their
#: exponential amplification beyond: one Lyapunov time is where chaos starts to dominate.
LYAPUNOV_TIMES = 1.0
#: Position samples (log-spaced over the horizon) and missed-pair samples per run.
POSITION_SAMPLES = 80
MISSED_PAIR_SAMPLES = 1000
#: Most observation rows per run (the cadence is a whole number of coarsest steps).
OBSERVATION_ROWS = 2000
_COL = {name: k for k, name in enumerate(engine.OBS_COLUMNS)}
_BUFFER_FULL = (engine.OBS_FULL, engine.FRAMES_FULL, engine.EVENTS_FULL)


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


@dataclass
class Trajectory:
    """What one run recorded."""

    status: str = "ok"
    fault_time: float = math.nan
    obs: np.ndarray = field(default_factory=lambda: np.zeros((0, len(engine.OBS_COLUMNS))))
    positions: list = field(default_factory=list)
    kick_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    kick_energy: np.ndarray = field(default_factory=lambda: np.zeros(0))
    hist: np.ndarray | None = None
    missed: int = 0
    pairs: int = 0
    worst_missed: int = 0
    missed_samples: int = 0

    @property
    def ok(self) -> bool:
        return self.status == "ok"


@functools.cache
def _missed_counter():
    """A jitted ``count(fresh, nfresh, stale, nstale) -> (missed, total)``: the pairs of a fresh
    list absent from the stale one, each pair once (row i holds the pairs (i, j), j > i; numba
    is imported only when a study runs)."""
    from numba import njit

    @njit(cache=True)
    def count(fresh, nfresh, stale, nstale):
        missed = 0
        total = 0
        for i in range(fresh.shape[0]):
            for a in range(nfresh[i]):
                j = fresh[i, a]
                total += 1
                found = False
                for b in range(nstale[i]):
                    if stale[i, b] == j:
                        found = True
                        break
                if not found:
                    missed += 1
        return missed, total

    return count


def _with(section, **values):
    return section.model_copy(update=values)


def fitted_order(h, err, h_ref: float = 0.0) -> float:
    """p of err ≈ C·(h^p − h_ref^p), fitted to log(err) (the reference's own error removed)."""
    from scipy.optimize import least_squares

    h, err = np.asarray(h, float), np.asarray(err, float)
    keep = np.isfinite(err) & (err > 0) & (h > h_ref)
    h, err = h[keep], err[keep]
    if h.size < 3:
        return math.nan
    scale = h.max()
    x, xr = h / scale, h_ref / scale

    def residual(p):
        return p[0] + np.log(np.maximum(x ** p[1] - xr ** p[1], 1e-300)) - np.log(err)

    fit = least_squares(residual, [float(np.log(err.max())), 2.0], bounds=([-np.inf, 0.05], [np.inf, 10.0]))
    return float(fit.x[1])


class AccuracyStudy:
    """Cost and errors of a scene's settings against a dt/16 reference.

    Parameters
    ----------
    horizon:
        simulated time of every run (τ).
    tol:
        tolerance on each relative error (energy, observable, missed pairs) and on the position
        error in σ.
    repeats:
        timed runs per setting; the cost is their median.
    neighbors:
        also run the neighbour grid and the unsafe runs (False: the dt sweep only).
    dt_factors:
        the time steps of the sweep, in units of the scene's dt.
    """

    def __init__(self, horizon: float = 10.0, tol: float = 0.01, repeats: int = 3,
                 neighbors: bool = True, dt_factors=DT_FACTORS, progress=None):
        if not horizon > 0:
            raise GranmdError(f"--horizon {horizon:g}: must be > 0")
        if not tol > 0:
            raise GranmdError(f"--tol {tol:g}: must be > 0")
        if repeats < 1:
            raise GranmdError(f"--repeats {repeats}: must be ≥ 1")
        bad = [f for f in dt_factors if not (f > REFERENCE_FACTOR and math.log2(f).is_integer())]
        if bad:
            raise GranmdError(f"dt factor {bad[0]:g}: must be a power of two above {REFERENCE_FACTOR:g}")
        self.horizon, self.tol, self.repeats = float(horizon), float(tol), int(repeats)
        self.neighbors = neighbors
        self.dt_factors = tuple(sorted(dt_factors, reverse=True))
        self.progress = progress or (lambda text: None)
        self.rows: list[dict] = []
        self.recommendation: dict | None = None

    # --- set-up -----------------------------------------------------------------------------
    def _prepare(self, scene) -> None:
        from granmd.simulation import Simulation

        # the coarse steps of the ladder are measurements of what a step costs in accuracy: the
        # resolution check (granmd.resolution), which refuses such a step for a run, is off
        self.scene = scene.model_copy(update={
            "run": _with(scene.run, stop_temperature_fraction=0.0, threads=1),
            "guards": _with(scene.guards, collision_resolution=0.0)})
        self.dt0 = scene.dynamics.dt
        self.coarsest = max(self.dt_factors)
        self.unit = self.coarsest * self.dt0  # one step of the coarsest run
        self.units = max(2, round(self.horizon / self.unit))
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
        self.initial = Simulation(self.scene, threads=1).initial
        self.kicks = None
        if scene.kicks.enabled:
            gen = np.random.default_rng(scene.run.seed)
            count = round(self.horizon / self.dt0)
            self.kicks = (gen.integers(0, scene.system.n_particles, count),
                          math.sqrt(scene.kicks.desired_ke) * gen.standard_normal((count, 2)))

    def scene_for(self, s: Setting, *, damping=None, native: bool = False):
        """The scene of one setting: its dt and neighbour keys; observation cadence on the common
        time grid; kicks off unless ``native`` (they are applied from Python)."""
        sc = self.scene
        dyn = {"dt": s.dt_factor * self.dt0}
        if damping is not None:
            dyn["damping"] = damping
        steps_per_unit = round(self.coarsest / s.dt_factor)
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

    # --- runs -------------------------------------------------------------------------------
    def _simulation(self, scene, s: Setting, initial):
        from granmd.simulation import Simulation

        # Simulation adopts the initial arrays (np.ascontiguousarray does not copy): a copy
        # keeps the shared initial state intact for the next run.
        initial = type(initial)(initial.x.copy(), initial.v.copy(), initial.placement)
        sim = Simulation(scene, threads=1, initial=initial)
        sim.start()
        if not s.safe:
            sim.set_param("half_skin2", math.inf)
        return sim

    def time_setting(self, s: Setting) -> float:
        """Median wall seconds per τ of the scene's own kernel, nothing observed."""
        scene = self.scene_for(s, native=True)
        steps = round(self.horizon / (s.dt_factor * self.dt0))
        walls = []
        for _ in range(self.repeats):
            sim = self._simulation(scene, s, self.initial)
            t0 = time.perf_counter()
            status = sim.advance(steps)
            while status in _BUFFER_FULL:
                sim.take_observables(), sim.take_frames(), sim.take_events()
                status = sim.advance(steps)
            wall = time.perf_counter() - t0
            if status >= 10:
                return math.nan
            walls.append(wall)
        return float(np.median(walls)) / self.horizon

    def trajectory(self, s: Setting, *, damping=None, initial=None, missed: bool = False,
                   samples: bool = True) -> Trajectory:
        """One error run over the horizon: observations, positions at the sample times, the
        v_x histogram of the second half, kicks at the scene's rate, missed pairs."""
        scene = self.scene_for(s, damping=damping)
        sim = self._simulation(scene, s, initial if initial is not None else self.initial)
        per_unit = round(self.coarsest / s.dt_factor)
        end = self.units * per_unit
        dt = s.dt_factor * self.dt0
        events: dict[int, list] = {end: []}

        def at(step, what):
            events.setdefault(int(step), []).append(what)

        if samples:
            for u in self.sample_units:
                at(u * per_unit, "x")
        at((self.units // 2) * per_unit, "hist")
        kick_steps = np.zeros(0, np.int64)
        if self.kicks is not None:
            k = np.arange(1, len(self.kicks[0]) + 1)
            kick_steps = np.ceil(k * self.dt0 / dt - 1e-9).astype(np.int64)
            for step in np.unique(kick_steps):
                at(step, "kick")
        if missed:
            gen = np.random.default_rng(12345)
            for step in np.unique(gen.integers(1, end + 1, min(end, MISSED_PAIR_SAMPLES))):
                at(step, "missed")
        tr = Trajectory(kick_steps=kick_steps, kick_energy=np.zeros(len(kick_steps)))
        rows = [sim.take_observables()]
        fresh = np.zeros_like(sim.nbr)
        nfresh = np.zeros(sim.n, np.int32)
        p = sim.kernel.slots.prm
        lx, ly, rc = sim.prm[p["lx"]], sim.prm[p["ly"]], math.sqrt(sim.prm[p["rc2"]])
        kick = 0
        for step in sorted(events):
            status = sim.advance(step)
            while status in _BUFFER_FULL:
                rows.append(sim.take_observables())
                sim.take_frames(), sim.take_events()
                status = sim.advance(step)
            if status >= 10:
                tr.status = engine.STATUS_NAMES.get(status, f"status {status}")
                tr.fault_time = sim.time
                break
            for what in events[step]:
                if what == "x":
                    tr.positions.append(sim.positions())  # original order: runs sort apart
                elif what == "hist":
                    sim.hist[:] = 0
                elif what == "kick":
                    slot = np.empty(sim.n, np.int64)  # memory slot of each original grain
                    slot[sim.ids] = np.arange(sim.n)
                    while kick < len(kick_steps) and kick_steps[kick] == step:
                        i = slot[self.kicks[0][kick]]
                        old = 0.5 * float(sim.v[i] @ sim.v[i])
                        sim.v[i] = self.kicks[1][kick]
                        tr.kick_energy[kick] = 0.5 * float(sim.v[i] @ sim.v[i]) - old
                        kick += 1
                elif what == "missed":
                    fresh = sim.kernel.build_list(sim.x, lx, ly, rc, fresh, nfresh)
                    m, t = _missed_counter()(fresh, nfresh, sim.nbr, sim.nnb)
                    tr.missed += m
                    tr.pairs += t
                    tr.worst_missed = max(tr.worst_missed, m)
                    tr.missed_samples += 1
        rows.append(sim.take_observables())
        tr.obs = np.concatenate(rows)
        tr.hist = sim.hist[0, 1:-1].copy()
        self.hist_edges = sim.hist_edges
        return tr

    # --- measures ---------------------------------------------------------------------------
    def energy_errors(self, tr: Trajectory) -> dict:
        """Drift, fluctuation and RMS deviation of the energy budget, relative to E."""
        if not tr.ok or len(tr.obs) < 3:
            return {"energy_drift": math.inf, "energy_fluctuation": math.inf, "energy_rms": math.inf}
        from granmd.io import layout

        o = tr.obs
        e = o[:, _COL["total_energy"]].copy()
        for name, sign in layout.BUDGET_SIGNS.items():
            e += sign * o[:, _COL[name]]
        if len(tr.kick_steps):
            cum = np.concatenate([[0.0], np.cumsum(tr.kick_energy)])
            e -= cum[np.searchsorted(tr.kick_steps, o[:, _COL["step"]], side="left")]
        t = o[:, _COL["time"]]
        scale = max(abs(e[0]), float(o[:, _COL["kinetic_energy"]].max()), 1e-300)
        slope, icpt = np.polyfit(t, e, 1)
        return {"energy_drift": abs(slope) * (t[-1] - t[0]) / scale,
                "energy_fluctuation": float(np.std(e - (slope * t + icpt))) / scale,
                "energy_rms": float(np.sqrt(np.mean((e - e[0]) ** 2))) / scale}

    def position_curve(self, tr: Trajectory, ref: Trajectory) -> np.ndarray:
        """RMS (minimum-image) distance to the reference at each common sample time."""
        s = self.scene.system
        out = []
        for a, b in zip(tr.positions, ref.positions):
            d = a - b
            if self.periodic:
                d[:, 0] -= s.lx * np.rint(d[:, 0] / s.lx)
                d[:, 1] -= s.ly * np.rint(d[:, 1] / s.ly)
            out.append(math.sqrt(float(np.mean(np.sum(d * d, axis=1)))))
        return np.array(out + [math.inf] * (len(ref.positions) - len(out)))

    def observable(self, tr: Trajectory):
        """The scene's observable: a number (flow rate, σ) or the T(t) series."""
        if not tr.ok:
            return None
        o = tr.obs
        try:
            if self.kind == "flow rate":
                from granmd.analysis.flow import SiloFlow

                return SiloFlow().compute(o[:, _COL["time"]], o[:, _COL["silo_count"]]).flow_rate
            if self.kind == "velocity σ":
                from granmd.analysis.gaussian import GaussianFit

                return GaussianFit().compute(tr.hist, self.hist_edges).sigma
        except (ValueError, RuntimeError):
            return None
        return o[:, _COL["temperature"]].copy()

    def observable_error(self, value, ref) -> float:
        if value is None or ref is None:
            return math.inf
        if self.kind == "cooling T(t)":
            n = min(len(value), len(ref))
            if n < len(ref):
                return math.inf
            rel = (value[:n] - ref[:n]) / np.maximum(np.abs(ref[:n]), 1e-300)
            return float(np.sqrt(np.mean(rel ** 2)))
        return abs(value - ref) / abs(ref) if ref != 0 else abs(value - ref)

    @staticmethod
    def observable_value(value):
        if value is None:
            return math.nan
        return float(np.mean(value)) if isinstance(value, np.ndarray) else float(value)

    # --- the study --------------------------------------------------------------------------
    def settings(self) -> list[tuple[str, Setting]]:
        nb = self.scene.neighbors
        out = [("dt", Setting(f, nb.radius_factor, nb.interval)) for f in self.dt_factors]
        if self.neighbors:
            out += [("neighbours", Setting(1.0, r, i)) for r in RADIUS_FACTORS for i in INTERVALS]
            out += [("unsafe", Setting(1.0, r, i, safe=False))
                    for r in RADIUS_FACTORS for i in INTERVALS]
        seen, unique = set(), []
        for group, s in out:
            if s not in seen:
                seen.add(s)
                unique.append((group, s))
        return unique

    def compute(self, scene) -> "AccuracyStudy":
        """Run every setting of ``scene``; returns self."""
        self._prepare(scene)
        nb = self.scene.neighbors
        ref_setting = Setting(REFERENCE_FACTOR, nb.radius_factor, nb.interval)
        self.progress(f"reference dt = {REFERENCE_FACTOR * self.dt0:g} and its perturbed twin")
        ref = self.trajectory(ref_setting)
        if not ref.ok:
            raise GranmdError(f"the reference run (dt = {REFERENCE_FACTOR * self.dt0:g}) stopped: "
                              f"{ref.status} at t = {ref.fault_time:.4g}")
        self._ref = ref
        self.ref_observable = self.observable(ref)
        noise = self.trajectory(ref_setting, initial=self._shaken(NOISE_PERTURBATION * scene.cutoff, 2))
        self.sample_times = self.sample_units * self.unit
        self.noise_curve = self.position_curve(noise, ref)
        self._position_horizon()
        self.observable_floor = self.observable_error(self.observable(noise), self.ref_observable)
        self.ref_energy = self.energy_errors(self.trajectory(ref_setting, damping=0.0, samples=False))
        self.ref_cost = self.time_setting(ref_setting)
        self.curves = {}
        for group, s in self.settings():
            self.progress(s.label())
            self.rows.append(self._measure(group, s))
        self.rows.append(self._reference_row(ref_setting))
        self._recommend()
        self._orders()
        return self

    def _shaken(self, size: float, stream: int):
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

    def early_temperature_error(self, tr: Trajectory) -> float:
        """RMS of (T(t) − T_ref(t))/T_ref(t) for t ≤ t_p (before chaos: the damping scheme's
        deterministic error, whatever the scene's observable)."""
        ref = self._ref.obs
        keep = ref[:, _COL["time"]] <= self.position_horizon + 1e-12
        if not tr.ok and tr.fault_time <= self.position_horizon:
            return math.inf
        k = min(np.count_nonzero(keep), len(tr.obs))
        a, b = tr.obs[:k, _COL["temperature"]], ref[:k, _COL["temperature"]]
        return float(np.sqrt(np.mean(((a - b) / np.maximum(np.abs(b), 1e-300)) ** 2)))

    def _position_horizon(self) -> None:
        """λ from the separation δ(t) of the two reference runs while 2δ(0) < δ < 0.1 r_c (before
        it saturates); t_p = LYAPUNOV_TIMES/λ."""
        t, d = self.sample_times, self.noise_curve
        d0 = d[0] if np.isfinite(d[0]) and d[0] > 0 else NOISE_PERTURBATION * self.scene.cutoff
        keep = (d > 2 * d0) & (d < 0.1 * self.scene.cutoff) & np.isfinite(d)
        if np.count_nonzero(keep) >= 3:
            self.lyapunov = float(np.polyfit(t[keep], np.log(d[keep]), 1)[0])
        else:
            self.lyapunov = math.nan
        if self.lyapunov > 0:
            target = LYAPUNOV_TIMES / self.lyapunov
        else:
            target = self.horizon
        k = int(np.searchsorted(t, target, side="right")) - 1
        self.position_index = max(0, min(k, len(t) - 1))
        self.position_horizon = float(t[self.position_index])

    def _measure(self, group: str, s: Setting) -> dict:
        tr = self.trajectory(s, missed=group != "dt")
        twin = self.trajectory(s, damping=0.0, samples=False)
        curve = self.position_curve(tr, self._ref)
        self.curves[s] = curve
        value = self.observable(tr)
        row = {"group": group, "setting": s.label(), "dt_factor": s.dt_factor,
               "dt": s.dt_factor * self.dt0, "radius_factor": s.radius_factor,
               "interval": s.interval, "safe": s.safe, "not_allowed": self.allowed(s),
               "status": tr.status if tr.ok else f"{tr.status} at t = {tr.fault_time:.4g}",
               "status_gamma0": twin.status,
               "cost": self.time_setting(s),
               **self.energy_errors(twin),
               "position_error": float(curve[self.position_index]),
               "early_temperature_error": self.early_temperature_error(tr),
               "observable": self.observable_value(value),
               "observable_error": self.observable_error(value, self.ref_observable)}
        if group != "dt":
            row.update({"missed_pairs": tr.missed, "missed_fraction":
                        tr.missed / tr.pairs if tr.pairs else 0.0,
                        "worst_missed": tr.worst_missed, "missed_samples": tr.missed_samples})
        row["meets_tol"] = self._meets(row)
        return row

    def _reference_row(self, s: Setting) -> dict:
        return {"group": "reference", "setting": s.label(), "dt_factor": s.dt_factor,
                "dt": s.dt_factor * self.dt0, "radius_factor": s.radius_factor,
                "interval": s.interval, "safe": True, "not_allowed": "", "status": "ok",
                "status_gamma0": "ok", "cost": self.ref_cost, **self.ref_energy,
                "position_error": 0.0, "early_temperature_error": 0.0,
                "observable": self.observable_value(self.ref_observable),
                "observable_error": 0.0, "meets_tol": False}

    def _meets(self, row) -> bool:
        tol = self.tol
        return (not row["not_allowed"] and row["status"] == "ok" and row["status_gamma0"] == "ok"
                and row["energy_drift"] <= tol and row["energy_fluctuation"] <= tol
                and row["position_error"] <= tol
                and row["observable_error"] <= max(tol, self.observable_floor)
                and row.get("missed_fraction", 0.0) <= tol and math.isfinite(row["cost"]))

    def _adds_no_error(self, row) -> bool:
        """A neighbour setting at the scene's dt whose errors are within tol (or 10 %) of the
        scene's own neighbour setting at that dt, missing no pair: it can go with any dt."""
        nb = self.scene.neighbors
        own = next(r for r in self.rows if r["group"] == "dt" and r["dt_factor"] == 1.0)
        if row["status"] != "ok" or row["status_gamma0"] != "ok" or row["not_allowed"] \
                or row.get("missed_pairs", 0) or not math.isfinite(row["cost"]):
            return False
        if row["radius_factor"] == nb.radius_factor and row["interval"] == nb.interval:
            return True
        return all(row[k] <= max(self.tol, 1.1 * own[k])
                   for k in ("energy_drift", "energy_fluctuation", "position_error",
                             "observable_error"))

    def _recommend(self) -> None:
        """The largest passing dt with the cheapest neighbour setting that adds no error at the
        scene's dt, verified by a run when that combination was not measured; the cheapest
        passing row when it is cheaper or the combination fails."""
        passing = [r for r in self.rows if r["meets_tol"]]
        if not passing:
            self.recommendation = None
            return
        dt_rows = [r for r in passing if r["group"] == "dt"]
        nb_rows = [r for r in self.rows if r["group"] in ("dt", "neighbours")
                   and r["dt_factor"] == 1.0 and self._adds_no_error(r)]
        best = min(passing, key=lambda r: r["cost"])
        if dt_rows and nb_rows:
            f = max(r["dt_factor"] for r in dt_rows)
            nb = min(nb_rows, key=lambda r: r["cost"])
            combo = Setting(f, nb["radius_factor"], nb["interval"])
            known = [r for r in self.rows if r["setting"] == combo.label()]
            if known:
                row = known[0]
            else:
                self.progress(f"checking the combination {combo.label()}")
                row = self._measure("combined", combo)
                self.rows.insert(len(self.rows) - 1, row)
            if row["meets_tol"] and row["cost"] <= best["cost"]:
                best = row
        self.recommendation = {k: best[k] for k in ("setting", "dt", "radius_factor", "interval",
                                                    "cost")}

    def _orders(self) -> None:
        """Orders in dt: the energy error from every dt run (it needs no reference); errors
        against the reference from the runs with dt ≥ 4·dt_ref, where the reference's own error
        (coherent or not: collisions resolved at other phases) is at most a quarter of theirs at
        first order; the observable only where its error exceeds twice the noise floor."""
        ref_dt = REFERENCE_FACTOR * self.dt0
        dt_rows = [r for r in self.rows if r["group"] in ("dt", "reference")]
        far = [r for r in dt_rows if r["dt"] >= 4 * ref_dt * (1 - 1e-9)]
        h, hf = [r["dt"] for r in dt_rows], [r["dt"] for r in far]
        self.order = {
            "energy": fitted_order(h, [r["energy_rms"] for r in dt_rows]),
            "position": fitted_order(hf, [r["position_error"] for r in far], ref_dt),
            "early_temperature": fitted_order(hf, [r["early_temperature_error"] for r in far],
                                              ref_dt),
            "observable": fitted_order(
                hf, [r["observable_error"] if r["observable_error"] > 2 * self.observable_floor
                     else math.nan for r in far], ref_dt),
        }

    # --- results ----------------------------------------------------------------------------
    def as_dict(self) -> dict:
        from granmd.analysis.report import finite_or_none

        return finite_or_none({
            "horizon": self.horizon, "tol": self.tol, "repeats": self.repeats,
            "dt_scene": self.dt0, "dt_reference": REFERENCE_FACTOR * self.dt0,
            "observable": self.kind,
            "observable_reference": self.observable_value(self.ref_observable),
            "observable_floor": self.observable_floor,
            "lyapunov": self.lyapunov, "position_horizon": self.position_horizon,
            "kicks_from_python": self.kicks is not None,
            "order": self.order, "rows": self.rows, "recommendation": self.recommendation})

    def table(self) -> str:
        """The table and the summary lines printed by the command."""
        head = (f"{'setting':<30} {'cost s/τ':>9} {'E drift':>8} {'E fluct':>8} "
                f"{'x err σ':>8} {self.kind[:10]:>10} {'obs err':>8} {'missed':>8}  note")
        lines = [head, "-" * len(head)]

        def g(v):
            return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else (
                "inf" if math.isinf(v) else f"{v:.2e}")

        for r in self.rows:
            note = []
            if r["status"] != "ok":
                note.append(r["status"])
            if r["status_gamma0"] != "ok":
                note.append(f"γ=0 run: {r['status_gamma0']}")
            if r["not_allowed"] and r["safe"]:
                note.append("rejected by config")
            if r["group"] == "reference":
                note.append("reference")
            elif r["meets_tol"]:
                note.append("meets tol")
            missed = g(r["missed_fraction"]) if "missed_fraction" in r else ""
            lines.append(f"{r['setting']:<30} {g(r['cost']):>9} {g(r['energy_drift']):>8} "
                         f"{g(r['energy_fluctuation']):>8} {g(r['position_error']):>8} "
                         f"{self.observable_value_text(r['observable']):>10} "
                         f"{g(r['observable_error']):>8} {missed:>8}  {', '.join(note)}")
        o = self.order
        lam = "not measurable" if not self.lyapunov > 0 else f"{self.lyapunov:.3g}/τ"
        lines += [
            "",
            f"horizon {self.horizon:g} τ; reference dt = {REFERENCE_FACTOR * self.dt0:g}; cost = "
            f"median wall s per τ of {self.repeats} run(s), compile excluded",
            f"Lyapunov-like growth λ = {lam} (two references {NOISE_PERTURBATION:g} r_c apart): position error at "
            f"t_p = {self.position_horizon:.3g} τ " + ("(one Lyapunov time)" if self.lyapunov > 0
                                                        else "(the horizon: no separation)"),
            f"{self.kind}: reference {self.observable_value_text(self.observable_value(self.ref_observable))}"
            f", noise floor {g(self.observable_floor)} (a reference started {NOISE_PERTURBATION:g} r_c "
            f"away; errors below it are not resolved)",
            f"fitted order in dt: energy (γ = 0) {o['energy']:.2f}, position at t_p "
            f"{o['position']:.2f}, T(t ≤ t_p) {o['early_temperature']:.2f}, {self.kind} "
            f"{o['observable']:.2f} (nan: errors within the noise floor)",
        ]
        if self.kicks is not None:
            lines.append("kicks: errors from runs kicked at the scene's rate 1/dt (from Python), "
                         "cost from the scene's kernel (one kick per step)")
        for r in self.rows:
            if r["not_allowed"] and r["safe"]:
                lines.append(f"{r['setting']}: {r['not_allowed']}")
        if self.recommendation:
            rec = self.recommendation
            lines.append(f"recommended (tol {self.tol:g}): dynamics.dt = {rec['dt']:g}, "
                         f"neighbors.radius_factor = {rec['radius_factor']:g}, "
                         f"neighbors.interval = {rec['interval']} ({rec['cost']:.3g} s/τ)")
        else:
            lines.append(f"no setting meets tol {self.tol:g}; the reference dt is "
                         f"{REFERENCE_FACTOR * self.dt0:g}")
        return "\n".join(lines)

    @staticmethod
    def observable_value_text(v) -> str:
        return "—" if v is None or not math.isfinite(v) else f"{v:.4g}"


def pareto_front(cost, err) -> np.ndarray:
    """Indices of the points no other point beats in both cost and error, by cost."""
    cost, err = np.asarray(cost, float), np.asarray(err, float)
    order = np.argsort(cost, kind="stable")
    front, best = [], math.inf
    for k in order:
        if np.isfinite(cost[k]) and np.isfinite(err[k]) and err[k] < best:
            front.append(k)
            best = err[k]
    return np.array(front, int)


def write_plot(study: AccuracyStudy, directory, name: str = "accuracy.png") -> str:
    """Error against cost (log–log, Pareto fronts highlighted) and the position error growth."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise GranmdError(f"--plots {directory}: cannot create the directory ({err.strerror})") from None
    rows = [r for r in study.rows if r["group"] != "reference"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    panels = [("energy_fluctuation", "energy fluctuation / E (γ = 0)"),
              ("position_error", f"position error at t = {study.position_horizon:.3g} τ (σ)"),
              ("observable_error", f"{study.kind} error (relative)")]
    styles = {"dt": ("o", "C0"), "neighbours": ("s", "C2"), "unsafe": ("x", "C3"),
              "combined": ("*", "C1")}
    for ax, (key, title) in zip(axes.flat, panels):
        cost = np.array([r["cost"] for r in rows])
        err = np.array([r[key] for r in rows])
        shown = np.isfinite(cost) & np.isfinite(err) & (err > 0)
        for group, (marker, colour) in styles.items():
            k = [i for i, r in enumerate(rows) if r["group"] == group and shown[i]]
            if k:
                ax.scatter(cost[k], err[k], marker=marker, color=colour, label=group, zorder=3)
        front = pareto_front(np.where(shown, cost, np.nan), np.where(shown, err, np.nan))
        if len(front):
            ax.plot(cost[front], err[front], "-", color="k", lw=2.5, alpha=0.35, zorder=2,
                    label="Pareto front")
        for i in np.flatnonzero(shown):
            if rows[i]["group"] == "dt":
                ax.annotate(rows[i]["setting"].split()[0], (cost[i], err[i]), fontsize=7,
                            xytext=(4, 2), textcoords="offset points")
        ax.axhline(study.tol, ls="--", color="grey", lw=1, label=f"tol {study.tol:g}")
        if key == "observable_error" and study.observable_floor > 0:
            ax.axhline(study.observable_floor, ls=":", color="C4", lw=1.2, label="noise floor")
        if np.count_nonzero(shown):
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set_xlabel("cost (wall s per τ)")
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=7)
    ax = axes.flat[3]
    t = study.sample_times
    for s, curve in study.curves.items():
        if s.safe and s.radius_factor == study.scene.neighbors.radius_factor and \
                s.interval == study.scene.neighbors.interval:
            ok = np.isfinite(curve) & (curve > 0)
            ax.plot(t[ok], curve[ok], label=s.label().split()[0])
    ok = np.isfinite(study.noise_curve) & (study.noise_curve > 0)
    ax.plot(t[ok], study.noise_curve[ok], "k:", label=f"reference started {NOISE_PERTURBATION:g} r_c away")
    ax.axvline(study.position_horizon, color="grey", ls=":", label="t_p")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("t (τ)")
    ax.set_ylabel("RMS distance to the reference (σ)")
    ax.set_title("position error growth", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = directory / name
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)
