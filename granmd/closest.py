"""The closest pair of a start (plain or scaled by the pair's contact distance), by a k-d tree
with the minimum image in a periodic box."""

from __future__ import annotations

import math

import numpy as np


def closest_pair(x: np.ndarray, lx: float, ly: float, periodic: bool) -> tuple[float, int, int]:
    """(distance, i, j) of the closest pair, by a k-d tree (periodic: minimum image)."""
    from scipy.spatial import cKDTree

    pts = np.mod(x, [lx, ly]) if periodic else x
    tree = cKDTree(pts, boxsize=[lx, ly] if periodic else None)
    d, k = tree.query(pts, k=2)
    i = int(np.argmin(d[:, 1]))
    j = int(k[i, 1]) if k[i, 1] != i else int(k[i, 0])  # two grains at one point: either order
    return float(d[i, 1]), i, j


def closest_scaled_pair(x, size, rc, lx, ly, periodic) -> tuple[float, int, int]:
    """(r_ij/s_ij, i, j) of the pair closest relative to its size s_ij = (size_i + size_j)/2,
    among the pairs within the largest contact distance (the distance at base size at which its
    contact is as stiff); (∞, 0, 1) when no pair is that close. Several sizes only."""
    from scipy.spatial import cKDTree

    pts = np.mod(x, [lx, ly]) if periodic else x
    tree = cKDTree(pts, boxsize=[lx, ly] if periodic else None)
    pairs = tree.query_pairs(float(size.max()) * rc, output_type="ndarray")
    if len(pairs) == 0:
        return math.inf, 0, 1
    d = pts[pairs[:, 0]] - pts[pairs[:, 1]]
    if periodic:
        d -= np.array([lx, ly]) * np.rint(d / [lx, ly])
    scaled = np.hypot(d[:, 0], d[:, 1]) / (0.5 * (size[pairs[:, 0]] + size[pairs[:, 1]]))
    k = int(np.argmin(scaled))
    return float(scaled[k]), int(pairs[k, 0]), int(pairs[k, 1])
