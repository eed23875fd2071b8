"""Flow rate of a draining silo: −slope of the grain count in the silo against time.

    silo_count(t) ≈ a − W·t      in the steady discharge regime,  W = flow rate (grains/τ)

W comes from an ordinary least-squares line (``scipy.stats.linregress``) with its standard error
and R². Samples are correlated in time, so the standard error is a lower bound on the true one.

The silo count drops by one per exit and the re-feed keeps the silo filled, so the discharge
stays steady once started. The start-up transient (grains settling, the flow accelerating) is
detected from the drained amount d(t) = count(t0) − count(t): it is over once
``transient_fraction`` of the amount drained by the end has left. ``t_from`` replaces the detected
start, ``t_to`` ends the fit before the last sample. ``drained`` is what left the silo between
``t_from`` and ``t_to`` (the whole run without them), as everything else with ``--from``/``--to``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.stats import linregress


class SiloFlow:
    """Linear fit of a grain count against time in the steady discharge regime."""

    def __init__(self, t_from: float | None = None, t_to: float | None = None,
                 transient_fraction: float = 0.2):
        self.t_from, self.t_to = t_from, t_to
        self.transient_fraction = transient_fraction
        self.flow_rate = self.flow_rate_err = self.r2 = self.intercept = math.nan
        self.window = (math.nan, math.nan)
        self.drained = 0

    def _detected_start(self, time: np.ndarray, count: np.ndarray) -> float:
        drained = count[0] - count
        total = float(drained[-1])
        if total <= 0:
            return float(time[0])
        return float(time[np.flatnonzero(drained >= self.transient_fraction * total)[0]])

    def compute(self, time: np.ndarray, count: np.ndarray) -> "SiloFlow":
        """Fit ``count`` (grains in the silo) against ``time``; returns self."""
        time, count = np.asarray(time, float), np.asarray(count, float)
        if time.size < 3:
            raise ValueError("a flow rate needs at least three silo_count samples")
        lo = self._detected_start(time, count) if self.t_from is None else self.t_from
        hi = float(time[-1]) if self.t_to is None else self.t_to
        asked = (time >= (time[0] if self.t_from is None else self.t_from)) & (time <= hi)
        if np.any(asked):
            self.drained = int(round(count[asked][0] - count[asked][-1]))
        keep = (time >= lo) & (time <= hi)
        if np.count_nonzero(keep) < 3:
            raise ValueError(f"fewer than three silo_count samples between t = {lo:g} and {hi:g}")
        t, c = time[keep], count[keep]
        self.window = (float(t[0]), float(t[-1]))
        if np.ptp(c) == 0:
            self.flow_rate, self.flow_rate_err, self.r2 = 0.0, 0.0, math.nan
            self.intercept = float(c[0])
            return self
        fit = linregress(t, c)
        self.flow_rate, self.flow_rate_err = -float(fit.slope), float(fit.stderr)
        self.intercept, self.r2 = float(fit.intercept), float(fit.rvalue**2)
        return self

    def line(self, time: np.ndarray) -> np.ndarray:
        """The fitted count a − W·t."""
        return self.intercept - self.flow_rate * np.asarray(time, float)

    def as_dict(self) -> dict:
        """The JSON ``silo`` section (aperture added by the caller)."""
        return {"flow_rate": self.flow_rate, "flow_rate_err": self.flow_rate_err, "r2": self.r2,
                "t_from": self.window[0], "t_to": self.window[1], "drained": self.drained}
