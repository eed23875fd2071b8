"""Least-squares fitting shared by the analysis objects: ``scipy.optimize.curve_fit`` with its
standard errors and the coefficient of determination.

    err_i = √(Cov_ii),      R² = 1 − Σ(y − f)² / Σ(y − ȳ)²

Noise-free data leave no residual and hence no covariance estimate: the errors are then NaN
(reported as null), without scipy's OptimizeWarning.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
from scipy.optimize import OptimizeWarning, curve_fit


def fit(model, x, y, **kwargs) -> tuple[np.ndarray, np.ndarray]:
    """``curve_fit(model, x, y, **kwargs)`` → (parameters, standard errors)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OptimizeWarning)
        popt, pcov = curve_fit(model, x, y, maxfev=20000, **kwargs)
    perr = np.sqrt(np.abs(np.diag(pcov)))
    perr[~np.isfinite(perr)] = math.nan
    return popt, perr


def r_squared(y: np.ndarray, model: np.ndarray) -> float | None:
    """1 − SS_res/SS_tot; None when y is constant."""
    ss_tot = float(np.sum((y - np.mean(y)) ** 2))
    return 1.0 - float(np.sum((y - model) ** 2)) / ss_tot if ss_tot > 0 else None
