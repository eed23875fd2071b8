"""A vibrated bed (a floor wall with ``oscillate`` along y under gravity): the bed's
centre-of-mass height averaged over whole periods, against the dimensionless acceleration

    Γ = A ω² / g,   ω = 2πf,

of the floor's motion p(t) = p₀ + A sin(ωt) ŷ. Below Γ = 1 the floor never accelerates
downward faster than g, so the bed rides on it and its mean height is that at rest; above it the
bed leaves the floor once a period and its mean height rises (P. Evesque and J. Rajchenbach,
Phys. Rev. Lett. 62, 44 (1989); E. Clément and J. Rajchenbach, Europhys. Lett. 16, 133 (1991);
S. Luding, H. J. Herrmann and A. Blumen, Phys. Rev. E 50, 3100 (1994), the inelastic bed's
centre of mass against the driving).

Height: y_cm(t) = Σ m_i y_i/Σ m_i of each frame, less the floor's rest line y₀; averaged frame
by frame within each whole period of the window (frames at the same phases in every period:
the frame interval divides the period, else a note), then over the periods: mean and the
blocking error of the period means (granmd.analysis.blocking), and the slope of the period
means against time (a bed still compacting or dilating drifts). The window starts after
``transient`` periods (default 10) unless ``--from`` is given.

Take-off: the gap between the floor, at y₀ + A sin(ωt) at each frame's time, and the lowest
grain's bottom, min_i(y_i − a_i); the fraction of frames with a positive gap is the share of
the time the whole bed is in the air (0 below Γ = 1; frames resolve it to their interval).
"""

from __future__ import annotations

import math

import numpy as np

from granmd.analysis.blocking import block_average
from granmd.errors import InputFileError

#: Periods left out at the start by default (the bed's settling and first take-offs).
TRANSIENT_PERIODS = 10


class VibratedBed:
    """The centre-of-mass height of a vibrated bed over whole periods."""

    def __init__(self, t_from: float | None = None, t_to: float | None = None,
                 transient: int = TRANSIENT_PERIODS):
        self.t_from, self.t_to, self.transient = t_from, t_to, transient
        self.notes: list[str] = []

    def compute(self, run) -> "VibratedBed":
        scene = run.scene()
        floors = [w for w in scene.walls if w.oscillate is not None and w.kind == "segment"]
        if not floors or scene.gravity.g <= 0.0:
            raise InputFileError(f"{run.path}: not a vibrated bed (no segment wall with "
                                 f"oscillate under gravity.g > 0)")
        floor = floors[0]
        o = floor.oscillate
        self.path = run.path
        self.amplitude = o.amplitude * abs(o.direction[1]) / math.hypot(*o.direction)
        self.frequency, self.g = o.frequency, scene.gravity.g
        self.gamma = self.amplitude * (2.0 * math.pi * self.frequency) ** 2 / self.g
        self.y0 = 0.5 * (floor.start[1] + floor.to[1])
        period = 1.0 / self.frequency
        t_start = self.t_from if self.t_from is not None else self.transient * period
        times = run.frame_times
        t_end = times[-1] if self.t_to is None else min(self.t_to, times[-1])
        periods = int(math.floor((t_end - t_start) / period + 1e-9))
        if periods < 2:
            raise InputFileError(f"{run.path}: {periods} whole period(s) of the floor "
                                 f"(1/f = {period:g}τ) from t = {t_start:g}: at least 2 needed")
        step = float(np.median(np.diff(times)))
        per = period / step
        if abs(per - round(per)) > 1e-6:
            self.notes.append(f"vibrated bed: the frame interval {step:g}τ does not divide the "
                              f"period {period:g}τ: the period means sample other phases")
        m, radius = run.masses(), 0.5 * run.diameters()
        means, gaps = [], []
        omega = 2.0 * math.pi * self.frequency
        for k in range(periods):
            lo, hi = t_start + k * period, t_start + (k + 1) * period
            idx = np.flatnonzero((times >= lo - 1e-9) & (times < hi - 1e-9))
            ys = []
            for t, _, x, _ in run.frames(idx):
                ys.append(float(m @ x[:, 1]) / float(m.sum()))
                floor_y = self.y0 + self.amplitude * math.sin(omega * t)
                gaps.append(float(np.min(x[:, 1] - radius)) - floor_y)
            means.append(np.mean(ys) - self.y0)
        self.period_means = np.array(means)
        self.gaps = np.array(gaps)
        self.airborne = float(np.mean(self.gaps > 0.0))
        self.drift = float(np.polyfit(np.arange(periods) * period, self.period_means, 1)[0])
        self.height = block_average(self.period_means)
        self.t_start, self.periods = t_start, periods
        return self

    def as_dict(self) -> dict:
        return {"amplitude": self.amplitude, "frequency": self.frequency, "g": self.g,
                "gamma": self.gamma, "floor_y": self.y0, "from": self.t_start,
                "periods": self.periods, "height": self.height.as_dict(),
                "airborne_fraction": self.airborne, "largest_gap": float(self.gaps.max()),
                "height_drift": self.drift}


def bed_block(rows) -> str:
    """The table of ``granmd analyze --vibrated-bed``: one line per file, Γ ascending."""
    lines = ["vibrated bed: centre-of-mass height above the floor's rest line, averaged over "
             "whole periods", f"  {'Γ':>6} {'A (σ)':>8} {'f (1/τ)':>8} {'periods':>7} "
             f"{'h_cm (σ)':>10} {'± err':>8} {'drift (σ/τ)':>11} {'airborne':>8}  file"]
    for path, d in sorted(rows, key=lambda r: r[1]["gamma"]):
        h = d["height"]
        lines.append(f"  {d['gamma']:6.3g} {d['amplitude']:8.4g} {d['frequency']:8.4g} "
                     f"{d['periods']:7d} {h['mean']:10.5g} {h['err']:8.2g} "
                     f"{d['height_drift']:11.2g} {d['airborne_fraction']:8.3f}  {path}")
    return "\n".join(lines)


def write_bed_plot(beds, directory):
    """h_cm against Γ with its errors: ``vibrated_bed.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    beds = sorted(beds, key=lambda b: b.gamma)
    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    ax.errorbar([b.gamma for b in beds], [b.height.mean for b in beds],
                yerr=[b.height.err for b in beds], fmt="o-", capsize=3)
    ax.axvline(1.0, color="grey", lw=0.8, ls=":", label="Γ = 1")
    ax.set_xlabel("Γ = Aω²/g")
    ax.set_ylabel("centre-of-mass height above the floor (σ)")
    ax.legend()
    fig.tight_layout()
    out = directory / "vibrated_bed.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return [out]


def vibrated_bed_files(batch, files):
    """``granmd analyze --vibrated-bed``: each file's bed as its ``vibrated_bed`` key, the
    table across the files in the text, and the plot with ``--plots``."""
    from granmd.analysis.report import finite_or_none
    from granmd.io.reader import RunFile

    beds, rows = [], []
    for path, analysis in zip(files, batch.analyses):
        with RunFile(path) as run:
            bed = VibratedBed(batch.t_from, batch.t_to).compute(run)
        d = finite_or_none(bed.as_dict())
        analysis.result["vibrated_bed"] = d
        analysis.result["notes"] = analysis.result["notes"] + bed.notes
        beds.append(bed)
        rows.append((path, d))
    batch.blocks.append(bed_block(rows))
    batch.plotters.append(lambda directory: write_bed_plot(beds, directory))
    return batch
