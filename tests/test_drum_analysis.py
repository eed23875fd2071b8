"""The drum's analysis (granmd/analysis/drum.py) on frames of known answers: grains filling a
circle below a line at angle θ, moving with a velocity along the line that changes sign at a
known depth; the fitted angle, the steady window, the base of the flowing layer and its errors."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from granmd.analysis.drum import DrumFlow, layer_base, surface_fit

D = 1.347
CENTER = np.array([36.0, 36.0])
RADIUS = 34.0


def bed(theta_deg, offset, rng):
    """A triangular lattice of spacing D (jittered by 0.05D) inside the circle (a grain's
    radius from its wall) below the line through CENTER + offset·n̂ at angle θ."""
    th = math.radians(theta_deg)
    j, i = np.mgrid[0:80, 0:80]
    x = CENTER[0] - RADIUS + D * (i + 0.5 * (j % 2))
    y = CENTER[1] - RADIUS + D * math.sqrt(3) / 2 * j
    p = np.column_stack([x.ravel(), y.ravel()]) + rng.normal(0.0, 0.05 * D, (x.size, 2))
    n = np.array([-math.sin(th), math.cos(th)])
    keep = (np.hypot(*(p - CENTER).T) < RADIUS - D / 2) & ((p - CENTER) @ n < offset)
    return p[keep]


def test_the_surface_fit_finds_the_angle_of_a_lattice_bed():
    """Beds at 10°, 25° and 35°, each cut at 20 random heights: a lattice's surface is a
    staircase of its rows, which scatters one frame's fitted angle by 0.17° (measured; the fit's
    own error, 0.13°, says as much): each within 0.5° (3σ), their mean within 0.15° (3.5σ of
    the mean of 20), and the fit's error between 0.05° and 0.3°."""
    rng = np.random.default_rng(2)
    for theta in (10.0, 25.0, 35.0):
        found = []
        for _ in range(20):
            x = bed(theta, rng.uniform(-0.6, 0.6), rng)
            b, a, err, _ = surface_fit(x, np.full(len(x), D), CENTER, RADIUS, D)
            found.append(math.degrees(math.atan(b)))
            assert found[-1] == pytest.approx(theta, abs=0.5)
            assert 0.05 < math.degrees(err) < 0.3
        assert np.mean(found) == pytest.approx(theta, abs=0.15)


def test_layer_base_is_the_sign_change_below_the_surface():
    eta = np.linspace(-30.0, 2.0, 65)
    u = 0.3 * (-9.3 - eta)  # positive (up the slope) below −9.3, negative above
    assert layer_base(eta, u, 0.0) == pytest.approx(-9.3, abs=1e-12)
    assert math.isnan(layer_base(eta, np.abs(u) + 0.1, 0.0))  # no sign change: none


class FakeRun:
    """What DrumFlow reads of a run: the scene's drum, the diameters and the frames."""

    def __init__(self, frames, omega):
        drum = SimpleNamespace(kind="circle", inside=True, angular_velocity=omega,
                               center=tuple(CENTER), radius=RADIUS,
                               pivot_point=tuple(CENTER))
        self._scene = SimpleNamespace(walls=(drum,), gravity=SimpleNamespace(g=1.0))
        self._frames = frames
        self.path = "fake.h5"

    def scene(self):
        return self._scene

    def diameters(self):
        return np.full(len(self._frames[0][1]), D)

    def frame_indices(self, t_from, t_to):
        return np.array([k for k, (t, _, _) in enumerate(self._frames)
                         if (t_from is None or t >= t_from) and (t_to is None or t <= t_to)])

    def frames(self, indices):
        for k in indices:
            t, x, v = self._frames[k]
            yield t, k, x, v


def test_the_drum_flow_of_frames_with_a_known_layer():
    """40 frames: the surface rises from 0° to 24° over the first 10 (the transient), then
    stays at 24° ± 1° (noise); every grain moves along the surface at u = 0.2(η₀ − η), η its
    height above the centre and η₀ = −8.5σ, plus noise. MSER-5 cuts the transient; θ = 24° to
    its error's 3σ and 0.5°; the layer's base at η₀ to 0.1σ (u is linear: the interpolation is
    exact but for the bins' spread), h = surface − base; its block error is finite and small."""
    rng = np.random.default_rng(5)
    frames = []
    for k in range(40):
        theta = 24.0 * min(1.0, k / 10.0) + (rng.normal(0.0, 1.0) if k >= 10 else 0.0)
        x = bed(theta, 0.0, rng)
        x = x[rng.permutation(len(x))[:1000]]  # (as many grains in every frame)
        th = math.radians(theta)
        s = np.array([math.cos(th), math.sin(th)])
        n = np.array([-math.sin(th), math.cos(th)])
        eta = (x - CENTER) @ n
        v = np.outer(0.2 * (-8.5 - eta), s) + rng.normal(0.0, 0.02, x.shape)
        frames.append((5.0 * k, x, v))
    drum = DrumFlow().compute(FakeRun(frames, 0.02))
    assert drum.window[0] >= 45.0  # (the transient's frames, t < 50, are left out)
    assert drum.angle.mean == pytest.approx(24.0, abs=max(0.5, 3 * drum.angle.err))
    base = drum.surface_height - drum.thickness
    assert base == pytest.approx(-8.5, abs=0.1)
    assert 0.0 < drum.thickness_err < 0.3
    assert drum.froude == pytest.approx(0.02**2 * RADIUS)
