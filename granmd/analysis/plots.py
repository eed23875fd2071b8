"""The figures of ``granmd analyze --plots DIR`` (matplotlib, Agg backend: no display needed).

Each ``draw_*`` function fills one axes from a :class:`FileAnalysis` and its open
:class:`RunFile`; ``granmd render --dashboard`` puts six of them on one figure.

    <stem>_temperature.png   T(t) with the Haff fit T0/(1 + t/τ)²
    <stem>_velocity.png      vx and vy histograms with their Gaussian fits
    <stem>_speed.png         speed histogram with the 2D Maxwell–Boltzmann density at T
    <stem>_silo.png          silo count with the flow-rate line (silo scenes)
    <stem>_budget.png        energy-budget terms and the conserved sum
    <stem>_frame.png         the last frame: each grain at its diameter, aperture marked
    <stem>_avalanches.png    (silo) avalanche sizes P(S ≥ s) with the exponential tail, and the
                             exits against time with the clogs shaded
    <stem>_shear.png         (sheared) τ(t), P(t) and μ(t) with the steady window shaded, and the
                             velocity profile u_x(y) with its line and the imposed γ̇(y − L_y/2)
    beverloo.png             flow rate against aperture with both Beverloo curves
    <stem>_dynamics.png      (--dynamics) MSD, α₂, VACF, speed distribution
                             (granmd.analysis.dynamics_plots)
    rheology.png             μ(I) and φ(I) of several sheared files with their fits
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from granmd.analysis.beverloo import beverloo  # noqa: E402
from granmd.analysis.frame_picture import FramePicture, speed_scale  # noqa: E402
from granmd.analysis.maxwell import speed_density  # noqa: E402
from granmd.io.reader import RunFile  # noqa: E402
from granmd.analysis.report import FileAnalysis  # noqa: E402


def no_data(ax, what: str) -> None:
    """An empty panel says so, instead of showing empty 0–1 axes."""
    ax.set_axis_off()
    ax.text(0.5, 0.5, f"no data: {what}", transform=ax.transAxes, ha="center", va="center",
            color="0.4", wrap=True)


def draw_temperature(ax, analysis: FileAnalysis, run: RunFile, t_from=None, t_to=None) -> None:
    series = run.observable("temperature").window(t_from, t_to)
    if series.value.size == 0:
        return no_data(ax, "no temperature samples in the window")
    ax.plot(series.time, series.value, lw=1, label="T (mean KE per grain)")
    cooling = analysis.cooling
    if cooling is not None and cooling.haff_tau is not None:
        lo, hi = cooling.window
        t = np.linspace(lo, hi, 200)
        ax.plot(t, cooling.curve(t), "--", color="tab:red",
                label=f"Haff T0/(1+t/τ)², τ = {cooling.haff_tau:.3g}")
    if series.value.size and np.all(series.value > 0) and series.value.max() > 10 * series.value.min():
        ax.set_yscale("log")
    ax.set_xlabel("time t / τ")
    ax.set_ylabel("temperature T / ε")
    ax.legend(fontsize="small")


def _populated(h) -> tuple[float, float]:
    """The range of the non-empty bins, widened by 10 % (the stored range is much wider)."""
    filled = np.flatnonzero(h.counts)
    if filled.size == 0:
        return float(h.edges[0]), float(h.edges[-1])
    lo, hi = h.edges[filled[0]], h.edges[filled[-1] + 1]
    pad = 0.1 * (hi - lo)
    return float(max(lo - pad, h.edges[0])), float(min(hi + pad, h.edges[-1]))


def draw_component(ax, analysis: FileAnalysis, name: str) -> None:
    """Histogram ``name`` (vx or vy) as a density with its Gaussian fit."""
    h = analysis.histograms[name]
    total = h.counts.sum()
    if total <= 0:
        return no_data(ax, f"the {name} histogram is empty")
    dens = h.counts / (total * np.diff(h.edges))
    ax.stairs(dens, h.edges, fill=True, alpha=0.4, label=f"{name} histogram")
    fit = analysis.fits.get(name)
    if fit is not None:
        v = np.linspace(*_populated(h), 400)
        ax.plot(v, fit.curve(v), color="tab:red",
                label=f"Gauss fit σ = {fit.sigma:.4g}, w = {fit.w:.4g}\nR² = {fit.r2:.4f}")
    ax.set_xlim(*_populated(h))
    ax.set_xlabel(f"{name} / (ε/m)^½")
    ax.set_ylabel("probability density")
    ax.legend(fontsize="small")


def draw_speed(ax, analysis: FileAnalysis) -> None:
    h = analysis.histograms["speed"]
    total = h.counts.sum()
    if total <= 0:
        return no_data(ax, "the speed histogram is empty")
    dens = h.counts / (total * np.diff(h.edges))
    ax.stairs(dens, h.edges, fill=True, alpha=0.4, color="tab:green", label="speed histogram")
    if analysis.maxwell is not None:
        s = np.linspace(*_populated(h), 400)
        ax.plot(s, speed_density(s, analysis.maxwell.temperature), color="tab:red",
                label=f"2D Maxwell–Boltzmann, T = {analysis.maxwell.temperature:.4g}")
    ax.set_xlim(*_populated(h))
    ax.set_xlabel("speed |v| / (ε/m)^½")
    ax.set_ylabel("probability density")
    ax.legend(fontsize="small")


def draw_silo(ax, analysis: FileAnalysis, run: RunFile, t_from=None, t_to=None) -> None:
    series = run.observable("silo_count").window(t_from, t_to)
    if series.value.size == 0:
        return no_data(ax, "no silo_count samples in the window")
    ax.plot(series.time, series.value, lw=1,
            label="silo_count = −(grains drained); each is re-fed at the top")
    flow = analysis.flow
    if flow is not None:
        t = np.array(flow.window)
        ax.plot(t, flow.line(t), "--", color="tab:red",
                label=f"W = {flow.flow_rate:.4g} ± {flow.flow_rate_err:.2g} grains/τ")
    ax.set_xlabel("time t / τ")
    ax.set_ylabel("silo_count = −(grains drained)")
    ax.legend(fontsize="small")


def draw_budget(ax, analysis: FileAnalysis) -> None:
    budget = analysis.budget
    if budget is None or len(budget.time) == 0:
        return no_data(ax, "no energy samples in the window")
    ax.plot(budget.time, budget.total_energy, lw=1, label="total_energy (KE + U)")
    for name, series in budget.terms.items():
        sign = budget.signs[name]
        ax.plot(series.time, sign * np.asarray(series.value, float), lw=1,
                label=f"{'+' if sign > 0 else '−'} {name}")
    ax.plot(budget.time, budget.conserved, "k--", lw=1.5, label="conserved sum")
    ax.set_xlabel("time t / τ")
    ax.set_ylabel("energy / ε")
    ax.legend(fontsize="x-small")


def draw_last_frame(ax, run: RunFile, t_to=None, colorbar=True) -> None:
    indices = run.frame_indices(None, t_to)
    if indices.size == 0:
        return no_data(ax, "no frames written")
    time, _, pos, vel = run.frame(int(indices[-1]))
    picture = FramePicture(ax, run, speed_scale(run, vel), colorbar=colorbar)
    picture.update(time, pos, vel)


def draw_beverloo(ax, beverloo_result, unit: str = "grain diameters") -> None:
    """Flow rate against aperture with both fits; ``unit``: what D is counted in."""
    d, w, err = beverloo_result.aperture, beverloo_result.flow_rate, beverloo_result.flow_rate_err
    ax.errorbar(d, w, yerr=err, fmt="o", label="measured W")
    x = np.linspace(d.min() * 0.9, d.max() * 1.05, 200)
    if beverloo_result.C is not None:
        ax.plot(x, beverloo(x, beverloo_result.C, beverloo_result.k), color="tab:red",
                label=f"C(D−k)^3/2: C = {beverloo_result.C:.3g}, k = {beverloo_result.k:.3g}")
    if beverloo_result.beta is not None:
        ax.plot(x, beverloo(x, beverloo_result.free_C, beverloo_result.free_k, beverloo_result.beta),
                "--", color="tab:purple", label=f"C(D−k)^β: β = {beverloo_result.beta:.3g}")
    ax.set_xlabel(f"aperture D / {unit}")
    ax.set_ylabel("flow rate W / (grains/τ)")
    ax.legend(fontsize="small")


def draw_avalanches(ax, clog, label: str = "") -> None:
    """The fraction of avalanches of at least s grains (log scale) and the exponential tail."""
    size, _, survival = clog.distribution()
    if not size.size:
        ax.text(0.5, 0.5, "no complete avalanche", transform=ax.transAxes, ha="center")
        return
    ax.step(size, survival, where="post", label=label or f"{clog.sizes.size} avalanches, "
            rf"$\langle s\rangle$ = {clog.mean_size:.3g} ± {clog.mean_size_err:.2g}")
    tail = clog.tail
    if np.isfinite(tail["decay_length"]):
        s = np.linspace(tail["from"], size.max(), 200)
        ax.plot(s, clog.tail_curve(s), "--", color="tab:red",
                label=f"exp(−s/λ), λ = {tail['decay_length']:.3g} ± "
                      f"{tail['decay_length_err']:.2g} (s ≥ {tail['from']})")
    ax.set_yscale("log")
    ax.set_xlabel("avalanche size s / grains")
    ax.set_ylabel("fraction of avalanches ≥ s")
    ax.legend(fontsize="small")


def draw_exits(ax, clog) -> None:
    """The exits counted against time, the clogs shaded."""
    t = clog.exit_times
    ax.step(t, np.arange(1, t.size + 1), where="post", lw=1, label="exits")
    for k, (a, b) in enumerate(zip(clog.clog_start, clog.clog_end)):
        ax.axvspan(a, b, color="tab:orange", alpha=0.3, lw=0,
                   label=f"clogs ≥ {clog.clog_time:g} τ" if k == 0 else None)
    if clog.open_clog is not None:
        ax.axvspan(t[-1], clog.window[1], color="tab:red", alpha=0.2, lw=0, label="open clog")
    ax.set_xlabel("time t / τ")
    ax.set_ylabel("grains that left")
    ax.legend(fontsize="small")


def draw_shear_stress(ax, shear) -> None:
    """τ(t), P(t) and μ(t) of a sheared run (granmd.analysis.rheology), the window shaded."""
    ax.plot(shear.time, shear.p, lw=1, label="P = (Π_xx + Π_yy)/2")
    ax.plot(shear.time, shear.tau, lw=1, label="τ = −Π_yx")
    with np.errstate(invalid="ignore", divide="ignore"):
        ax.plot(shear.time, shear.tau / shear.p, lw=1, color="tab:green", label="μ = τ/P")
    ax.axvspan(shear.t_from, shear.t_to, color="0.85", lw=0,
               label=f"steady window ({'MSER-5' if shear.detected else 'given'})")
    mu = shear.averages["mu"]
    ax.axhline(mu.mean, color="tab:green", ls="--", lw=1,
               label=f"⟨τ⟩/⟨P⟩ = {mu.mean:.4g} ± {mu.err:.2g}")
    ax.set_xlabel("time t / τ")
    ax.set_ylabel("stress / (ε/σ²), μ")
    ax.legend(fontsize="x-small")


def draw_shear_profile(ax, shear) -> None:
    """The velocity profile u_x(y) of a sheared run, its line and the imposed profile."""
    f = shear.frames
    if f is None or f.y.size == 0:
        return no_data(ax, "no frames in the steady window")
    ax.plot(f.u, f.y, "o", ms=3, label=f"u_x of {f.bins} slices, {f.frames} frames")
    y = np.array([0.0, f.mean_height])
    if np.isfinite(f.slope):
        ax.plot(f.line(y), y, color="tab:red",
                label=f"line: slope {f.slope:.4g} = {f.slope / shear.rate:.3f} γ̇, "
                      f"R² = {f.r2:.4f}" if shear.rate > 0 else f"line: slope {f.slope:.4g}")
    ax.plot(shear.rate * (y - 0.5 * f.mean_height), y, "k--", lw=1,
            label=f"imposed γ̇(y − L_y/2), γ̇ = {shear.rate:.4g}")
    ax.set_xlabel("u_x / (σ/τ)")
    ax.set_ylabel("y / σ (in the mean box height)")
    ax.legend(fontsize="x-small")


def draw_rheology(axes, fit, color: str = "C0", label: str = "measured") -> None:
    """μ(I) and φ(I) with their fits (granmd.analysis.mu_of_i.RheologyFit) on two axes."""
    from granmd.analysis.mu_of_i import dacruz_phi, jop_mu

    i = fit.inertial
    ax_mu, ax_phi = axes
    ax_mu.errorbar(i, fit.mu, yerr=fit.mu_err, fmt="o", color=color, label=label)
    x = np.geomspace(i.min() / 1.5, i.max() * 1.5, 200) if i.size else np.zeros(0)
    if fit.mu_s is not None:
        ax_mu.plot(x, jop_mu(x, fit.mu_s, fit.mu_2, fit.i_0), color=color,
                   label=f"μ_s = {fit.mu_s:.3g}, μ₂ = {fit.mu_2:.3g}, I₀ = {fit.i_0:.3g}")
    ax_mu.set_xscale("log")
    ax_mu.set_xlabel("inertial number I")
    ax_mu.set_ylabel("μ = τ/P")
    ax_mu.legend(fontsize="x-small")
    ax_phi.errorbar(i, fit.phi, yerr=fit.phi_err, fmt="o", color=color, label=label)
    if fit.phi_max is not None:
        ax_phi.plot(x, dacruz_phi(x, fit.phi_max, fit.a), color=color,
                    label=f"φ_max = {fit.phi_max:.4g}, a = {fit.a:.3g}")
    ax_phi.set_xscale("log")
    ax_phi.set_xlabel("inertial number I")
    ax_phi.set_ylabel("area fraction φ")
    ax_phi.legend(fontsize="x-small")


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_plots(directory: Path, analyses: list[FileAnalysis], beverloo_result=None,
                t_from=None, t_to=None, rheology_fit=None) -> list[Path]:
    """Write every figure of ``analyses`` into ``directory``; returns the paths written."""
    directory.mkdir(parents=True, exist_ok=True)
    written = []
    for analysis in analyses:
        stem = Path(analysis.path).stem
        with RunFile(analysis.path) as run:
            fig, ax = plt.subplots(figsize=(6, 4))
            draw_temperature(ax, analysis, run, t_from, t_to)
            written.append(_save(fig, directory / f"{stem}_temperature.png"))
            fig, axes = plt.subplots(1, 2, figsize=(10, 4))
            for ax, name in zip(axes, ("vx", "vy")):
                draw_component(ax, analysis, name)
            written.append(_save(fig, directory / f"{stem}_velocity.png"))
            fig, ax = plt.subplots(figsize=(6, 4))
            draw_speed(ax, analysis)
            written.append(_save(fig, directory / f"{stem}_speed.png"))
            if run.is_silo and run.has_observable("silo_count"):
                fig, ax = plt.subplots(figsize=(6, 4))
                draw_silo(ax, analysis, run, t_from, t_to)
                written.append(_save(fig, directory / f"{stem}_silo.png"))
            fig, ax = plt.subplots(figsize=(6, 4))
            draw_budget(ax, analysis)
            written.append(_save(fig, directory / f"{stem}_budget.png"))
            fig, ax = plt.subplots(figsize=(6, 6))
            draw_last_frame(ax, run, t_to)
            written.append(_save(fig, directory / f"{stem}_frame.png"))
            if analysis.clogging is not None:
                fig, axes = plt.subplots(1, 2, figsize=(11, 4))
                draw_avalanches(axes[0], analysis.clogging)
                draw_exits(axes[1], analysis.clogging)
                written.append(_save(fig, directory / f"{stem}_avalanches.png"))
            if analysis.shear is not None:
                fig, axes = plt.subplots(1, 2, figsize=(11, 4))
                draw_shear_stress(axes[0], analysis.shear)
                draw_shear_profile(axes[1], analysis.shear)
                written.append(_save(fig, directory / f"{stem}_shear.png"))
            if analysis.drum is not None:
                from granmd.analysis.drum_plots import draw_drum_angle, draw_drum_profile

                fig, axes = plt.subplots(1, 2, figsize=(11, 4))
                draw_drum_angle(axes[0], analysis.drum)
                draw_drum_profile(axes[1], analysis.drum)
                written.append(_save(fig, directory / f"{stem}_drum.png"))
    if beverloo_result is not None and beverloo_result.aperture.size:
        fig, ax = plt.subplots(figsize=(6, 4))
        mixtures = [a.polydisperse for a in analyses]
        unit = ("grain diameters" if not any(mixtures) else "⟨d⟩" if all(mixtures)
                else "grain diameters (⟨d⟩ of a mixture)")
        draw_beverloo(ax, beverloo_result, unit)
        written.append(_save(fig, directory / "beverloo.png"))
    if rheology_fit is not None and rheology_fit.inertial.size:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4))
        draw_rheology(axes, rheology_fit)
        written.append(_save(fig, directory / "rheology.png"))
    return written
