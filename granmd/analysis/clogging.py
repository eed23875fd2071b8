"""Clogging of a silo: clogs, avalanches and their statistics, from the times of the exits.

The re-feed effect logs every exit (``/granmd/events/exit``, :mod:`granmd.effects.refeed`); the
exits in the window, at times t_1 ≤ … ≤ t_N, and the gaps g_i = t_(i+1) − t_i between them are
all this analysis reads. Following the experiments of I. Zuriguel, A. Garcimartín, D. Maza,
L. A. Pugnaloni, J. M. Pastor, Phys. Rev. E 71, 051303 (2005) and, for a 2D silo, A. Janda, I. Zuriguel, A. Garcimartín, L. A. Pugnaloni, D. Maza, EPL 84,
44002 (2008):

- a **clog** is an interval of at least ``clog_time`` without an exit: a gap g_i ≥ clog_time
  (its duration is g_i), or the time from the last exit to the end of the window when that is
  ≥ clog_time (an *open* clog: counted, but its duration is only a lower bound and is left out of
  the duration statistics). The interval from the start of the window to the first exit is not a
  clog: the flow of a fresh run has not begun yet;
- an **avalanche** is the run of exits between two clogs; its size s is its number of exits (the
  exit that ends a clog is the first grain of the next avalanche). The exits before the first
  clog (the flow the run started with) and those after the last clog when the window ends
  during a flow are incomplete avalanches: counted apart, not in the size statistics;
- the **mean avalanche size** ⟨s⟩ over the complete avalanches, with the standard error of the
  mean std(s)/√n (ddof = 1; the avalanches of a silo are independent: each clog starts afresh);
- the **exponential tail**: the sizes s ≥ s_min (default the median size) fitted by the
  discrete exponential P(s) ∝ exp(−s/λ), i.e. s − s_min geometric with q = e^(−1/λ); the
  maximum-likelihood estimate is q = m/(1 + m), m the mean of s − s_min, so
  λ = 1/ln(1 + 1/m), with the error from the geometric variance q/(1 − q)² of s − s_min by the
  delta method, σ_λ = λ²·σ_m/(m(1 + m)), σ_m = √q/((1 − q)√n). If each grain that reaches the
  outlet clogs it with a probability p independent of the others, the whole distribution is
  geometric, P(s) = p(1 − p)^(s − 1): λ = −1/ln(1 − p) and ⟨s⟩ = 1/p (``p_clog`` =
  1 − e^(−1/λ) is reported). Zuriguel et al. find the experimental distributions exponential
  beyond the smallest sizes, hence a fit of the tail only;
- the **flow rate within avalanches** W = n/Σg over the n gaps shorter than ``clog_time`` (all
  of them, the incomplete avalanches' too), with the error W/√n of n independent gaps;
- the **clog durations**: mean, median, smallest and largest of the closed clogs.

Exit times: an exit's time is read off the observables' (step, time) rows at its step by linear
interpolation — exact for a fixed dt (every scene without ``dynamics.adaptive`` or
``safeguards.slow_time_down``); with a varying dt it errs by less than the change of dt within
one ``output.observables_every`` interval.

The default ``clog_time`` (:data:`DEFAULT_CLOG_TIME`) and how it was chosen from the gaps of
flowing runs is on the manual's clogging page (docs/clogging.md), with the script that measured
it (``scripts/clogging.py``).
"""

from __future__ import annotations

import math

import numpy as np

from granmd.errors import InputFileError

#: Default least duration of a clog (τ); chosen from the gaps between exits of flowing runs,
#: see docs/clogging.md ("Choosing the clog time").
DEFAULT_CLOG_TIME = 5.0
#: Fewest sizes in the tail for the exponential fit.
MIN_TAIL = 5


def check_clog_time(clog_time) -> float:
    """``clog_time`` as a float; InputFileError (one line) unless it is a finite time > 0."""
    try:
        value = float(clog_time)
    except (TypeError, ValueError):
        value = math.nan
    if isinstance(clog_time, bool) or not math.isfinite(value) or value <= 0.0:
        raise InputFileError(f"--clog-time {clog_time}: must be a finite time > 0 (in τ)")
    return value


def exponential_tail(sizes, s_min: int | None = None) -> dict:
    """The maximum-likelihood fit of P(s) ∝ exp(−s/λ) to the ``sizes`` ≥ ``s_min`` (default the
    median size): decay length λ and its error, p = 1 − e^(−1/λ), and how many sizes it used.
    The values are NaN when fewer than MIN_TAIL sizes are in the tail or all of them equal
    s_min (λ = 0)."""
    sizes = np.asarray(sizes, float)
    if s_min is None:
        s_min = int(math.floor(np.median(sizes))) if sizes.size else 1
    tail = sizes[sizes >= s_min] - s_min
    out = {"from": int(s_min), "samples": int(tail.size), "decay_length": math.nan,
           "decay_length_err": math.nan, "p_clog": math.nan}
    if tail.size < MIN_TAIL:
        return out
    m = float(tail.mean())
    if m <= 0.0:
        return out
    q = m / (1.0 + m)
    lam = 1.0 / math.log1p(1.0 / m)
    m_err = math.sqrt(q) / ((1.0 - q) * math.sqrt(tail.size))
    out.update(decay_length=lam, decay_length_err=lam * lam * m_err / (m * (1.0 + m)),
               p_clog=1.0 - math.exp(-1.0 / lam))
    return out


class Clogging:
    """Clogs and avalanches from exit times (see the module docstring); ``clog_time`` in τ,
    ``tail_from`` the smallest size of the exponential-tail fit (default: the median)."""

    def __init__(self, clog_time: float = DEFAULT_CLOG_TIME, tail_from: int | None = None):
        self.clog_time = check_clog_time(clog_time)
        self.tail_from = tail_from
        self.exit_times = np.empty(0)
        self.window = (math.nan, math.nan)
        self.gaps = np.empty(0)
        self.clog_start = self.clog_end = np.empty(0)  # closed clogs (exit before, exit after)
        self.open_clog: float | None = None  # duration of a clog still open at the window's end
        self.sizes = np.zeros(0, np.int64)  # complete avalanches
        self.avalanche_start = self.avalanche_end = np.empty(0)
        self.first_incomplete = self.last_incomplete = 0  # exits of the incomplete avalanches
        self.flow_rate = self.flow_rate_err = math.nan
        self.tail: dict = exponential_tail([])

    def compute(self, exit_times, t_start: float, t_end: float) -> "Clogging":
        """Analyse the exits at ``exit_times`` in the window [``t_start``, ``t_end``]."""
        t = np.sort(np.asarray(exit_times, float))
        t = t[(t >= t_start) & (t <= t_end)]
        self.exit_times, self.window = t, (float(t_start), float(t_end))
        g = self.gaps = np.diff(t)
        clog = g >= self.clog_time
        self.clog_start, self.clog_end = t[:-1][clog], t[1:][clog]
        tail_gap = t_end - t[-1] if t.size else t_end - t_start
        self.open_clog = float(tail_gap) if t.size and tail_gap >= self.clog_time else None
        # avalanches: runs of exits split at the clogs; the i-th run is t[bounds[i]:bounds[i+1]]
        bounds = np.concatenate([[0], np.flatnonzero(clog) + 1, [t.size]])
        runs = np.diff(bounds)
        complete = np.arange(runs.size)
        first_ok, last_ok = 1, runs.size - (0 if self.open_clog is not None else 1)
        complete = complete[(complete >= first_ok) & (complete < last_ok)]
        self.sizes = runs[complete].astype(np.int64)
        self.avalanche_start = t[bounds[complete]] if t.size else np.empty(0)
        self.avalanche_end = t[bounds[complete + 1] - 1] if t.size else np.empty(0)
        self.first_incomplete = int(runs[0]) if runs.size and t.size else 0
        self.last_incomplete = (int(runs[-1]) if runs.size > 1 and self.open_clog is None else 0)
        flowing = g[~clog]
        if flowing.size and flowing.sum() > 0:
            self.flow_rate = flowing.size / float(flowing.sum())
            self.flow_rate_err = self.flow_rate / math.sqrt(flowing.size)
        else:
            self.flow_rate = self.flow_rate_err = math.nan
        self.tail = exponential_tail(self.sizes, self.tail_from)
        return self

    # -- results -------------------------------------------------------------------------------
    @property
    def n_clogs(self) -> int:
        """Clogs in the window, the open one at its end included."""
        return int(self.clog_start.size + (self.open_clog is not None))

    @property
    def clog_durations(self) -> np.ndarray:
        """Durations of the closed clogs (τ)."""
        return self.clog_end - self.clog_start

    @property
    def mean_size(self) -> float:
        return float(self.sizes.mean()) if self.sizes.size else math.nan

    @property
    def mean_size_err(self) -> float:
        n = self.sizes.size
        return float(self.sizes.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan

    def distribution(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(size, number of avalanches of that size, fraction of avalanches ≥ that size) over
        the distinct sizes of the complete avalanches."""
        if not self.sizes.size:
            return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0)
        size, count = np.unique(self.sizes, return_counts=True)
        survival = np.cumsum(count[::-1])[::-1] / self.sizes.size
        return size, count, survival

    def tail_curve(self, sizes) -> np.ndarray:
        """The fitted fraction of avalanches ≥ s, exp(−(s − s_min)/λ)·P(S ≥ s_min), for s ≥ s_min."""
        lam = self.tail["decay_length"]
        s = np.asarray(sizes, float)
        if not math.isfinite(lam) or not self.sizes.size:
            return np.full(s.shape, math.nan)
        at_min = np.count_nonzero(self.sizes >= self.tail["from"]) / self.sizes.size
        return at_min * np.exp(-(s - self.tail["from"]) / lam)

    def _stats(self, values) -> dict:
        v = np.asarray(values, float)
        if not v.size:
            return {"mean": math.nan, "median": math.nan, "min": math.nan, "max": math.nan}
        return {"mean": float(v.mean()), "median": float(np.median(v)), "min": float(v.min()),
                "max": float(v.max())}

    def as_dict(self) -> dict:
        """The JSON ``clogging`` section."""
        size, count, _ = self.distribution()
        sizes = self.sizes
        return {
            "clog_time": self.clog_time, "t_from": self.window[0], "t_to": self.window[1],
            "exits": int(self.exit_times.size), "clogs": self.n_clogs,
            "open_clog": self.open_clog, "avalanches": int(sizes.size),
            "incomplete_first": self.first_incomplete, "incomplete_last": self.last_incomplete,
            "mean_size": self.mean_size, "mean_size_err": self.mean_size_err,
            "size_std": float(sizes.std(ddof=1)) if sizes.size > 1 else math.nan,
            "size_median": float(np.median(sizes)) if sizes.size else math.nan,
            "size_max": int(sizes.max()) if sizes.size else None,
            "tail": dict(self.tail),
            "clog_duration": self._stats(self.clog_durations),
            "flow_rate": self.flow_rate, "flow_rate_err": self.flow_rate_err,
            "flowing_gaps": {"count": int(np.count_nonzero(self.gaps < self.clog_time)),
                             **self._stats(self.gaps[self.gaps < self.clog_time])},
            "distribution": {"size": size.tolist(), "count": count.tolist()},
        }


def exit_times(run, t_from: float | None = None, t_to: float | None = None):
    """The times of the exits of a silo file and its window (start, end): the exit log's steps
    turned into times by the observables' (step, time) rows (see the module docstring).
    InputFileError for a periodic run, a file without an exit log, or exits it did not log."""
    if not run.drains:
        raise InputFileError(f"{run.path}: not a silo scene (silo.enabled is false, no "
                             f"[[sinks]]), so it has no exits to find clogs in")
    if not run.has_events("exit"):
        raise InputFileError(f"{run.path}: no exit log (/granmd/events/exit; written by granmd "
                             f"since the clogging analysis), so no clogging statistics")
    lost = int(run.group_attrs("/granmd/counters").get("exits_unlogged", 0))
    if lost:
        raise InputFileError(f"{run.path}: {lost} exits were not logged (exits_unlogged), so "
                             f"the exit times are incomplete")
    clock = run.observable("temperature")
    steps = run.events("exit")["step"]
    times = np.interp(steps.astype(float), clock.step.astype(float), clock.time)
    lo = float(clock.time[0]) if t_from is None else max(float(t_from), float(clock.time[0]))
    hi = float(clock.time[-1]) if t_to is None else min(float(t_to), float(clock.time[-1]))
    return times, lo, hi


def critical_power(d, a, d_c, gamma):
    """A·(D_c − D)^(−γ)."""
    return a * np.clip(d_c - np.asarray(d, float), 1e-300, None) ** (-gamma)


class CriticalApertureFit:
    """The mean avalanche size against the aperture, ⟨s⟩ = A·(D_c − D)^(−γ): Zuriguel et al.,
    Phys. Rev. E 71, 051303 (2005) found it for a 3D silo of beads: a power-law divergence at a
    finite critical aperture D_c beyond which the silo would not clog. In a 2D silo Janda et
    al., EPL 84, 44002 (2008) found instead no critical outlet size; a power law whose D_c lies
    far beyond the apertures fitted, with a large γ, is the same growth as an exponential, and
    ``resolved`` (D_c more than its error beyond the largest aperture) says whether the data
    place D_c at all.

    Fitted as ln⟨s⟩ = ln A − γ·ln(D_c − D) by least squares (``scipy.optimize.curve_fit``),
    weighted by σ_ln = err/⟨s⟩ when every error is positive, with D_c > max D; the errors are the
    square roots of the covariance's diagonal (scaled by the residuals, as the Beverloo fits'),
    A's from ln A's. Three parameters: four apertures at least."""

    def __init__(self):
        self.A = self.A_err = self.d_c = self.d_c_err = self.gamma = self.gamma_err = None
        self.r2 = None
        self.aperture = self.mean_size = self.mean_size_err = np.empty(0)

    def compute(self, aperture, mean_size, mean_size_err=None) -> "CriticalApertureFit":
        from granmd.analysis.fitting import fit, r_squared

        d = np.asarray(aperture, float)
        s = np.asarray(mean_size, float)
        err = (np.full(d.shape, math.nan) if mean_size_err is None
               else np.asarray(mean_size_err, float))
        keep = np.isfinite(d) & np.isfinite(s) & (s > 0)
        order = np.argsort(d[keep])
        d, s, err = d[keep][order], s[keep][order], err[keep][order]
        self.aperture, self.mean_size, self.mean_size_err = d, s, err
        if len(np.unique(d)) < 4:
            return self
        sigma = err / s if np.all(np.isfinite(err)) and np.all(err > 0) else None
        top, span = float(d.max()), float(d.max() - d.min())

        def model(x, ln_a, d_c, gamma):
            return ln_a - gamma * np.log(np.clip(d_c - x, 1e-300, None))

        best = None
        for d_c0 in top + span * np.array([0.05, 0.2, 0.5, 1.0, 3.0]):  # a few starts
            gamma0 = -np.polyfit(np.log(d_c0 - d), np.log(s), 1)[0]
            p0 = (float(np.log(s).mean() + gamma0 * np.log(d_c0 - d).mean()), float(d_c0),
                  float(min(max(gamma0, 0.05), 90.0)))
            try:
                popt, perr = fit(model, d, np.log(s), p0=p0, sigma=sigma,
                                 bounds=([-np.inf, top + 1e-9, 0.01], [np.inf, top + 100 * span, 100.0]))
            except (RuntimeError, ValueError):
                continue
            cost = float(np.sum(((model(d, *popt) - np.log(s)) / (1 if sigma is None else sigma)) ** 2))
            if best is None or cost < best[0]:
                best = (cost, popt, perr)
        if best is None:
            return self
        _, popt, perr = best
        self.A, self.d_c, self.gamma = float(np.exp(popt[0])), float(popt[1]), float(popt[2])
        self.A_err = float(self.A * perr[0])
        self.d_c_err, self.gamma_err = float(perr[1]), float(perr[2])
        self.r2 = r_squared(np.log(s), model(d, *popt))
        return self

    def curve(self, aperture) -> np.ndarray:
        return critical_power(aperture, self.A, self.d_c, self.gamma)

    def as_dict(self) -> dict:
        """The JSON form: D_c, γ, A with errors, R² of ln⟨s⟩ and the table fitted."""
        resolved = (None if self.d_c is None or self.d_c_err is None
                    or not math.isfinite(self.d_c_err)
                    else bool(self.d_c_err < self.d_c - float(self.aperture.max())))
        return {"d_c": self.d_c, "d_c_err": self.d_c_err, "resolved": resolved,
                "gamma": self.gamma,
                "gamma_err": self.gamma_err, "A": self.A, "A_err": self.A_err, "r2": self.r2,
                "table": [{"aperture": float(a), "mean_size": float(m), "mean_size_err": float(e)}
                          for a, m, e in zip(self.aperture, self.mean_size, self.mean_size_err)]}
