"""Gaussian fit of a velocity-component histogram, as Origin's ``Gauss`` function does it.

    p(v) = p0 + A/(σ√(2π))·exp(−(v − ⟨v⟩)²/(2σ²)),      w = 2σ

(OriginLab, "Gauss" fitting function: y = y0 + A/(w√(π/2))·exp(−2(x − xc)²/w²), so w = 2σ.)
The histogram is normalised to a probability density (counts / (in-range samples · bin width)),
so A ≈ 1 and p0 ≈ 0 for a clean Gaussian. The fit is an unweighted least-squares fit
(``scipy.optimize.curve_fit`` via :mod:`granmd.analysis.fitting`); standard errors are the square
roots of the diagonal of the covariance scaled by the residual variance (Origin's default), and
R² = 1 − SS_res/SS_tot.
"""

from __future__ import annotations

import math

import numpy as np

from granmd.analysis.fitting import fit, r_squared

SQRT_2PI = math.sqrt(2.0 * math.pi)


def gaussian(v, p0, mean, sigma, area):
    """p0 + A/(σ√(2π))·exp(−(v − ⟨v⟩)²/(2σ²))."""
    return p0 + area / (sigma * SQRT_2PI) * np.exp(-0.5 * ((v - mean) / sigma) ** 2)


def density(counts: np.ndarray, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bin centres and counts normalised to unit area over the histogram's range."""
    counts = np.asarray(counts, float)
    widths = np.diff(edges)
    total = counts.sum()
    centres = 0.5 * (edges[1:] + edges[:-1])
    return centres, counts / (total * widths) if total > 0 else counts


class GaussianFit:
    """Fit :func:`gaussian` to a histogram.

    Parameters
    ----------
    with_offset:
        fit the baseline p0 (Origin's y0); False fixes p0 = 0.
    """

    NAMES = ("p0", "mean", "sigma", "A")

    def __init__(self, with_offset: bool = True):
        self.with_offset = with_offset
        self.params: dict[str, float] = {}
        self.errors: dict[str, float] = {}
        self.r2 = math.nan
        self.centres = self.density = np.empty(0)

    def compute(self, counts: np.ndarray, edges: np.ndarray) -> "GaussianFit":
        """Fit the histogram ``counts`` over bin ``edges``; returns self."""
        self.centres, self.density = density(counts, edges)
        x, y = self.centres, self.density
        if np.count_nonzero(y) < 4:
            raise ValueError("a Gaussian fit needs at least four non-empty bins")
        mean0 = float(np.sum(x * y) / np.sum(y))
        sigma0 = float(np.sqrt(np.sum((x - mean0) ** 2 * y) / np.sum(y))) or float(np.ptp(x)) / 4
        if self.with_offset:
            model, guess = gaussian, (0.0, mean0, sigma0, 1.0)
        else:
            def model(v, mean, sigma, area):
                return gaussian(v, 0.0, mean, sigma, area)
            guess = (mean0, sigma0, 1.0)
        popt, perr = fit(model, x, y, p0=guess)
        if not self.with_offset:
            popt, perr = np.concatenate([[0.0], popt]), np.concatenate([[0.0], perr])
        popt[2] = abs(popt[2])
        self.params = dict(zip(self.NAMES, map(float, popt)))
        self.errors = dict(zip(self.NAMES, map(float, perr)))
        r2 = r_squared(y, gaussian(x, *popt))
        self.r2 = math.nan if r2 is None else r2
        return self

    @property
    def sigma(self) -> float:
        return self.params["sigma"]

    @property
    def w(self) -> float:
        """Origin's width w = 2σ."""
        return 2.0 * self.params["sigma"]

    def curve(self, v: np.ndarray) -> np.ndarray:
        """The fitted density at ``v``."""
        return gaussian(v, *(self.params[n] for n in self.NAMES))

    def as_dict(self) -> dict[str, float]:
        """``p0, mean, sigma, A, r2, w`` and ``*_err`` (the JSON keys of ``velocity.vx``)."""
        out: dict[str, float] = {}
        for name in self.NAMES:
            out[name] = self.params[name]
            out[f"{name}_err"] = self.errors[name]
        out["r2"] = self.r2
        out["w"] = self.w
        out["w_err"] = 2.0 * self.errors["sigma"]
        return out
