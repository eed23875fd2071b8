"""Room between the walls: where a fresh start may place a grain in a scene with ``[[walls]]``
(or an ``initial.region``).

A grain of radius a fits at a point p when p lies in the insertion region shrunk by a
(``initial.region`` = [x₀, y₀, x₁, y₁]; none: the whole periodic box, unshrunk) and its
*clearance* c(p) ≥ a: c(p) is the smallest, over the walls at t = 0, of the distance from p to a
segment (its closest point, ends included), R − |p − C| for a circle holding the grains inside,
|p − C| − R for one holding them outside (a segment with a rough base: its distance less the
bumps' radius R_b, as if the row were solid). So a grain starts clear of every wall (no
contact) and on the inner side of each ``inside`` circle (the drum's grains in the drum).

The start is random sequential insertion in the region (:func:`granmd.scene._insert_random`
with the clearance), and where it cannot place every grain the densest start there is: the
sites of a triangular lattice of spacing d_max (the largest diameter) that fit, N of them drawn
at random. Fewer sites than grains: the scene is refused, naming how many fit
(:func:`room_check`, called when the scene is validated).
"""

from __future__ import annotations

import math

import numpy as np

from granmd.effects import wall_shapes as ws
from granmd.jit import jit


def region_of(scene) -> tuple[float, float, float, float]:
    """(x₀, y₀, x₁, y₁) of the insertion region: ``initial.region``, or the box."""
    r = scene.initial.region
    return tuple(r) if r else (0.0, 0.0, scene.system.lx, scene.system.ly)


def wall_geometry(scene) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(kinds, sides, table): each wall's kind, +1 for grains inside a circle (−1 outside, 0 a
    segment) and its row of :mod:`granmd.effects.wall_shapes` placed at t = 0."""
    walls = scene.walls
    kinds = np.array(ws.kinds(walls), dtype=np.int64)
    motions = np.array(ws.motions(walls), dtype=np.int64)
    sides = np.array([0 if w.kind == "segment" else (1 if w.inside else -1) for w in walls],
                     dtype=np.int64)
    table = ws.wall_table(walls, 0)
    for k, w in enumerate(walls):  # a rough base: the segment thickened by its bumps' radius
        if w.rough_base is not None:
            table[k * ws.WCOL + ws.RAD] = 0.5 * w.rough_base.diameter * scene.cutoff
    _place_at_start(motions, table)
    return kinds, sides, table


@jit
def _place_at_start(motions, table):
    for k in range(motions.shape[0]):
        ws.place_wall(motions[k], table, k * ws.WCOL, 0.0)


@jit(inline="always")
def clearance(x, y, kinds, sides, table):
    """c(p) of the module docstring (inf without walls)."""
    c = np.inf
    for k in range(kinds.shape[0]):
        r = k * ws.WCOL
        if kinds[k] == ws.CIRCLE:
            d = math.hypot(x - table[r + ws.AX], y - table[r + ws.AY])
            h = (table[r + ws.RAD] - d) if sides[k] > 0 else (d - table[r + ws.RAD])
        else:  # (less a rough base's bump radius, kept in the segment's RAD column here)
            h = ws.distance_to(kinds[k], x, y, table, r) - table[r + ws.RAD]
        c = min(c, h)
    return c


@jit
def _clearances(points, kinds, sides, table):
    out = np.empty(points.shape[0])
    for i in range(points.shape[0]):
        out[i] = clearance(points[i, 0], points[i, 1], kinds, sides, table)
    return out


def lattice_sites(scene, d: float) -> np.ndarray:
    """The sites of a triangular lattice of spacing d in the region (each at least d/2 inside
    it, so the sites are d apart also across a periodic box's edges) where a grain of diameter
    d fits between the walls."""
    x0, y0, x1, y1 = region_of(scene)
    h = 0.5 * math.sqrt(3.0) * d
    rows = int(math.floor((y1 - y0 - d) / h)) + 1 if y1 - y0 >= d else 0
    sites = []
    for j in range(rows):
        shift = 0.5 * d * (j % 2)
        count = int(math.floor((x1 - x0 - d - shift) / d)) + 1 if x1 - x0 - d >= shift else 0
        xs = x0 + 0.5 * d + shift + d * np.arange(count)
        sites.append(np.stack([xs, np.full(count, y0 + 0.5 * d + j * h)], axis=1))
    sites = np.concatenate(sites) if sites else np.empty((0, 2))
    if scene.walls and len(sites):
        kinds, sides, table = wall_geometry(scene)
        sites = sites[_clearances(sites, kinds, sides, table) >= 0.5 * d]
    return sites


def room_check(scene, d_max: float, where: str) -> None:
    """Refuse a fresh start whose grains do not fit between the walls (one line: how many
    fit on the densest lattice)."""
    from granmd.errors import ConfigError

    n = scene.system.n_particles
    room = len(lattice_sites(scene, d_max))
    if room < n:
        inside = (f"initial.region = {list(scene.initial.region)}" if scene.initial.region
                  else f"the {scene.system.lx:g} × {scene.system.ly:g} box")
        raise ConfigError(
            f"{where}: no room for {n} grains between the walls: {room} of diameter "
            f"{d_max:.4g} fit in {inside} (the densest lattice clear of every wall); lower "
            f"system.n_particles or widen the room")


def file_start_check(scene, x: np.ndarray, where: str) -> None:
    """Refuse a start read from a file with a grain on the wrong side of a circle wall (its
    centre outside a circle holding the grains inside, or inside one holding them outside):
    the contact law would push it further out."""
    from granmd.errors import InputFileError

    kinds, sides, table = wall_geometry(scene)
    for k in np.flatnonzero(kinds == ws.CIRCLE):
        one = (kinds[k:k + 1], sides[k:k + 1], table[k * ws.WCOL:(k + 1) * ws.WCOL])
        bad = np.flatnonzero(_clearances(x, *one) < 0.0)
        if len(bad):
            i = int(bad[0])
            side = "outside" if sides[k] > 0 else "inside"
            raise InputFileError(
                f"{where}: grain {i} at ({x[i, 0]:.6g}, {x[i, 1]:.6g}) is {side} walls[{k}] "
                f"(a circle holding its grains {'inside' if sides[k] > 0 else 'outside'}); "
                f"{len(bad)} grain(s) are on the wrong side")


def lattice_between_walls(scene, d_max: float, n: int, state) -> np.ndarray:
    """N of :func:`lattice_sites` drawn at random (Fisher–Yates on the run's generator)."""
    from granmd import rng as _rng

    sites = lattice_sites(scene, d_max)
    idx = np.arange(len(sites))
    for k in range(len(idx) - 1, 0, -1):
        j = _rng.below(state, k + 1)
        idx[k], idx[j] = idx[j], idx[k]
    return sites[np.sort(idx[:n])].copy()


__all__ = ["clearance", "file_start_check", "lattice_between_walls", "lattice_sites", "region_of", "room_check",
           "wall_geometry"]
