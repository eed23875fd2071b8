"""The study's figure: error against cost with the Pareto fronts, and the position error
growth of the dt runs."""

from __future__ import annotations

import math

import numpy as np

from granmd.errors import GranmdError
from granmd.studies.accuracy.measures import NOISE_PERTURBATION


def pareto_front(cost, err) -> np.ndarray:
    """Indices of the points no other point beats in both cost and error, by cost."""
    cost, err = np.asarray(cost, float), np.asarray(err, float)
    order = np.argsort(cost, kind="stable")
    front, best = [], math.inf
    for k in order:
        if np.isfinite(cost[k]) and np.isfinite(err[k]) and err[k] < best:
            front.append(k)
            best = err[k]
    return np.array(front, int)


def write_plot(study, directory, name: str = "accuracy.png") -> str:
    """Error against cost (log–log, Pareto fronts highlighted) and the position error growth."""
    from pathlib import Path

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory = Path(directory)
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise GranmdError(f"--plots {directory}: cannot create the directory ({err.strerror})") from None
    rows = [r for r in study.rows if r["group"] != "reference"]
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    panels = [("energy_fluctuation", "energy fluctuation / E (γ = 0)"),
              ("position_error", f"position error at t = {study.position_horizon:.3g} τ (σ)"),
              ("observable_error", f"{study.plan.kind} error (relative)")]
    styles = {"dt": ("o", "C0"), "neighbours": ("s", "C2"), "unsafe": ("x", "C3"),
              "combined": ("*", "C1")}
    for ax, (key, title) in zip(axes.flat, panels):
        cost = np.array([r["cost"] for r in rows])
        err = np.array([r[key] for r in rows])
        shown = np.isfinite(cost) & np.isfinite(err) & (err > 0)
        for group, (marker, colour) in styles.items():
            k = [i for i, r in enumerate(rows) if r["group"] == group and shown[i]]
            if k:
                ax.scatter(cost[k], err[k], marker=marker, color=colour, label=group, zorder=3)
        front = pareto_front(np.where(shown, cost, np.nan), np.where(shown, err, np.nan))
        if len(front):
            ax.plot(cost[front], err[front], "-", color="k", lw=2.5, alpha=0.35, zorder=2,
                    label="Pareto front")
        for i in np.flatnonzero(shown):
            if rows[i]["group"] == "dt":
                ax.annotate(rows[i]["setting"].split()[0], (cost[i], err[i]), fontsize=7,
                            xytext=(4, 2), textcoords="offset points")
        ax.axhline(study.tol, ls="--", color="grey", lw=1, label=f"tol {study.tol:g}")
        if key == "observable_error" and study.observable_floor > 0:
            ax.axhline(study.observable_floor, ls=":", color="C4", lw=1.2, label="noise floor")
        if np.count_nonzero(shown):
            ax.set_xscale("log")
            ax.set_yscale("log")
        ax.set_xlabel("cost (wall s per τ)")
        ax.set_title(title, fontsize=10)
        ax.legend(fontsize=7)
    ax = axes.flat[3]
    t = study.sample_times
    for s, curve in study.curves.items():
        if s.safe and s.radius_factor == study.plan.scene.neighbors.radius_factor and \
                s.interval == study.plan.scene.neighbors.interval:
            ok = np.isfinite(curve) & (curve > 0)
            ax.plot(t[ok], curve[ok], label=s.label().split()[0])
    ok = np.isfinite(study.noise_curve) & (study.noise_curve > 0)
    ax.plot(t[ok], study.noise_curve[ok], "k:", label=f"reference started {NOISE_PERTURBATION:g} r_c away")
    ax.axvline(study.position_horizon, color="grey", ls=":", label="t_p")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("t (τ)")
    ax.set_ylabel("RMS distance to the reference (σ)")
    ax.set_title("position error growth", fontsize=10)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = directory / name
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)
