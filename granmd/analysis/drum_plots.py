"""The figures of a rotating drum (granmd.analysis.drum): the angle of the free surface against
time with the steady window, the velocity profile across the surface against the rigid
rotation, and across runs the angle and the flowing layer against the Froude number."""

from __future__ import annotations

import numpy as np


def draw_drum_angle(ax, drum) -> None:
    """θ(t) of every frame, the steady window shaded, its mean ± error."""
    ax.plot(drum.times, drum.angles, ".-", lw=0.6, ms=3, color="C0", label="line fit per frame")
    t0, t1 = drum.window
    ax.axvspan(t0, t1, color="0.9", zorder=0, label="steady window (MSER-5)")
    a = drum.angle
    ax.axhline(a.mean, color="C3", lw=1, label=f"θ = {a.mean:.2f} ± {a.err:.2f}°")
    ax.set_xlabel("t (τ)")
    ax.set_ylabel("surface angle θ (°)")
    ax.set_title(f"free surface, Fr = {drum.froude:.3g}")
    ax.legend(fontsize=7, loc="lower right")


def draw_drum_profile(ax, drum) -> None:
    """u(η) along the surface on the line through the centre, the rigid rotation, the base of
    the flowing layer and the surface."""
    ax.plot(drum.velocity, drum.eta, ".-", color="C0", ms=3, label="u = v·ŝ (window mean)")
    ax.plot(drum.rigid, drum.eta, "--", color="0.5", label="rigid rotation −Ωη")
    ax.axhline(drum.surface_height, color="C2", lw=1, label="free surface")
    ax.axhline(drum.surface_height - drum.thickness, color="C3", lw=1,
               label=f"u = 0: h = {drum.thickness:.2f} ± {drum.thickness_err:.2f} σ")
    ax.axvline(0.0, color="k", lw=0.5)
    ax.set_xlabel("velocity up the slope u (σ/τ)")
    ax.set_ylabel("height above the centre η (σ)")
    ax.set_title("velocity across the surface")
    ax.legend(fontsize=7, loc="lower left")


def draw_drum_sweep(axes, rows: list[dict]) -> None:
    """θ and h/⟨d⟩ against Fr (``granmd analyze``'s drum sections, one per run)."""
    fr = np.array([r["froude"] for r in rows])
    for ax, key, label in ((axes[0], "angle", "dynamic angle of repose θ (°)"),
                           (axes[1], "thickness", "flowing layer h / ⟨d⟩")):
        scale = np.array([1.0 if key == "angle" else 1.0 / r["mean_diameter"] for r in rows])
        y = np.array([r[key] for r in rows], float) * scale
        err = np.array([np.nan if r[key + "_err"] is None else r[key + "_err"] for r in rows],
                       float) * scale
        ax.errorbar(fr, y, yerr=err, fmt="o-", capsize=3)
        ax.set_xscale("log")
        ax.set_xlabel("Froude number Fr = Ω²R/g")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
