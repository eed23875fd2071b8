"""Random sequential insertion of a fresh start, in the box or around the ``[[walls]]``
(:mod:`granmd.wall_room`)."""

from __future__ import annotations

import numpy as np
from numba import njit

from granmd import rng as _rng
from granmd.engine.neighbors import grid_shape
from granmd.jit import locked_cache
from granmd.wall_room import clearance

#: Insertion attempts per grain before falling back to the lattice.
RSA_ATTEMPTS_PER_GRAIN = 200


@locked_cache
@njit(cache=True)
def _insert_random(n, size, lx, ly, walls, rc, periodic, attempts, state, ncx, ncy,
                   region, kinds, sides, table):
    """Random sequential insertion of grains of diameters size·r_c, in index order, on an
    ncx × ncy cell grid of side ≥ the largest diameter (each cell's grains a linked list:
    ``head`` per cell, ``after`` per grain); no pair closer than its contact distance
    (d_i + d_j)/2, centres drawn in ``region`` (x₀, y₀, x₁, y₁), with ``walls`` no centre within
    its radius of the region's edges, and none whose clearance from the ``[[walls]]``
    (:func:`granmd.wall_room.clearance`; ``kinds`` empty: none) is below its radius. Returns
    (x, placed)."""
    x = np.empty((n, 2))
    wx = lx / ncx
    wy = ly / ncy
    head = -np.ones(ncx * ncy, np.int64)
    after = np.empty(n, np.int64)
    placed = 0
    tries = 0
    while placed < n and tries < attempts:
        tries += 1
        si = size[placed]
        margin = 0.5 * rc * si if walls else 0.0
        px = region[0] + margin + ((region[2] - region[0]) - 2.0 * margin) * _rng.uniform(state)
        py = region[1] + margin + ((region[3] - region[1]) - 2.0 * margin) * _rng.uniform(state)
        if kinds.shape[0] > 0 and clearance(px, py, kinds, sides, table) < 0.5 * rc * si:
            continue
        cx = min(int(px / wx), ncx - 1)
        cy = min(int(py / wy), ncy - 1)
        ok = True
        for oy in range(-1, 2):
            ky = cy + oy
            if periodic:
                ky %= ncy
            elif ky < 0 or ky >= ncy:
                continue
            for ox in range(-1, 2):
                kx = cx + ox
                if periodic:
                    kx %= ncx
                elif kx < 0 or kx >= ncx:
                    continue
                j = head[ky * ncx + kx]
                while j >= 0:
                    dx = px - x[j, 0]
                    dy = py - x[j, 1]
                    if periodic:
                        dx -= lx * np.rint(dx / lx)
                        dy -= ly * np.rint(dy / ly)
                    contact = 0.5 * (si + size[j]) * rc
                    if dx * dx + dy * dy < contact * contact:
                        ok = False
                        break
                    j = after[j]
                if not ok:
                    break
            if not ok:
                break
        if ok:
            x[placed, 0] = px
            x[placed, 1] = py
            c = cy * ncx + cx
            after[placed] = head[c]
            head[c] = placed
            placed += 1
    return x, placed


#: No [[walls]] for :func:`_insert_random` (kinds, sides, table).
_NO_WALLS = (np.empty(0, np.int64), np.empty(0, np.int64), np.empty(0))


def _between_walls(scene, state, size, d_max) -> tuple[np.ndarray, str, str]:
    """A fresh start around the ``[[walls]]`` and in ``initial.region``
    (:mod:`granmd.wall_room`): random insertion, else the densest lattice that fits."""
    from granmd import wall_room

    s = scene.system
    n = s.n_particles
    region = wall_room.region_of(scene)
    geometry = wall_room.wall_geometry(scene) if scene.walls else _NO_WALLS
    ncx, ncy = grid_shape(s.lx, s.ly, d_max, n)
    x, placed = _insert_random(n, size, s.lx, s.ly, bool(scene.initial.region), scene.cutoff,
                               True, RSA_ATTEMPTS_PER_GRAIN * n, state, ncx, ncy,
                               np.array(region, dtype=np.float64), *geometry)
    if placed == n:
        return x, "random", ""
    wall_room.room_check(scene, d_max, "initial state")
    x = wall_room.lattice_between_walls(scene, d_max, n, state)
    return x, "lattice", (f"random insertion placed {placed} of {n} grains between the walls; "
                          f"using the densest lattice that fits")
