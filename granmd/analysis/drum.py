"""The rotating drum (a scene whose [[walls]] hold a circle with the grains inside and an
``angular_velocity``; configs/drum.toml): the dynamic angle of repose from a fit of the free
surface, and the thickness of the flowing layer, over the steady window (GDR MiDi, "On dense
granular flows", Eur. Phys. J. E 14, 341 (2004), §6 "Rotating drums"; J. Rajchenbach, Phys. Rev.
Lett. 65, 2221 (1990)).

The drum of radius R turns at Ω about its centre C under gravity g; its Froude number is
Fr = Ω²R/g (GDR MiDi's rolling regime: Fr ≲ 10⁻²).

Free surface, per frame: the grains' area fraction coarse-grained with a Gaussian of width w =
⟨d⟩ (Goldhirsch, Granular Matter 12, 239 (2010): φ(r) = Σ_i (πd_i²/4) G_w(r − r_i), computed on a
grid of spacing w/2 by depositing each grain's area in its cell and smoothing), then in each
column of the central part |x − C_x| ≤ 0.6R the highest point where φ crosses half the bed's
area fraction φ_b (the median of φ over the cells where φ > 0.5), interpolated linearly between
cells. A straight line y = a + bx is fitted to these points (least squares); the angle is
θ = atan(b) (signed with the sense of rotation: positive for a surface rising the way the
drum's bottom moves). The steady window starts where MSER-5 truncates the series θ(t)
(granmd.analysis.blocking); θ is its mean, with the blocking error (Flyvbjerg & Petersen 1989).

Flowing layer: along the line through C perpendicular to the fitted surface, in a strip of half
width ⟨d⟩, each grain's velocity along the surface u = v·ŝ (ŝ up the slope) against its height
η = (r − C)·n̂ above C (n̂ the surface's upward normal), averaged in bins of ⟨d⟩/2 over the
window's frames. A rigid rotation would have u = −Ωη (up the slope below C); the flowing layer
flows down the slope (u < 0). Its base is where u changes sign below the surface (GDR MiDi: the
depth at which the velocity vanishes), found scanning down from the surface and interpolated
between bins; the thickness is h = η_s − η₀, η_s the surface's height above C. Its error: the
spread of h over 8 consecutive blocks of the window's frames, std/√8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from granmd.analysis.blocking import block_average, mser_start
from granmd.errors import InputFileError

#: Columns of the surface fit: within this fraction of R of the centre.
CENTRAL = 0.6
#: Blocks of the window for the error of the flowing layer's thickness.
BLOCKS = 8


def rotating_circle(scene):
    """The first wall of ``scene`` that is a circle with the grains inside and a rotation about
    its own centre (None when there is none)."""
    for w in scene.walls:
        if (w.kind == "circle" and w.inside and w.angular_velocity
                and math.dist(w.pivot_point, w.center) <= 1e-9 * w.radius):
            return w
    return None


def is_drum(run) -> bool:
    """Whether the run's scene is a rotating drum (a scene with walls and gravity)."""
    if not run.parameter("gravity.g", 0.0):
        return False
    try:
        return rotating_circle(run.scene()) is not None
    except InputFileError:
        return False


def surface_fit(x, d, center, radius, width):
    """(b, a, b's standard error, the points) of the line y = a + bx fitted to the free surface
    of one frame (module docstring); None when fewer than 5 columns have a surface."""
    cx, cy = center
    h = 0.5 * width
    n = int(math.ceil(2.0 * radius / h)) + 1
    edges_x = cx - radius + h * np.arange(n + 1)
    edges_y = cy - radius + h * np.arange(n + 1)
    area, _, _ = np.histogram2d(x[:, 0], x[:, 1], bins=(edges_x, edges_y),
                                weights=0.25 * math.pi * d * d)
    from scipy.ndimage import gaussian_filter

    phi = gaussian_filter(area / (h * h), sigma=width / h, mode="constant")
    bed = phi[phi > 0.5]
    if bed.size == 0:
        return None
    level = 0.5 * float(np.median(bed))
    xc = 0.5 * (edges_x[:-1] + edges_x[1:])
    yc = 0.5 * (edges_y[:-1] + edges_y[1:])
    px, py = [], []
    for i in np.nonzero(np.abs(xc - cx) <= CENTRAL * radius)[0]:
        above = np.nonzero(phi[i] >= level)[0]
        if above.size == 0 or above[-1] + 1 >= n:
            continue
        j = above[-1]  # the highest cell at the level, and the one over it below the level
        f0, f1 = phi[i, j], phi[i, j + 1]
        px.append(xc[i])
        py.append(yc[j] + h * (f0 - level) / (f0 - f1))
    if len(px) < 5:
        return None
    (b, a), cov = np.polyfit(px, py, 1, cov=True)
    return float(b), float(a), float(math.sqrt(cov[0, 0])), (np.array(px), np.array(py))


def layer_base(eta, u, eta_s):
    """η₀: the highest height below η_s where u goes from < 0 (above) to ≥ 0 (below), linear
    between the bins (NaN when it does not)."""
    order = np.argsort(eta)[::-1]
    eta, u = eta[order], u[order]
    below = eta < eta_s
    eta, u = eta[below], u[below]
    for k in range(len(eta) - 1):
        if u[k] < 0.0 <= u[k + 1]:
            return float(eta[k] + (eta[k + 1] - eta[k]) * u[k] / (u[k] - u[k + 1]))
    return math.nan


@dataclass
class DrumFlow:
    """The dynamic angle of repose and the flowing layer of a rotating-drum run."""

    t_from: float | None = None
    t_to: float | None = None
    notes: list = field(default_factory=list)

    def compute(self, run) -> "DrumFlow":
        scene = run.scene()
        drum = rotating_circle(scene)
        if drum is None:
            raise InputFileError(f"{run.path}: not a rotating drum (no circle wall turning about "
                                 f"its centre with the grains inside)")
        self.omega, self.radius, self.g = (float(drum.angular_velocity), float(drum.radius),
                                           float(scene.gravity.g))
        self.center = np.array(drum.center, float)
        self.froude = self.omega**2 * self.radius / self.g if self.g > 0 else math.nan
        d = run.diameters()
        self.width = float(np.mean(d))
        sense = math.copysign(1.0, self.omega)
        times, fits, frames = [], [], []
        for t, _, x, v in run.frames(run.frame_indices(self.t_from, self.t_to)):
            fit = surface_fit(x, d, self.center, self.radius, self.width)
            if fit is not None:
                times.append(t)
                fits.append(fit)
                frames.append((x, v))
        if len(fits) < 2 * BLOCKS:
            raise InputFileError(f"{run.path}: {len(fits)} frames with a free surface in the "
                                 f"window: too few for the drum's analysis (≥ {2 * BLOCKS})")
        self.times = np.array(times)
        self.angles = np.degrees(np.arctan(sense * np.array([f[0] for f in fits])))
        first = 0
        if self.t_from is None:
            first, bound = mser_start(self.angles)
            if bound:
                self.notes.append("drum: MSER-5 truncates θ(t) at half the run: the surface "
                                  "may not be steady yet")
            if len(fits) - first < 2 * BLOCKS:
                first = len(fits) - 2 * BLOCKS
        self.first = first
        self.window = (float(self.times[first]), float(self.times[-1]))
        steady = slice(first, None)
        self.angle = block_average(self.angles[steady])
        self.fit_error = float(np.degrees(np.mean([f[2] for f in fits[first:]])))
        self._profile(fits[first:], frames[first:], sense)
        return self

    def _profile(self, fits, frames, sense):
        """The velocity profile u(η) across the surface and the flowing layer's base."""
        w = self.width
        cx, cy = self.center
        bins = np.arange(-self.radius, self.radius + 0.5 * w, 0.5 * w)
        sums = np.zeros((BLOCKS, bins.size - 1))
        counts = np.zeros_like(sums)
        heights = []
        for k, ((b, a, _, _), (x, v)) in enumerate(zip(fits, frames)):
            th = math.atan(b)
            s = np.array([math.cos(th), math.sin(th)]) * sense  # up the slope
            n = np.array([-math.sin(th), math.cos(th)])
            heights.append((a + b * cx - cy) * math.cos(th))
            r = x - self.center
            strip = np.abs(r @ s) < w
            eta = r[strip] @ n
            u = v[strip] @ s
            block = min(BLOCKS - 1, k * BLOCKS // len(fits))
            idx = np.digitize(eta, bins) - 1
            ok = (idx >= 0) & (idx < bins.size - 1)
            np.add.at(sums[block], idx[ok], u[ok])
            np.add.at(counts[block], idx[ok], 1.0)
        self.surface_height = float(np.mean(heights))
        mid = 0.5 * (bins[:-1] + bins[1:])
        total = counts.sum(axis=0)
        seen = total >= 5
        self.eta = mid[seen]
        self.velocity = sums.sum(axis=0)[seen] / total[seen]
        self.rigid = -abs(self.omega) * self.eta
        base = layer_base(self.eta, self.velocity, self.surface_height)
        self.thickness = self.surface_height - base
        per_block = []
        for bk in range(BLOCKS):
            ok = counts[bk] >= 3
            per_block.append(self.surface_height - layer_base(mid[ok], sums[bk][ok]
                                                              / counts[bk][ok],
                                                              self.surface_height))
        per_block = np.array(per_block)
        good = per_block[np.isfinite(per_block)]
        self.thickness_err = (float(np.std(good, ddof=1) / math.sqrt(good.size))
                              if good.size >= 3 else math.nan)
        if good.size < BLOCKS:
            self.notes.append(f"drum: the flowing layer's base found in {good.size} of "
                              f"{BLOCKS} blocks")
        top = self.velocity[self.eta < self.surface_height]
        self.surface_speed = float(-top[-1]) if top.size else math.nan

    def as_dict(self) -> dict:
        return {"omega": self.omega, "radius": self.radius, "g": self.g, "froude": self.froude,
                "t_from": self.window[0], "t_to": self.window[1],
                "frames": int(self.angles.size - self.first),
                "angle": self.angle.mean, "angle_err": self.angle.err,
                "angle_converged": self.angle.converged, "angle_fit_err": self.fit_error,
                "surface_height": self.surface_height, "thickness": self.thickness,
                "thickness_err": self.thickness_err, "surface_speed": self.surface_speed,
                "thickness_over_d": self.thickness / self.width, "mean_diameter": self.width,
                "profile": {"eta": self.eta.tolist(), "velocity": self.velocity.tolist()}}


def drum_rows(h: dict) -> list[str]:
    """The ``drum`` section of one file, for ``granmd analyze``'s table."""
    from granmd.analysis.table import _num, _rows

    lines = [f"drum (Ω = {_num(h['omega'])}, R = {_num(h['radius'])}, Fr = Ω²R/g = "
             f"{_num(h['froude'], fmt='.3g')}; steady window t = {_num(h['t_from'])} … "
             f"{_num(h['t_to'])}, {h['frames']} frames)"]
    return lines + _rows([
        ("dynamic angle of repose θ (°)", _num(h["angle"], h["angle_err"], ".4g")),
        ("the line fit's error of θ (°, per frame)", _num(h["angle_fit_err"], fmt=".2g")),
        ("flowing layer h (σ)", _num(h["thickness"], h["thickness_err"], ".4g")),
        ("h / ⟨d⟩", _num(h["thickness_over_d"], fmt=".3g")),
        ("surface speed down the slope (σ/τ)", _num(h["surface_speed"], fmt=".3g")),
        ("surface above the centre (σ)", _num(h["surface_height"], fmt=".3g"))])
