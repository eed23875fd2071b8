"""The steady flow down a chute (a box periodic in x, a rough base, ``[gravity] angle`` θ):
its steady window, the coarse-grained profiles across the depth and Bagnold's fit.

Steady window: from the MSER-5 truncation of the kinetic energy series (granmd.analysis.blocking;
``--from`` instead when given); a truncation at its bound, half the series, says the flow may
still be accelerating (a note), and the kinetic energy's least-squares slope over the window,
relative to its mean per 100τ, says how fast.

Profiles (1D coarse graining, the flow homogeneous along x: I. Goldhirsch, Granular Matter 12,
239 (2010); T. Weinhart, A. R. Thornton, S. Luding, O. Bokhove, Granular Matter 14, 289 (2012)):
with the Gaussian ψ(y) = exp(−y²/2w²)/(√(2π)w), w = ⟨d⟩, on nodes Δy = w/4 apart,

    ρ(y) = Σ_i m_i ψ(y − y_i)/L_x,   p_x(y) = Σ_i m_i v_x,i ψ(y − y_i)/L_x,
    φ(y) = Σ_i π a_i² ψ(y − y_i)/L_x,   u_x(y) = ⟨p_x⟩/⟨ρ⟩

averaged over the window's frames; each node's error is the blocking error of its frame series
(u_x: the ratio's, by the delta method).

Bagnold's fit (L. E. Silbert et al., Phys. Rev. E 64, 051302 (2001)): with
z = y − y_base (y_base the rough base's line) and the inertial number I constant in the bulk,
du/dz = (I/d)√(φ g cos θ (h − z)) integrates to

    u(z) = u_s + A (h^{3/2} − (h − z)^{3/2}),   A = (2/3)(I/⟨d⟩)√(φ g cos θ),

fitted (u_s, A, h) by least squares with the nodes' errors on the dense part of the bed: z of
at least one ⟨d⟩ above the base and φ(z) at least half its largest value. Reported: h ± err, A,
u_s (the slip at the base), R², I from A, and h_φ (where φ falls to half its largest value).

Energy: the kernel's ``gravitational_energy`` m g(y cos θ − x sin θ) uses the wrapped x and
jumps by m g L_x sin θ when a grain crosses x = L_x (docs/geometry.md). The frames' image
counts n_x give the jump exactly: the potential of the unwrapped positions is the stored one
minus Σ m_i g L_x sin θ n_x,i, so the budget with the crossings booked is closed at the frames'
steps; its drift over the run is reported beside the unbooked one.
"""

from __future__ import annotations

import math

import numpy as np

from granmd.analysis.blocking import block_average, mser_start, ratio_average
from granmd.analysis.fitting import fit, r_squared
from granmd.errors import InputFileError


class ChuteFlow:
    """A chute run's steady window, profiles, Bagnold fit and booked budget."""

    def __init__(self, t_from: float | None = None, t_to: float | None = None,
                 width: float | None = None):
        self.t_from, self.t_to, self.width = t_from, t_to, width
        self.notes: list[str] = []
        self.result: dict = {}

    def compute(self, run) -> "ChuteFlow":
        scene = run.scene()
        bases = [w for w in scene.walls if w.rough_base is not None]
        if not bases or scene.gravity.angle <= 0.0:
            raise InputFileError(f"{run.path}: not a chute (no walls.rough_base or gravity.angle "
                                 f"= 0), so it has no chute flow to analyse")
        self.path = run.path
        self.theta = math.radians(scene.gravity.angle)
        self.g = scene.gravity.g
        self.lx, self.ly = run.box
        self.y_base = min(bases, key=lambda w: w.start[1]).start[1]
        self.d = run.mean_diameter
        self.w = self.width if self.width is not None else self.d
        self._window(run)
        self._profiles(run)
        self._bagnold()
        self._budget(run)
        return self

    def _window(self, run) -> None:
        ke = run.observable("kinetic_energy").window(None, self.t_to)
        if self.t_from is None:
            start, at_bound = mser_start(ke.value)
            self.t_start = float(ke.time[start])
            self.detected = True
            if at_bound:
                self.notes.append(f"chute: the steady window's start (MSER-5 on the kinetic "
                                  f"energy) is at its bound, t = {self.t_start:g}: the flow may "
                                  f"still be accelerating")
        else:
            self.t_start, self.detected = self.t_from, False
        tail = ke.window(self.t_start, self.t_to)
        self.kinetic = block_average(tail.value)
        slope = np.polyfit(tail.time, tail.value, 1)[0] if len(tail.time) > 1 else math.nan
        self.ke_growth = float(slope * 100.0 / self.kinetic.mean)  # (relative, per 100τ)
        self.frames = run.frame_indices(self.t_start, self.t_to)
        if len(self.frames) < 2:
            raise InputFileError(f"{run.path}: {len(self.frames)} frame(s) in the steady window "
                                 f"from t = {self.t_start:g}: at least 2 needed")

    def _profiles(self, run) -> None:
        h = 0.25 * self.w
        self.y = np.arange(self.y_base, self.ly, h) + 0.5 * h
        m = run.masses()
        area = math.pi * (0.5 * run.diameters()) ** 2
        norm = 1.0 / (math.sqrt(2.0 * math.pi) * self.w * self.lx)
        rho, px, phi = [], [], []
        for _, _, x, v in run.frames(self.frames):
            psi = norm * np.exp(-0.5 * ((self.y[:, None] - x[None, :, 1]) / self.w) ** 2)
            rho.append(psi @ m)
            px.append(psi @ (m * v[:, 0]))
            phi.append(psi @ area)
        rho, px, phi = np.array(rho), np.array(px), np.array(phi)
        u = [ratio_average(px[:, j], rho[:, j]) for j in range(len(self.y))]
        f = [block_average(phi[:, j]) for j in range(len(self.y))]
        self.u, self.u_err = np.array([a.mean for a in u]), np.array([a.err for a in u])
        self.phi, self.phi_err = np.array([a.mean for a in f]), np.array([a.err for a in f])

    def _bagnold(self) -> None:
        z = self.y - self.y_base
        top = np.nanmax(self.phi)
        dense = np.flatnonzero(self.phi >= 0.5 * top)
        last = dense.max()
        half = 0.5 * top
        if last + 1 < len(z):  # where φ falls through half its largest value
            f0, f1 = self.phi[last], self.phi[last + 1]
            self.h_phi = float(z[last] + (f0 - half) / (f0 - f1) * (z[last + 1] - z[last]))
        else:
            self.h_phi = float(z[last])
        keep = (z >= self.d) & (np.arange(len(z)) <= last) & (self.phi >= 0.5 * top)
        self.fit_range = (float(z[keep].min()), float(z[keep].max()))

        def model(zz, us, a, hh):
            return us + a * (max(hh, 0.0) ** 1.5 - np.clip(hh - zz, 0.0, None) ** 1.5)

        sigma = np.where(self.u_err[keep] > 0, self.u_err[keep], np.nan)
        sigma = np.where(np.isfinite(sigma), sigma, np.nanmax(sigma) if np.isfinite(
            np.nanmax(sigma)) else 1.0)
        guess = (float(self.u[keep][0]), 0.01, float(z[keep].max()))
        p, e = fit(model, z[keep], self.u[keep], p0=guess, sigma=sigma, absolute_sigma=False)
        self.bagnold = {"u_s": p[0], "u_s_err": e[0], "A": p[1], "A_err": e[1], "h": p[2],
                        "h_err": e[2], "r2": r_squared(self.u[keep], model(z[keep], *p))}
        self.model = lambda zz: model(zz, *p)
        phi_bulk = float(np.mean(self.phi[keep]))
        self.phi_bulk = phi_bulk
        self.inertial = 1.5 * p[1] * self.d / math.sqrt(phi_bulk * self.g * math.cos(self.theta))

    def _budget(self, run) -> None:
        names = ["total_energy"] + list(run.budget_signs())
        series = {k: run.observable(k) for k in names}
        step_of = {int(s): i for i, s in enumerate(series["total_energy"].step)}
        conserved, booked, times = [], [], []
        jump = np.asarray(run.masses()) * self.g * self.lx * math.sin(self.theta)
        signs = run.budget_signs()
        have_images = run.has_images
        for k in range(run.n_frames):
            step = int(run.frame_steps[k])
            if step not in step_of:
                continue
            i = step_of[step]
            c = series["total_energy"].value[i] + sum(
                signs[n] * series[n].value[i] for n in signs)
            conserved.append(c)
            booked.append(c - float(jump @ run.image(k)[:, 0]) if have_images else math.nan)
            times.append(float(run.frame_times[k]))
        conserved, booked = np.array(conserved), np.array(booked)
        moved = [np.abs(series[n].value).max() for n in names] + [float(np.abs(
            conserved - booked).max()) if have_images else 0.0]
        scale = max(max(moved), 1e-300)  # the largest energy that moved
        self.budget = {"frames": len(times), "drift_unbooked": float(conserved[-1] - conserved[0]),
                       "drift_booked": float(booked[-1] - booked[0]),
                       "largest_deviation_booked": float(np.max(np.abs(booked - booked[0]))),
                       "scale": scale,
                       "relative_deviation_booked": float(np.max(np.abs(booked - booked[0]))
                                                          / scale),
                       "crossings": int(run.image(run.n_frames - 1)[:, 0].sum())
                       if have_images else None}
        self.budget_series = (np.array(times), conserved, booked)

    def as_dict(self) -> dict:
        return {"angle": math.degrees(self.theta), "y_base": self.y_base,
                "mean_diameter": self.d, "cg_width": self.w,
                "steady_from": self.t_start, "window": "detected (MSER-5)" if self.detected
                else "given", "frames": len(self.frames),
                "kinetic_energy": self.kinetic.as_dict(),
                "kinetic_energy_growth_per_100tau": self.ke_growth,
                "depth_phi": self.h_phi, "depth_phi_diameters": self.h_phi / self.d,
                "phi_bulk": self.phi_bulk, "bagnold": self.bagnold,
                "fit_range": list(self.fit_range), "inertial_number": self.inertial,
                "surface_velocity": float(self.model(self.bagnold["h"])),
                "budget": self.budget,
                "profile": {"z": (self.y - self.y_base).tolist(), "u": self.u.tolist(),
                            "u_err": self.u_err.tolist(), "phi": self.phi.tolist(),
                            "phi_err": self.phi_err.tolist()}}


def chute_block(path, d: dict) -> str:
    """The chute's lines of ``granmd analyze`` without ``--json``."""
    b, bud = d["bagnold"], d["budget"]
    lines = [f"chute {path}: θ = {d['angle']:g}°, steady from t = {d['steady_from']:g} "
             f"({d['window']}, {d['frames']} frames)",
             f"  depth h_φ = {d['depth_phi']:.4g} σ = {d['depth_phi_diameters']:.3g} ⟨d⟩, "
             f"φ_bulk = {d['phi_bulk']:.4f}, kinetic energy {d['kinetic_energy']['mean']:.5g} ± "
             f"{d['kinetic_energy']['err']:.2g} (growing "
             f"{100 * d['kinetic_energy_growth_per_100tau']:.2g} % per 100τ)",
             f"  Bagnold u = u_s + A(h^1.5 − (h − z)^1.5): h = {b['h']:.4g} ± {b['h_err']:.2g} σ, "
             f"A = {b['A']:.4g} ± {b['A_err']:.2g}, u_s = {b['u_s']:.4g} ± {b['u_s_err']:.2g}, "
             f"R² = {b['r2']:.5f}; I = {d['inertial_number']:.4g}, u(h) = "
             f"{d['surface_velocity']:.4g} σ/τ",
             f"  budget: {bud['crossings']} net crossings of x = L_x; drift "
             f"{bud['drift_unbooked']:.4g} unbooked, {bud['drift_booked']:.4g} booked "
             f"(largest deviation {bud['relative_deviation_booked']:.2g} of the largest energy "
             f"that moved)"]
    return "\n".join(lines)


def write_chute_plot(flow: ChuteFlow, directory, stem: str):
    """u_x(z) with Bagnold's fit and φ(z), side by side: ``<stem>_chute.png``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    z = flow.y - flow.y_base
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(8.0, 4.2), sharey=True)
    ax.fill_betweenx(z, flow.u - flow.u_err, flow.u + flow.u_err, color="C0", alpha=0.3)
    ax.plot(flow.u, z, "C0", label="u_x(z), coarse-grained")
    lo, hi = flow.fit_range
    zz = np.linspace(lo, hi, 200)
    b = flow.bagnold
    ax.plot(flow.model(zz), zz, "k--", label=f"Bagnold fit: h = {b['h']:.3g} ± "
                                                f"{b['h_err']:.1g}σ, R² = {b['r2']:.4f}")
    ax.set_xlabel("u_x (σ/τ)")
    ax.set_ylabel("z = y − y_base (σ)")
    ax.legend(fontsize=8, loc="upper left")
    bx.fill_betweenx(z, flow.phi - flow.phi_err, flow.phi + flow.phi_err, color="C1", alpha=0.3)
    bx.plot(flow.phi, z, "C1")
    bx.axhline(flow.h_phi, color="grey", lw=0.8, ls=":")
    bx.set_xlabel("area fraction φ(z)")
    fig.suptitle(f"chute θ = {math.degrees(flow.theta):g}°, steady from t = {flow.t_start:g}τ")
    fig.tight_layout()
    out = directory / f"{stem}_chute.png"
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def chute_files(batch, files, width=None):
    """``granmd analyze --chute``: each file's chute flow as its ``chute`` key, its lines in
    the text and its plot with ``--plots``."""
    from pathlib import Path

    from granmd.analysis.report import finite_or_none
    from granmd.io.reader import RunFile

    for path, analysis in zip(files, batch.analyses):
        with RunFile(path) as run:
            flow = ChuteFlow(batch.t_from, batch.t_to, width).compute(run)
        d = finite_or_none(flow.as_dict())
        analysis.result["chute"] = d
        analysis.result["notes"] = analysis.result["notes"] + flow.notes
        batch.blocks.append(chute_block(path, d))
        batch.plotters.append(lambda directory, f=flow, p=path:
                              [write_chute_plot(f, directory, Path(p).stem)])
    return batch
