"""The shapes, motions and grid of the ``[[walls]]`` (granmd/effects/geometry_walls.py): where each
wall is at time t, how fast its points move, the closest point of a wall to a grain, and the
grid of cells that lists the walls near each cell.

The walls live in a table at the tail of ``prm`` (after the named numbers, so they are saved in
checkpoints with them), one row of :data:`WCOL` floats a wall, then one float per grid cell:

- row: reference geometry at t = 0 (segment ends A₀, B₀; a circle's centre in A₀ and radius),
  the motion's numbers, μ_w; the present ends A, B (circle: centre), the present velocity field
  u(p) = U + ω ẑ × (p − P) of the wall's points; the ends at the last grid build.
- cell: the walls whose points come within ``reach`` of the cell, as the bits of a float64
  (wall k adds 2^k; exact for k < 53).

Motions (a rigid body's: the velocity field is exact at every point): ``fixed``; ``velocity`` V:
p(t) = p₀ + V t; ``rotation`` Ω about P: p(t) = P + R(Ωt)(p₀ − P); ``oscillation`` of amplitude
A, frequency f along d̂: p(t) = p₀ + A sin(2πft) d̂, u = 2πfA cos(2πft) d̂.

Grid: cells of about one diameter over the box [0, L_x] × [0, L_y] (at most 128 × 128); a wall
is listed in a cell when its distance from the cell's centre is at most ``reach`` plus half the
cell's diagonal, ``reach`` = the neighbour radius (≥ the largest diameter plus the skin). The
grid is rebuilt when a wall's points have moved more than half the skin since its last build
(checked each step, O(walls)), so a grain within its radius of a wall always finds the wall in
its own cell: a step costs O(N + walls), a rebuild O(cells near the walls). Which walls a cell
lists never changes a force (each grain sums its contacts in ascending wall order), so results
do not depend on when the grid was built.
"""

from __future__ import annotations

import math

import numpy as np

from granmd.jit import jit

SEGMENT, CIRCLE = 0, 1
FIXED, VELOCITY, ROTATION, OSCILLATION = 0, 1, 2, 3
#: Columns of a wall's row.
A0X, A0Y, B0X, B0Y, RAD, M1, M2, M3, M4, M5, MU = range(11)
AX, AY, BX, BY, UX, UY, OMEGA, PX, PY = range(11, 20)
ABX, ABY, BBX, BBY = range(20, 24)
WCOL = 24
MAX_CELLS_PER_SIDE = 128


def grid_shape(scene) -> tuple[int, int]:
    """Cells of the walls' grid along x and y: about one diameter each, at most 128."""
    rc = scene.cutoff
    return tuple(int(min(MAX_CELLS_PER_SIDE, max(1, math.floor(side / rc))))
                 for side in (scene.system.lx, scene.system.ly))


def kinds(walls) -> tuple[int, ...]:
    return tuple(SEGMENT if w.kind == "segment" else CIRCLE for w in walls)


def motions(walls) -> tuple[int, ...]:
    codes = {"fixed": FIXED, "velocity": VELOCITY, "rotation": ROTATION,
             "oscillation": OSCILLATION}
    return tuple(codes[w.motion] for w in walls)


def wall_table(walls, cells: int) -> np.ndarray:
    """The tail of ``prm``: each wall's row (reference geometry, motion, μ_w), then the cells."""
    out = np.zeros(len(walls) * WCOL + cells)
    for k, w in enumerate(walls):
        row = out[k * WCOL:(k + 1) * WCOL]
        if w.kind == "segment":
            row[A0X:B0Y + 1] = (*w.start, *w.to)
        else:
            row[A0X:A0Y + 1] = w.center
            row[B0X:B0Y + 1] = w.center
            row[RAD] = w.radius
        if w.motion == "velocity":
            row[M1:M2 + 1] = w.velocity
        elif w.motion == "rotation":
            row[M1] = w.angular_velocity
            row[M2:M3 + 1] = w.pivot_point
        elif w.motion == "oscillation":
            o = w.oscillate
            norm = math.hypot(*o.direction)
            row[M1:M4 + 1] = (o.amplitude, o.frequency, o.direction[0] / norm,
                              o.direction[1] / norm)
        row[MU] = w.friction
    return out


def make_closest(scene, t0: int):
    """``closest(k, x, y, prm) -> (touching candidate, qx, qy, h, nx, ny)``: the closest point q
    of wall k (its row at ``prm[t0 + k·WCOL]``) to a grain at (x, y), its distance h on the
    grain's side and the unit normal from q to the grain; h ≤ 0 or no candidate: no contact.
    Corners (granmd/effects/geometry_walls.py's docstring): a segment's end shared with another
    segment is a candidate only when the grain is in neither segment's slab, and then of the
    lower-indexed segment alone. Used by the walls' contacts and the sinks' re-feed energy."""
    from granmd.config.geometry import wall_partners

    T0 = t0
    KINDS = kinds(scene.walls) or (SEGMENT,)
    INSIDE = tuple(bool(w.inside) for w in scene.walls) or (False,)
    partners = wall_partners(scene.walls)
    PA = tuple(p[0] for p in partners) or (-1,)
    PB = tuple(p[1] for p in partners) or (-1,)

    @jit(inline="always")
    def closest(k, x, y, prm):
        """(touching candidate, qx, qy, h, nx, ny) of the grain at (x, y) and wall k (see the
        factory's docstring)."""
        r = T0 + k * WCOL
        if KINDS[k] == CIRCLE:
            dx = x - prm[r + AX]
            dy = y - prm[r + AY]
            d = math.hypot(dx, dy)
            if d == 0.0:
                return False, 0.0, 0.0, 0.0, 0.0, 0.0
            rad = prm[r + RAD]
            qx = prm[r + AX] + rad * dx / d
            qy = prm[r + AY] + rad * dy / d
            if INSIDE[k]:
                return True, qx, qy, rad - d, -dx / d, -dy / d
            return True, qx, qy, d - rad, dx / d, dy / d
        t = segment_parameter(x, y, prm, r)
        partner = -1
        if t <= 0.0:
            t = 0.0
            partner = PA[k]
        elif t >= 1.0:
            t = 1.0
            partner = PB[k]
        if partner >= 0:  # a shared corner: the lower index's, when in neither slab
            if partner < k:
                return False, 0.0, 0.0, 0.0, 0.0, 0.0
            tp = segment_parameter(x, y, prm, T0 + partner * WCOL)
            if 0.0 < tp < 1.0:
                return False, 0.0, 0.0, 0.0, 0.0, 0.0
        qx = prm[r + AX] + t * (prm[r + BX] - prm[r + AX])
        qy = prm[r + AY] + t * (prm[r + BY] - prm[r + AY])
        dx = x - qx
        dy = y - qy
        h = math.hypot(dx, dy)
        if h == 0.0:
            return False, 0.0, 0.0, 0.0, 0.0, 0.0
        return True, qx, qy, h, dx / h, dy / h

    return closest


@jit(inline="always")
def history_slot(i, code, hist, slots):
    """The column of grain i's wall history (its first ``slots`` columns: the contacts' codes)
    that holds the contact ``code`` (touched in this pass or not); −1: none yet."""
    for c in range(slots):
        if abs(hist[i, c]) == code:
            return c
    return -1


@jit(inline="always")
def free_slot(i, hist, slots):
    """The first free column of grain i's wall history (−1: all taken, no history kept)."""
    for e in range(slots):
        if hist[i, e] == 0.0:
            return e
    return -1


@jit(inline="always")
def moved_point(x0, y0, motion, prm, r, t):
    """Where the wall point p₀ = (x0, y0) of the wall whose row starts at r is at time t."""
    if motion == VELOCITY:
        return x0 + prm[r + M1] * t, y0 + prm[r + M2] * t
    if motion == ROTATION:
        c = math.cos(prm[r + M1] * t)
        s = math.sin(prm[r + M1] * t)
        px = prm[r + M2]
        py = prm[r + M3]
        return px + c * (x0 - px) - s * (y0 - py), py + s * (x0 - px) + c * (y0 - py)
    if motion == OSCILLATION:
        d = prm[r + M1] * math.sin(2.0 * math.pi * prm[r + M2] * t)
        return x0 + d * prm[r + M3], y0 + d * prm[r + M4]
    return x0, y0


@jit(inline="always")
def place_wall(motion, prm, r, t):
    """Set the wall's present ends and velocity field at time t; returns how far its ends are
    from where they were at the last grid build."""
    ax, ay = moved_point(prm[r + A0X], prm[r + A0Y], motion, prm, r, t)
    bx, by = moved_point(prm[r + B0X], prm[r + B0Y], motion, prm, r, t)
    prm[r + AX] = ax
    prm[r + AY] = ay
    prm[r + BX] = bx
    prm[r + BY] = by
    ux = uy = w = px = py = 0.0
    if motion == VELOCITY:
        ux = prm[r + M1]
        uy = prm[r + M2]
    elif motion == ROTATION:
        w = prm[r + M1]
        px = prm[r + M2]
        py = prm[r + M3]
    elif motion == OSCILLATION:
        om = 2.0 * math.pi * prm[r + M2]
        speed = prm[r + M1] * om * math.cos(om * t)
        ux = speed * prm[r + M3]
        uy = speed * prm[r + M4]
    prm[r + UX] = ux
    prm[r + UY] = uy
    prm[r + OMEGA] = w
    prm[r + PX] = px
    prm[r + PY] = py
    return max(math.hypot(ax - prm[r + ABX], ay - prm[r + ABY]),
               math.hypot(bx - prm[r + BBX], by - prm[r + BBY]))


@jit(inline="always")
def segment_parameter(x, y, prm, r):
    """t of the projection of (x, y) on the segment A + t(B − A) (0 ≤ t ≤ 1 on it)."""
    ax = prm[r + AX]
    ay = prm[r + AY]
    ex = prm[r + BX] - ax
    ey = prm[r + BY] - ay
    return ((x - ax) * ex + (y - ay) * ey) / (ex * ex + ey * ey)


@jit(inline="always")
def distance_to(kind, x, y, prm, r):
    """Distance from (x, y) to the wall's points (a segment, or a circle's line)."""
    if kind == CIRCLE:
        return abs(math.hypot(x - prm[r + AX], y - prm[r + AY]) - prm[r + RAD])
    t = min(max(segment_parameter(x, y, prm, r), 0.0), 1.0)
    qx = prm[r + AX] + t * (prm[r + BX] - prm[r + AX])
    qy = prm[r + AY] + t * (prm[r + BY] - prm[r + AY])
    return math.hypot(x - qx, y - qy)


@jit(inline="always")
def build_grid(kinds, nw, prm, t0, g, ncx, ncy, lx, ly, reach):
    """List each wall in the cells (from ``prm[g]`` on) whose centre is within ``reach`` plus
    half a cell diagonal of it, visiting the cells of its bounding box only; record the ends
    the grid was built with (the walls' rows from ``prm[t0]`` on)."""
    wx = lx / ncx
    wy = ly / ncy
    lim = reach + 0.5 * math.hypot(wx, wy)
    for c in range(ncx * ncy):
        prm[g + c] = 0.0
    for k in range(nw):
        r = t0 + k * WCOL
        kind = kinds[k]
        if kind == CIRCLE:
            rad = prm[r + RAD]
            x0 = prm[r + AX] - rad
            x1 = prm[r + AX] + rad
            y0 = prm[r + AY] - rad
            y1 = prm[r + AY] + rad
        else:
            x0 = min(prm[r + AX], prm[r + BX])
            x1 = max(prm[r + AX], prm[r + BX])
            y0 = min(prm[r + AY], prm[r + BY])
            y1 = max(prm[r + AY], prm[r + BY])
        i0 = max(0, int(math.floor((x0 - lim) / wx)))
        i1 = min(ncx - 1, int(math.floor((x1 + lim) / wx)))
        j0 = max(0, int(math.floor((y0 - lim) / wy)))
        j1 = min(ncy - 1, int(math.floor((y1 + lim) / wy)))
        bit = 2.0 ** k
        for j in range(j0, j1 + 1):
            for i in range(i0, i1 + 1):
                if distance_to(kind, (i + 0.5) * wx, (j + 0.5) * wy, prm, r) <= lim:
                    prm[g + j * ncx + i] += bit
        prm[r + ABX] = prm[r + AX]
        prm[r + ABY] = prm[r + AY]
        prm[r + BBX] = prm[r + BX]
        prm[r + BBY] = prm[r + BY]


@jit(inline="always")
def cell_walls(x, y, prm, g, ncx, ncy, icx, icy):
    """The bits of the walls listed in the cell of (x, y) (a point outside the box: the
    nearest cell)."""
    i = min(max(int(x * icx), 0), ncx - 1)
    j = min(max(int(y * icy), 0), ncy - 1)
    return np.int64(prm[g + j * ncx + i])
