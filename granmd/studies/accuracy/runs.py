"""The study's runs: timed runs of the scene's own kernel, and error runs that record what the
measures need (observations, positions at the sample times, the v_x histogram, missed pairs)."""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from granmd.studies.accuracy.kicks import apply_kicks, kick_steps
from granmd.studies.accuracy.plan import Plan, Setting

#: Missed-pair samples per run.
MISSED_PAIR_SAMPLES = 1000
#: The columns of a Trajectory's rows (a scene lacks some: they read as zero).
COLUMNS = ("step", "time", "temperature", "kinetic_energy", "potential_energy", "total_energy",
           "gravitational_energy", "dissipated_work", "kick_energy", "safeguard_energy",
           "refeed_energy", "silo_count", "exited")


def study_rows(rows: np.ndarray, columns) -> np.ndarray:
    """A simulation's observation rows in the study's :data:`COLUMNS`."""
    out = np.zeros((len(rows), len(COLUMNS)))
    for k, name in enumerate(columns):
        if name in COLUMNS:
            out[:, COLUMNS.index(name)] = rows[:, k]
    return out


@dataclass
class Trajectory:
    """What one run recorded."""

    status: str = "ok"
    fault_time: float = math.nan
    obs: np.ndarray = field(default_factory=lambda: np.zeros((0, len(COLUMNS))))
    positions: list = field(default_factory=list)
    kick_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    kick_energy: np.ndarray = field(default_factory=lambda: np.zeros(0))
    hist: np.ndarray | None = None
    hist_edges: np.ndarray | None = None
    missed: int = 0
    pairs: int = 0
    worst_missed: int = 0
    missed_samples: int = 0
    #: The run's energy-budget terms and their signs, as its effects declare them (the kicks
    #: replayed from Python are booked in ``kick_energy`` above, not here).
    budget_signs: dict = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return self.status == "ok"


@functools.cache
def _missed_counter():
    """A jitted ``count(fresh, nfresh, stale, nstale) -> (missed, total)``: the pairs of a fresh
    list absent from the stale one, each pair once (row i holds the pairs (i, j), j > i; numba
    is imported only when a study runs)."""
    from numba import njit

    from granmd.jit import locked_cache

    @locked_cache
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


def simulation(scene, s: Setting, initial):
    """A started simulation of ``scene`` from a copy of ``initial``."""
    from granmd.simulation import Simulation

    # Simulation adopts the initial arrays (np.ascontiguousarray does not copy): a copy
    # keeps the shared initial state intact for the next run.
    initial = type(initial)(initial.x.copy(), initial.v.copy(), initial.placement)
    sim = Simulation(scene, threads=1, initial=initial)
    sim.start()
    if not s.safe:
        sim.set_param("half_skin2", math.inf)
    return sim


def _advance(sim, step: int, rows: list | None = None):
    """Advance to ``step`` with the buffers drained (the observation rows into ``rows`` when
    given); returns the kernel's Status."""
    return sim.run_until(step, None if rows is None else (lambda batch: rows.append(batch.rows)))


def time_setting(plan: Plan, s: Setting, repeats: int) -> float:
    """Median wall seconds per τ of the scene's own kernel, nothing observed."""
    scene = plan.scene_for(s, native=True)
    steps = round(plan.horizon / (s.dt_factor * plan.dt0))
    walls = []
    for _ in range(repeats):
        sim = simulation(scene, s, plan.initial)
        t0 = time.perf_counter()
        status = _advance(sim, steps)
        wall = time.perf_counter() - t0
        if status.is_fault:
            return math.nan
        walls.append(wall)
    return float(np.median(walls)) / plan.horizon


def _events(plan: Plan, s: Setting, kicks_at: np.ndarray, missed: bool, samples: bool) -> dict:
    """What to do at which step of an error run: "x" (a position sample), "hist" (restart the
    histogram for the second half), "kick", "missed" (count missed pairs); the last step too."""
    per_unit = plan.steps_per_unit(s)
    end = plan.units * per_unit
    events: dict[int, list] = {end: []}

    def at(step, what):
        events.setdefault(int(step), []).append(what)

    if samples:
        for u in plan.sample_units:
            at(u * per_unit, "x")
    at((plan.units // 2) * per_unit, "hist")
    for step in np.unique(kicks_at):
        at(step, "kick")
    if missed:
        gen = np.random.default_rng(12345)
        for step in np.unique(gen.integers(1, end + 1, min(end, MISSED_PAIR_SAMPLES))):
            at(step, "missed")
    return events


def trajectory(plan: Plan, s: Setting, *, damping=None, initial=None, missed: bool = False,
               samples: bool = True) -> Trajectory:
    """One error run over the horizon: observations, positions at the sample times, the
    v_x histogram of the second half, kicks at the scene's rate, missed pairs."""
    scene = plan.scene_for(s, damping=damping)
    sim = simulation(scene, s, initial if initial is not None else plan.initial)
    steps = np.zeros(0, np.int64)
    if plan.kicks is not None:
        steps = kick_steps(len(plan.kicks[0]), plan.dt0, s.dt_factor * plan.dt0)
    events = _events(plan, s, steps, missed, samples)
    tr = Trajectory(kick_steps=steps, kick_energy=np.zeros(len(steps)),
                    budget_signs={o.name: o.budget_sign for o in sim.observables()
                                  if o.budget_sign is not None})
    rows = [sim.take_observables()]
    fresh = np.zeros_like(sim.nbr)
    nfresh = np.zeros(sim.n, np.int32)
    p = sim.kernel.slots.prm
    lx, ly, rc = sim.prm[p["lx"]], sim.prm[p["ly"]], math.sqrt(sim.prm[p["rc2"]])
    kick = 0
    for step in sorted(events):
        status = _advance(sim, step, rows)
        if status.is_fault:
            tr.status = status.description
            tr.fault_time = sim.time
            break
        for what in events[step]:
            if what == "x":
                tr.positions.append(sim.positions())  # original order: runs sort apart
            elif what == "hist":
                sim.hist[:] = 0
            elif what == "kick":
                kick = apply_kicks(sim, plan.kicks, steps, step, kick, tr.kick_energy)
            elif what == "missed":
                reach = rc * float(sim.grains.size.max()) if sim.sized else rc  # contacts only
                fresh = sim.kernel.build_list(sim.x, sim.grains.size, lx, ly, reach, rc, 0.0,
                                              fresh, nfresh)
                m, t = _missed_counter()(fresh, nfresh, sim.nbr, sim.nnb)
                tr.missed += m
                tr.pairs += t
                tr.worst_missed = max(tr.worst_missed, m)
                tr.missed_samples += 1
    rows.append(sim.take_observables())
    tr.obs = study_rows(np.concatenate(rows), sim.observable_columns)
    tr.hist = sim.hist[0, 1:-1].copy()
    tr.hist_edges = sim.hist_edges
    return tr
