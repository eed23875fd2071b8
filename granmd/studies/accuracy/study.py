"""The study: the reference runs, then every setting measured against them, the recommendation
and the orders."""

from __future__ import annotations

import math

import numpy as np

from granmd.errors import GranmdError
from granmd.studies.accuracy import measures, report, runs
from granmd.studies.accuracy.measures import NOISE_PERTURBATION
from granmd.studies.accuracy.plan import DT_FACTORS, REFERENCE_FACTOR, Plan, Setting
from granmd.studies.accuracy.recommend import meets, orders, recommend
from granmd.studies.accuracy.runs import Trajectory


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
        self.plan: Plan | None = None  # by _prepare
        # the reference and its perturbed twin (by compute)
        self.reference: Trajectory | None = None
        self.ref_observable = None
        self.ref_energy: dict = {}
        self.ref_cost = math.nan
        self.sample_times = np.zeros(0)
        self.noise_curve = np.zeros(0)
        self.observable_floor = math.nan
        self.lyapunov = math.nan
        self.position_index = 0
        self.position_horizon = math.nan
        # the results
        self.curves: dict[Setting, np.ndarray] = {}
        self.rows: list[dict] = []
        self.recommendation: dict | None = None
        self.order: dict = {}

    def _prepare(self, scene) -> None:
        self.plan = Plan(scene, self.horizon, self.dt_factors)
        self.horizon = self.plan.horizon
        self.sample_times = self.plan.sample_times

    def trajectory(self, s: Setting, *, damping=None, initial=None, missed: bool = False,
                   samples: bool = True) -> Trajectory:
        """One error run (:func:`granmd.studies.accuracy.runs.trajectory`)."""
        return runs.trajectory(self.plan, s, damping=damping, initial=initial, missed=missed,
                               samples=samples)

    def energy_errors(self, tr: Trajectory) -> dict:
        return measures.energy_errors(tr)

    def compute(self, scene) -> AccuracyStudy:
        """Run every setting of ``scene``; returns self."""
        self._prepare(scene)
        plan = self.plan
        ref_setting = plan.reference_setting()
        self.progress(f"reference dt = {REFERENCE_FACTOR * plan.dt0:g} and its perturbed twin")
        ref = self.trajectory(ref_setting)
        if not ref.ok:
            raise GranmdError(f"the reference run (dt = {REFERENCE_FACTOR * plan.dt0:g}) stopped: "
                              f"{ref.status} at t = {ref.fault_time:.4g}")
        self.reference = ref
        self.ref_observable = measures.observable(ref, plan.kind)
        noise = self.trajectory(ref_setting,
                                initial=plan.shaken(NOISE_PERTURBATION * scene.cutoff, 2))
        self.noise_curve = measures.position_curve(noise, ref, plan.scene.system, plan.periodic)
        self.lyapunov, self.position_index, self.position_horizon = measures.position_horizon(
            self.sample_times, self.noise_curve, plan.scene.cutoff, self.horizon)
        self.observable_floor = measures.observable_error(
            measures.observable(noise, plan.kind), self.ref_observable, plan.kind)
        self.ref_energy = self.energy_errors(self.trajectory(ref_setting, damping=0.0,
                                                             samples=False))
        self.ref_cost = runs.time_setting(plan, ref_setting, self.repeats)
        for group, s in plan.settings(self.neighbors):
            self.progress(s.label())
            self.rows.append(self._measure(group, s))
        self.rows.append(self._reference_row(ref_setting))
        self.recommendation = recommend(self.rows, plan.scene.neighbors, self.tol,
                                        self._measure, self.progress)
        self.order = orders(self.rows, plan.dt0, self.observable_floor)
        return self

    def _measure(self, group: str, s: Setting) -> dict:
        """The row of one setting: its run, its γ = 0 twin and its timed runs."""
        plan = self.plan
        tr = self.trajectory(s, missed=group != "dt")
        twin = self.trajectory(s, damping=0.0, samples=False)
        curve = measures.position_curve(tr, self.reference, plan.scene.system, plan.periodic)
        self.curves[s] = curve
        value = measures.observable(tr, plan.kind)
        row = {"group": group, "setting": s.label(), "dt_factor": s.dt_factor,
               "dt": s.dt_factor * plan.dt0, "radius_factor": s.radius_factor,
               "interval": s.interval, "safe": s.safe, "not_allowed": plan.allowed(s),
               "status": tr.status if tr.ok else f"{tr.status} at t = {tr.fault_time:.4g}",
               "status_gamma0": twin.status,
               "cost": runs.time_setting(plan, s, self.repeats),
               **self.energy_errors(twin),
               "position_error": float(curve[self.position_index]),
               "early_temperature_error": measures.early_temperature_error(
                   tr, self.reference, self.position_horizon),
               "observable": measures.observable_value(value),
               "observable_error": measures.observable_error(value, self.ref_observable,
                                                             plan.kind)}
        if group != "dt":
            row.update({"missed_pairs": tr.missed, "missed_fraction":
                        tr.missed / tr.pairs if tr.pairs else 0.0,
                        "worst_missed": tr.worst_missed, "missed_samples": tr.missed_samples})
        row["meets_tol"] = meets(row, self.tol, self.observable_floor)
        return row

    def _reference_row(self, s: Setting) -> dict:
        return {"group": "reference", "setting": s.label(), "dt_factor": s.dt_factor,
                "dt": s.dt_factor * self.plan.dt0, "radius_factor": s.radius_factor,
                "interval": s.interval, "safe": True, "not_allowed": "", "status": "ok",
                "status_gamma0": "ok", "cost": self.ref_cost, **self.ref_energy,
                "position_error": 0.0, "early_temperature_error": 0.0,
                "observable": measures.observable_value(self.ref_observable),
                "observable_error": 0.0, "meets_tol": False}

    def as_dict(self) -> dict:
        return report.as_dict(self)

    def table(self) -> str:
        """The table and the summary lines printed by the command."""
        return report.table(self)
