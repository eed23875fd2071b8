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

from granmd.effects import wall_shapes as ws
from granmd.jit import jit


def make_wall_energy(s, scene, pair_energy):
    """(wall_energy(x, y, a, size, m, prm) -> U, wall_near(x, y, a, prm) -> bool)."""
    NW, T0 = len(scene.walls), len(s.prm)
    KINDS = ws.kinds(scene.walls) or (0,)
    closest = ws.make_closest(scene, T0)

    @jit(inline="always")
    def distance(k, x, y, prm):
        """(h, n_x, n_y) of the grain at (x, y) from wall k's contact point (h ≤ 0: none)."""
        ok, _, _, h, nx, ny = closest(k, x, y, prm)
        if not ok:
            return 0.0, 0.0, 0.0
        return h, nx, ny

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
