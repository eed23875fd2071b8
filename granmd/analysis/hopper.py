"""Several ``[hopper]`` files analysed together (``granmd analyze FILE...``; the scenes of
granmd/config/hopper.py): the flow rate against the outlet with a Beverloo fit per half-angle,
and the clogging statistics against the obstacle's height per outlet.

Flow (:class:`HopperFlow`): the files are grouped by the funnel's half-angle θ; in a group the
flow rates of the files of one outlet D (seeds) are averaged, the error the standard error of
the mean from their spread (std/√n, ddof = 1), or a single file's fit error (a lower bound: the
samples are correlated in time); then :class:`~granmd.analysis.beverloo.BeverlooFit` fits
W = C(D − k)^(3/2) and W = C(D − k)^β across the outlets (W. A. Beverloo, H. A. Leniger, J. van
de Velde, Chem. Eng. Sci. 15, 260 (1961), whose experiments were hoppers; in 2D the exponent is
3/2). D is the width between the walls' points, in mean diameters ⟨d⟩.

Clogging (:class:`ObstacleClogging`): the files are grouped by the outlet; in a group the
complete avalanches (granmd.analysis.clogging) of the files with the same obstacle (none, or
its height h above the outlet's centre and its radius) are pooled, ⟨s⟩ the mean of the union
and its error std/√n (the avalanches are independent: each clog starts afresh) — the
comparison of I. Zuriguel, A. Janda, A. Garcimartín, C. Lozano, R. Arévalo, D. Maza, Phys. Rev.
Lett. 107, 278001 (2011): an obstacle above the outlet makes the avalanches larger by up to two
orders of magnitude, most at a height where the obstacle relieves the pressure on the arch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


@dataclass
class HopperFile:
    """What the study reads of one file: its hopper keys and its analysis."""

    half_angle: float
    outlet: float
    obstacle: tuple[float, float] | None  # (height, radius) in ⟨d⟩, or None
    analysis: object  # granmd.analysis.report.FileAnalysis


def hopper_files(files, analyses) -> list[HopperFile]:
    """The files of ``[hopper]`` scenes (with their analyses); empty unless every file is one."""
    from granmd.io.reader import RunFile

    out = []
    for path, a in zip(files, analyses):
        with RunFile(path) as run:
            if not run.parameter("hopper.enabled", False) or run.is_silo:
                return []
            p = {k: float(run.parameter(f"hopper.{k}")) for k in
                 ("half_angle", "outlet", "obstacle_height", "obstacle_radius")}
        ob = (p["obstacle_height"], p["obstacle_radius"]) if p["obstacle_radius"] > 0 else None
        out.append(HopperFile(p["half_angle"], p["outlet"], ob, a))
    return out


def _mean_and_error(values, errors) -> tuple[float, float]:
    w = np.asarray(values, float)
    if w.size > 1:
        return float(w.mean()), float(w.std(ddof=1) / math.sqrt(w.size))
    return float(w[0]), float(errors[0])


@dataclass
class HopperFlow:
    """W(D) and its Beverloo fits, one per half-angle."""

    table: dict = field(default_factory=dict)  # θ → list of (D, files, W, W_err)
    fits: dict = field(default_factory=dict)  # θ → BeverlooFit (three outlets at least)

    def compute(self, files: list[HopperFile]) -> "HopperFlow":
        from granmd.analysis.beverloo import BeverlooFit

        flowing = [f for f in files if f.analysis.flow is not None and f.obstacle is None]
        for angle in sorted({f.half_angle for f in flowing}):
            rows = []
            group = [f for f in flowing if f.half_angle == angle]
            for outlet in sorted({f.outlet for f in group}):
                same = [f.analysis.flow for f in group if f.outlet == outlet]
                w, err = _mean_and_error([s.flow_rate for s in same],
                                         [s.flow_rate_err for s in same])
                rows.append((outlet, len(same), w, err))
            self.table[angle] = rows
            if len(rows) >= 3:
                self.fits[angle] = BeverlooFit().compute([r[0] for r in rows],
                                                         [r[2] for r in rows],
                                                         [r[3] for r in rows])
        return self

    def as_dict(self) -> dict:
        return {"angles": [
            {"half_angle": angle,
             "table": [{"outlet": d, "files": n, "flow_rate": w, "flow_rate_err": e}
                       for d, n, w, e in rows],
             "beverloo": self.fits[angle].as_dict() if angle in self.fits else None}
            for angle, rows in self.table.items()]}

    def plot(self, ax) -> None:
        for k, (angle, rows) in enumerate(self.table.items()):
            colour = f"C{k}"
            d = np.array([r[0] for r in rows])
            ax.errorbar(d, [r[2] for r in rows], yerr=[r[3] for r in rows], fmt="o",
                        color=colour, capsize=3, label=f"θ = {angle:g}°")
            fit = self.fits.get(angle)
            if fit is not None and fit.C is not None:
                dd = np.linspace(max(fit.k, 0.0) + 1e-3, d.max() * 1.05, 100)
                ax.plot(dd, fit.C * (dd - fit.k) ** 1.5, color=colour, lw=1,
                        label=f"C(D − k)^3/2: C = {fit.C:.3g}, k = {fit.k:.3g}")
        ax.set_xlabel("outlet D / ⟨d⟩ (between the walls' points)")
        ax.set_ylabel("flow rate W / (grains/τ)")
        ax.set_title("hopper: W(D) per half-angle θ, Beverloo fits")
        ax.legend(fontsize=8)


@dataclass
class ObstacleClogging:
    """⟨s⟩ per outlet and obstacle (none, or its height and radius)."""

    table: dict = field(default_factory=dict)  # D → list of (obstacle, files, n, ⟨s⟩, err)

    def compute(self, files: list[HopperFile]) -> "ObstacleClogging":
        clogged = [f for f in files if f.analysis.clogging is not None]
        for outlet in sorted({f.outlet for f in clogged}):
            group = [f for f in clogged if f.outlet == outlet]
            rows = []
            for ob in sorted({f.obstacle for f in group}, key=lambda o: (o is not None, o)):
                sizes = np.concatenate([f.analysis.clogging.sizes for f in group
                                        if f.obstacle == ob]).astype(float)
                n = sizes.size
                mean = float(sizes.mean()) if n else math.nan
                err = float(sizes.std(ddof=1) / math.sqrt(n)) if n > 1 else math.nan
                rows.append((ob, sum(f.obstacle == ob for f in group), n, mean, err))
            self.table[outlet] = rows
        return self

    @property
    def has_obstacles(self) -> bool:
        return any(r[0] is not None for rows in self.table.values() for r in rows)

    def as_dict(self) -> dict:
        return {"outlets": [
            {"outlet": d, "table": [
                {"obstacle_height": None if ob is None else ob[0],
                 "obstacle_radius": None if ob is None else ob[1], "files": k,
                 "avalanches": n, "mean_size": m, "mean_size_err": e}
                for ob, k, n, m, e in rows]}
            for d, rows in self.table.items()]}

    def plot(self, ax) -> None:
        for k, (outlet, rows) in enumerate(self.table.items()):
            colour = f"C{k}"
            with_ob = [r for r in rows if r[0] is not None]
            if with_ob:
                ax.errorbar([r[0][0] for r in with_ob], [r[3] for r in with_ob],
                            yerr=[r[4] for r in with_ob], fmt="o-", color=colour, capsize=3,
                            label=f"D = {outlet:g}: with the obstacle")
            for r in rows:
                if r[0] is None and math.isfinite(r[3]):
                    if math.isfinite(r[4]):
                        ax.axhspan(r[3] - r[4], r[3] + r[4], color=colour, alpha=0.12, lw=0)
                    ax.axhline(r[3], color=colour, ls="--", lw=1,
                               label=f"D = {outlet:g}: no obstacle, ⟨s⟩ = {r[3]:.3g} ± "
                                     f"{r[4]:.2g}")
        ax.set_yscale("log")
        ax.set_xlabel("obstacle height h above the outlet's centre / ⟨d⟩")
        ax.set_ylabel("mean avalanche size ⟨s⟩ / grains")
        ax.set_title("clogging with an obstacle above the outlet (Zuriguel et al. 2011)")
        ax.legend(fontsize=8)


@dataclass
class HopperStudy:
    """Both comparisons of a set of hopper files (``compute`` returns self)."""

    files: list
    flow: HopperFlow | None = None
    clogging: ObstacleClogging | None = None

    def compute(self) -> "HopperStudy":
        self.flow = HopperFlow().compute(self.files)
        self.clogging = ObstacleClogging().compute(self.files)
        return self

    def as_dict(self) -> dict:
        from granmd.analysis.report import finite_or_none

        return finite_or_none({"flow": self.flow.as_dict(), "clogging": self.clogging.as_dict()})

    def text(self) -> str:
        from granmd.analysis.report import finite_or_none
        from granmd.analysis.table import beverloo_block

        lines = ["== Hopper: flow rate W against the outlet D per half-angle θ (D between the "
                 "walls' points, seeds averaged)"]
        for angle, rows in self.flow.table.items():
            lines.append(f"-- half-angle θ = {angle:g}°")
            fit = self.flow.fits.get(angle)
            if fit is not None:
                lines.append(beverloo_block(finite_or_none(fit.as_dict())))
            else:
                lines += [f"  D = {d:g}: W = {w:.4g} ± {e:.2g}  ({n} file(s))"
                          for d, n, w, e in rows]
                lines.append("  (the Beverloo fit needs three outlets)")
        if any(r[2] for rows in self.clogging.table.values() for r in rows):
            lines.append("== Hopper: mean avalanche size ⟨s⟩ per outlet and obstacle")
            for d, rows in self.clogging.table.items():
                for ob, k, n, m, e in rows:
                    what = "no obstacle" if ob is None else f"obstacle h = {ob[0]:g}, R = {ob[1]:g}"
                    lines.append(f"  D = {d:g}, {what}: ⟨s⟩ = {m:.4g} ± {e:.2g}  ({n} "
                                 f"avalanches, {k} file(s))")
        return "\n".join(lines)

    def write_plots(self, plots_dir) -> list:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        written = []
        if self.flow.table:
            fig, ax = plt.subplots(figsize=(6.4, 4.8))
            self.flow.plot(ax)
            path = plots_dir / "hopper_flow.png"
            fig.savefig(path, dpi=120, bbox_inches="tight")
            plt.close(fig)
            written.append(path)
        if self.clogging.has_obstacles:
            fig, ax = plt.subplots(figsize=(6.4, 4.8))
            self.clogging.plot(ax)
            path = plots_dir / "obstacle_clogging.png"
            fig.savefig(path, dpi=120, bbox_inches="tight")
            plt.close(fig)
            written.append(path)
        return written
