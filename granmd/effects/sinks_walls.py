"""The ``[[walls]]`` as the re-feed of the sinks sees them (granmd/effects/sinks.py): the wall
potential of a grain where it entered the sink, and whether a spot of a source is within a
grain's radius of a wall.

The wall potential is that of granmd/effects/geometry_walls.py: half the energy of the mirror
pair (separation 2h, R_eff = a/2, m_eff = m/2) for each wall whose closest point q is at
h < a, with the same closest points and corners (a shared end is a contact only when the grain
is in neither segment's slab, and then of the lower-indexed segment alone). Every wall is
checked (no grid: a re-feed is rare), at its present place (the table at the tail of ``prm``).
"""

from __future__ import annotations

import math

from granmd.effects import wall_shapes as ws
from granmd.jit import jit


def make_wall_energy(s, scene, pair_energy):
    """(wall_energy(x, y, a, size, m, prm) -> U, wall_near(x, y, a, prm) -> bool)."""
    from granmd.config.geometry import wall_partners

    NW, T0 = len(scene.walls), len(s.prm)
    KINDS = ws.kinds(scene.walls) or (0,)
    INSIDE = tuple(bool(w.inside) for w in scene.walls) or (False,)
    partners = wall_partners(scene.walls)
    PA = tuple(p[0] for p in partners) or (-1,)
    PB = tuple(p[1] for p in partners) or (-1,)

    @jit(inline="always")
    def distance(k, x, y, prm):
        """(h, n_x, n_y) of the grain at (x, y) from wall k's contact point (h ≤ 0: none)."""
        r = T0 + k * ws.WCOL
        if KINDS[k] == ws.CIRCLE:
            dx = x - prm[r + ws.AX]
            dy = y - prm[r + ws.AY]
            d = math.hypot(dx, dy)
            if d == 0.0:
                return 0.0, 0.0, 0.0
            if INSIDE[k]:
                return prm[r + ws.RAD] - d, -dx / d, -dy / d
            return d - prm[r + ws.RAD], dx / d, dy / d
        t = ws.segment_parameter(x, y, prm, r)
        partner = -1
        if t <= 0.0:
            t = 0.0
            partner = PA[k]
        elif t >= 1.0:
            t = 1.0
            partner = PB[k]
        if partner >= 0:
            if partner < k:
                return 0.0, 0.0, 0.0
            tp = ws.segment_parameter(x, y, prm, T0 + partner * ws.WCOL)
            if 0.0 < tp < 1.0:
                return 0.0, 0.0, 0.0
        dx = x - (prm[r + ws.AX] + t * (prm[r + ws.BX] - prm[r + ws.AX]))
        dy = y - (prm[r + ws.AY] + t * (prm[r + ws.BY] - prm[r + ws.AY]))
        h = math.hypot(dx, dy)
        if h == 0.0:
            return 0.0, 0.0, 0.0
        return h, dx / h, dy / h

    @jit(inline="always")
    def wall_energy(x, y, a, size, m, prm):
        u = 0.0
        for k in range(NW):
            h, nx, ny = distance(k, x, y, prm)
            if 0.0 < h < a:
                u += 0.5 * pair_energy(2.0 * h * nx, 2.0 * h * ny, 4.0 * h * h, size, 0.5 * a,
                                       0.5 * m, prm)
        return u

    @jit(inline="always")
    def wall_near(x, y, a, prm):
        for k in range(NW):
            if ws.distance_to(KINDS[k], x, y, prm, T0 + k * ws.WCOL) < a:
                return True
        return False

    return wall_energy, wall_near
