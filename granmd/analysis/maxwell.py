"""Comparison of a speed histogram with the 2D Maxwell–Boltzmann distribution at temperature T.

In 2D with m = 1 and T the mean kinetic energy per particle (docs/physics.md), each velocity
component is normal with variance T and the speed s = ``|v|`` is Rayleigh distributed::

    p(s) = (s/T)·exp(−s²/(2T)),     F(s) = 1 − exp(−s²/(2T)),     ⟨s⟩ = √(πT/2)

(e.g. Reif, *Fundamentals of Statistical and Thermal Physics*, §7.10, in two dimensions).
The expected probability of each bin is F(right) − F(left); the comparison reports the total
variation distance ½Σ|p_obs − p_MB| between the binned distributions (0: identical, 1: disjoint),
R² of the observed density against p(s), and the observed and predicted mean speeds.
"""

from __future__ import annotations

import math

import numpy as np


def speed_density(s: np.ndarray, temperature: float) -> np.ndarray:
    """p(s) = (s/T)·exp(−s²/(2T))."""
    return s / temperature * np.exp(-(s**2) / (2.0 * temperature))


def speed_cdf(s: np.ndarray, temperature: float) -> np.ndarray:
    """F(s) = 1 − exp(−s²/(2T))."""
    return -np.expm1(-(np.asarray(s, float) ** 2) / (2.0 * temperature))


class MaxwellBoltzmann2D:
    """Compare a speed histogram with the 2D Maxwell–Boltzmann law at ``temperature``."""

    def __init__(self, temperature: float):
        if not temperature > 0:
            raise ValueError("the Maxwell–Boltzmann comparison needs T > 0")
        self.temperature = float(temperature)
        self.total_variation = self.r2 = self.mean_speed = math.nan
        self.centres = self.density = np.empty(0)

    @property
    def mean_speed_mb(self) -> float:
        """⟨s⟩ = √(πT/2)."""
        return math.sqrt(math.pi * self.temperature / 2.0)

    def compute(self, counts: np.ndarray, edges: np.ndarray) -> "MaxwellBoltzmann2D":
        """Compare the histogram ``counts`` over ``edges``; returns self."""
        counts = np.asarray(counts, float)
        total = counts.sum()
        if total <= 0:
            raise ValueError("the speed histogram is empty")
        observed = counts / total
        cdf = speed_cdf(edges, self.temperature)
        expected = np.diff(cdf) / (cdf[-1] - cdf[0])
        self.total_variation = float(0.5 * np.abs(observed - expected).sum())
        widths = np.diff(edges)
        self.centres = 0.5 * (edges[1:] + edges[:-1])
        self.density = observed / widths
        model = speed_density(self.centres, self.temperature) / (cdf[-1] - cdf[0])
        ss_tot = np.sum((self.density - self.density.mean()) ** 2)
        self.r2 = float(1.0 - np.sum((self.density - model) ** 2) / ss_tot) if ss_tot > 0 else math.nan
        self.mean_speed = float(np.sum(observed * self.centres))
        return self

    def as_dict(self) -> dict[str, float]:
        return {"temperature": self.temperature, "total_variation": self.total_variation,
                "r2": self.r2, "mean_speed": self.mean_speed, "mean_speed_mb": self.mean_speed_mb}
