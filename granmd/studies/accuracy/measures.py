"""The errors of a run, each against the reference run unless stated (the package docstring
gives their definitions and why), and the orders fitted to them."""

from __future__ import annotations

import math

import numpy as np

from granmd.studies.accuracy.runs import COLUMNS
from granmd.studies.accuracy.runs import Trajectory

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
_COL = {name: k for k, name in enumerate(COLUMNS)}


def energy_errors(tr: Trajectory) -> dict:
    """Drift, fluctuation and RMS deviation of the energy budget, relative to E."""
    if not tr.ok or len(tr.obs) < 3:
        return {"energy_drift": math.inf, "energy_fluctuation": math.inf, "energy_rms": math.inf}
    o = tr.obs
    e = o[:, _COL["total_energy"]].copy()
    for name, sign in tr.budget_signs.items():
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


def position_curve(tr: Trajectory, ref: Trajectory, system, periodic: bool) -> np.ndarray:
    """RMS (minimum-image) distance to the reference at each common sample time."""
    out = []
    for a, b in zip(tr.positions, ref.positions):
        d = a - b
        if periodic:
            d[:, 0] -= system.lx * np.rint(d[:, 0] / system.lx)
            d[:, 1] -= system.ly * np.rint(d[:, 1] / system.ly)
        out.append(math.sqrt(float(np.mean(np.sum(d * d, axis=1)))))
    return np.array(out + [math.inf] * (len(ref.positions) - len(out)))


def position_horizon(sample_times, noise_curve, cutoff: float, horizon: float):
    """(λ, index of t_p among the sample times, t_p): λ from the separation δ(t) of the two
    reference runs while 2δ(0) < δ < 0.1 r_c (before it saturates); t_p = LYAPUNOV_TIMES/λ,
    or the horizon when the runs do not separate."""
    t, d = sample_times, noise_curve
    d0 = d[0] if np.isfinite(d[0]) and d[0] > 0 else NOISE_PERTURBATION * cutoff
    keep = (d > 2 * d0) & (d < 0.1 * cutoff) & np.isfinite(d)
    if np.count_nonzero(keep) >= 3:
        lyapunov = float(np.polyfit(t[keep], np.log(d[keep]), 1)[0])
    else:
        lyapunov = math.nan
    target = LYAPUNOV_TIMES / lyapunov if lyapunov > 0 else horizon
    k = int(np.searchsorted(t, target, side="right")) - 1
    index = max(0, min(k, len(t) - 1))
    return lyapunov, index, float(t[index])


def observable(tr: Trajectory, kind: str):
    """The scene's observable: a number (flow rate, σ) or the T(t) series."""
    if not tr.ok:
        return None
    o = tr.obs
    try:
        if kind == "flow rate":
            from granmd.analysis.flow import SiloFlow

            return SiloFlow().compute(o[:, _COL["time"]], o[:, _COL["silo_count"]]).flow_rate
        if kind == "velocity σ":
            from granmd.analysis.gaussian import GaussianFit

            return GaussianFit().compute(tr.hist, tr.hist_edges).sigma
    except (ValueError, RuntimeError):
        return None
    return o[:, _COL["temperature"]].copy()


def observable_error(value, ref, kind: str) -> float:
    if value is None or ref is None:
        return math.inf
    if kind == "cooling T(t)":
        n = min(len(value), len(ref))
        if n < len(ref):
            return math.inf
        rel = (value[:n] - ref[:n]) / np.maximum(np.abs(ref[:n]), 1e-300)
        return float(np.sqrt(np.mean(rel ** 2)))
    return abs(value - ref) / abs(ref) if ref != 0 else abs(value - ref)


def observable_value(value):
    if value is None:
        return math.nan
    return float(np.mean(value)) if isinstance(value, np.ndarray) else float(value)


def early_temperature_error(tr: Trajectory, ref: Trajectory, t_p: float) -> float:
    """RMS of (T(t) − T_ref(t))/T_ref(t) for t ≤ t_p (before chaos: the damping scheme's
    deterministic error, whatever the scene's observable)."""
    keep = ref.obs[:, _COL["time"]] <= t_p + 1e-12
    if not tr.ok and tr.fault_time <= t_p:
        return math.inf
    k = min(np.count_nonzero(keep), len(tr.obs))
    a, b = tr.obs[:k, _COL["temperature"]], ref.obs[:k, _COL["temperature"]]
    return float(np.sqrt(np.mean(((a - b) / np.maximum(np.abs(b), 1e-300)) ** 2)))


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
