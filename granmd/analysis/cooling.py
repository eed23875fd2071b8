"""Cooling of the granular temperature: thresholds and Haff's law.

Haff's law for a freely cooling granular gas in its homogeneous cooling state
(P. K. Haff, J. Fluid Mech. 134, 401 (1983)):

    T(t) = T0 / (1 + t/τ)²

It is fitted (T0 and τ free) to log T, so each decade of the decay weighs the same, with
``scipy.optimize.curve_fit``; errors are the square roots of the covariance diagonal. The
homogeneous-cooling window is set with ``t_from``/``t_to``; by default it runs from the first
sample until T first reaches ``end_fraction``·T0 (clustering ends homogeneous cooling, so the
late decay is left out), or to the end. The times ``t_50pct`` and ``t_10pct`` at which T first
falls to 50 % and 10 % of T0 (linear interpolation between samples) are None when not reached.
"""

from __future__ import annotations

import math

import numpy as np

from granmd.analysis.fitting import fit, r_squared

#: T must fall below this fraction of T0 before a Haff fit is attempted.
MIN_DECAY = 0.9


def haff(t, t0_temperature, tau):
    """T0 / (1 + t/τ)²."""
    return t0_temperature / (1.0 + t / tau) ** 2


def first_crossing(time: np.ndarray, value: np.ndarray, level: float) -> float | None:
    """First time ``value`` falls to ``level`` or below, interpolated linearly; None if never."""
    below = np.flatnonzero(value <= level)
    if below.size == 0:
        return None
    i = int(below[0])
    if i == 0:
        return float(time[0])
    t0, t1, v0, v1 = time[i - 1], time[i], value[i - 1], value[i]
    return float(t0 + (level - v0) * (t1 - t0) / (v1 - v0))


class Cooling:
    """Temperature thresholds and a Haff fit of a temperature time series.

    Parameters
    ----------
    t_from, t_to:
        the homogeneous-cooling window of the Haff fit (None: detected, see the module).
    end_fraction:
        the detected window ends when T first reaches this fraction of T0.
    fit_haff:
        False skips the Haff fit (a driven scene, with kicks or a silo, does not cool freely).
    """

    def __init__(self, t_from: float | None = None, t_to: float | None = None,
                 end_fraction: float = 0.1, fit_haff: bool = True):
        self.t_from, self.t_to, self.end_fraction = t_from, t_to, end_fraction
        self.fit_haff = fit_haff
        self.t0_temperature = self.final_temperature = math.nan
        self.t_50pct = self.t_10pct = None
        self.haff_t0 = self.haff_t0_err = self.haff_tau = self.haff_tau_err = None
        self.haff_r2 = None
        self.window = (math.nan, math.nan)
        self._start = 0.0

    def compute(self, time: np.ndarray, temperature: np.ndarray) -> "Cooling":
        """Analyse T(``time``); returns self."""
        time, temperature = np.asarray(time, float), np.asarray(temperature, float)
        if time.size == 0:
            raise ValueError("no temperature samples")
        self.t0_temperature, self.final_temperature = float(temperature[0]), float(temperature[-1])
        start = self._start = float(time[0])
        self.t_50pct = first_crossing(time, temperature, 0.5 * self.t0_temperature)
        self.t_10pct = first_crossing(time, temperature, 0.1 * self.t0_temperature)
        lo = start if self.t_from is None else self.t_from
        hi = self.t_to
        if hi is None:
            hi = first_crossing(time, temperature, self.end_fraction * self.t0_temperature)
            hi = float(time[-1]) if hi is None else hi
        keep = (time >= lo) & (time <= hi) & (temperature > 0)
        t, temp = time[keep] - start, temperature[keep]
        self.window = (float(lo), float(hi))
        if not self.fit_haff or t.size < 3 or temp.min() > MIN_DECAY * temp[0]:
            return self
        t50 = first_crossing(t, temp, 0.5 * temp[0])
        tau0 = (t50 if t50 else float(t[-1])) / (math.sqrt(2.0) - 1.0)

        def log_haff(tt, t0_temperature, tau):
            return np.log(t0_temperature) - 2.0 * np.log1p(tt / tau)

        try:
            popt, perr = fit(log_haff, t, np.log(temp), p0=(temp[0], max(tau0, 1e-12)),
                             bounds=([1e-300, 1e-300], [np.inf, np.inf]))
        except (RuntimeError, ValueError):
            return self
        self.haff_t0, self.haff_tau = float(popt[0]), float(popt[1])
        self.haff_t0_err, self.haff_tau_err = float(perr[0]), float(perr[1])
        self.haff_r2 = r_squared(np.log(temp), log_haff(t, *popt))
        return self

    def curve(self, time: np.ndarray) -> np.ndarray:
        """The fitted Haff curve at absolute ``time``."""
        return haff(np.asarray(time, float) - self._start, self.haff_t0, self.haff_tau)

    def as_dict(self) -> dict:
        """The JSON ``temperature`` section."""
        return {"T0": self.t0_temperature, "final": self.final_temperature,
                "t_50pct": self.t_50pct, "t_10pct": self.t_10pct,
                "haff_T0": self.haff_t0, "haff_T0_err": self.haff_t0_err,
                "haff_tau": self.haff_tau, "haff_tau_err": self.haff_tau_err,
                "haff_r2": self.haff_r2, "haff_window": list(self.window)}
