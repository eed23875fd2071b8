"""Velocity histograms (vx, vy, speed) of a run: the stored ones, or recomputed in a time window.

The histograms in ``/granmd/histograms`` accumulate every observable sample of the whole run; the
temperature they belong to is the mean of the ``temperature`` observable. For a window
``t_from ≤ t ≤ t_to`` they are recomputed from the stored velocity frames in that window (one frame
in memory at a time) with the stored bin edges, and T is the mean over those frames of
``½⟨|v|²⟩`` (m = 1). Without stored edges the bins have the seed's width 2·initial_ke/N.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from granmd.io import layout
from granmd.io.reader import RunFile
from granmd.errors import InputFileError


@dataclass
class Histogram:
    counts: np.ndarray
    edges: np.ndarray
    underflow: int = 0
    overflow: int = 0
    samples: int = 0


@dataclass
class VelocityHistograms:
    """vx, vy and speed histograms with the temperature of the same samples."""

    histograms: dict[str, Histogram] = field(default_factory=dict)
    temperature: float = float("nan")
    source: str = "stored"
    frames: int = 0

    def __getitem__(self, name: str) -> Histogram:
        return self.histograms[name]


def _seed_edges(run: RunFile, name: str, extent: float) -> np.ndarray:
    """Bins of width 2·initial_ke/N covering ±extent (vx, vy) or [0, extent] (speed)."""
    width = 2.0 * float(run.parameter("system.initial_ke", 1.0)) / run.n_particles
    n = max(int(np.ceil(extent / width)), 1)
    if name == "speed":
        return np.arange(n + 1) * width
    return (np.arange(-n, n + 1)) * width


def stored(run: RunFile) -> VelocityHistograms:
    """The run's stored histograms and the mean of its ``temperature`` observable."""
    if not all(run.has_histogram(n) for n in layout.HISTOGRAM_NAMES):
        raise InputFileError(f"{run.path}: no velocity histograms in {layout.HISTOGRAMS}")
    out = VelocityHistograms(source="stored")
    for name in layout.HISTOGRAM_NAMES:
        counts, edges, attrs = run.histogram(name)
        out.histograms[name] = Histogram(counts, edges, int(attrs.get("underflow", 0)),
                                         int(attrs.get("overflow", 0)), int(attrs.get("samples", 0)))
    temperature = run.observable("temperature").value
    out.temperature = float(np.mean(temperature)) if len(temperature) else float("nan")
    return out


def from_frames(run: RunFile, t_from: float | None, t_to: float | None) -> VelocityHistograms:
    """vx, vy and speed histograms of the velocity frames with ``t_from ≤ t ≤ t_to``."""
    indices = run.frame_indices(t_from, t_to)
    if indices.size == 0:
        raise InputFileError(f"{run.path}: no velocity frames between t = {t_from} and t = {t_to}")
    edges = {}
    for name in layout.HISTOGRAM_NAMES:
        if run.has_histogram(name):
            edges[name] = run.histogram(name)[1]
    if len(edges) < len(layout.HISTOGRAM_NAMES):
        _, _, _, vel = run.frame(int(indices[0]))
        extent = 2.0 * float(np.abs(vel).max() or 1.0)
        edges = {n: _seed_edges(run, n, extent * (1.5 if n == "speed" else 1.0))
                 for n in layout.HISTOGRAM_NAMES}
    hists = {n: Histogram(np.zeros(len(e) - 1), e) for n, e in edges.items()}
    kinetic = 0.0
    for _, _, _, vel in run.frames(indices):
        samples = {"vx": vel[:, 0], "vy": vel[:, 1], "speed": np.hypot(vel[:, 0], vel[:, 1])}
        for name, values in samples.items():
            h = hists[name]
            h.counts += np.histogram(values, h.edges)[0]
            h.underflow += int(np.count_nonzero(values < h.edges[0]))
            h.overflow += int(np.count_nonzero(values > h.edges[-1]))
            h.samples += values.size
        kinetic += 0.5 * float(np.mean(np.sum(vel**2, axis=1)))
    return VelocityHistograms(hists, kinetic / indices.size, "frames", int(indices.size))


def velocity_histograms(run: RunFile, t_from: float | None = None,
                        t_to: float | None = None) -> VelocityHistograms:
    """Stored histograms for the whole run; recomputed from frames when a window is given."""
    if t_from is None and t_to is None and all(run.has_histogram(n) for n in layout.HISTOGRAM_NAMES):
        return stored(run)
    return from_frames(run, t_from, t_to)
