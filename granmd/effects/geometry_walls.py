"""Walls of any 2D shape (``[[walls]]``): segments and circles, fixed or moving, each with its own
friction μ_w, touched by a grain within its radius through the scene's contact law.

Contact (as the frictional silo walls, granmd/effects/wall_friction.py): a grain of radius a whose
centre is at distance h < a from its closest point q of a wall, n̂ the unit vector from q to the
centre, feels the pair term of the contact law (WCA, Hooke, Hertz) with its mirror image through
the wall — separation 2h, relative normal velocity 2(v − u)·n̂, R_eff = a/2, m_eff = m/2 —, u the
velocity of the wall's point q (a moving wall drags its dashpot and friction along); the wall's
potential is half the mirror pair's energy. The contact point slips with
v_t = (v − u)·t̂ − aω (t̂ = ẑ × n̂) and the tangential force −k_t ξ − γ_t v_t, capped at μ_w·F_n,
acts there (force F_t t̂, torque −h·F_t; LAMMPS ``pair granular`` ``linear_history``: k_t and γ_t
those of granmd/effects/friction.py, also when the grains have no friction between them). LAMMPS
``fix wall/gran`` takes the wall as a body of infinite radius and mass (δ = a − h, R_eff = a,
m_eff = m); the mirror's contact is twice as stiff for Hooke (F = k_n·2δ) — granmd keeps the
mirror so that a grain meets a wall with the restitution of an equal pair (docs/geometry.md;
the mapping k_L = 2k_n, γ_L = 2γ and a cross-check: docs/geometry_lammps.md).

Closest points and corners: a segment's closest point to a grain is inside it (the grain in the
segment's slab) or one of its ends, a point contact. Where two segments share an end (a corner of
a polyline; at most two may), the shared end is a contact only when the grain is in neither
segment's slab, and then of the segment with the lower index alone: a grain at a convex corner
has one contact (with the corner, or with the face whose slab it is in), a grain in a concave
corner touches both faces (two contacts, as a disk in the corner of a box does). A circle's
closest point is along the line from its centre (grains ``inside`` or outside).

History: per grain, up to four wall contacts at once, each kept as (wall index + 1, ξ) in
``wxi``; created at 0 at contact, dropped at separation or a re-feed, sorted and saved with the
grains. The history is the wall's, so a grain passing from a face to the corner of a lower-indexed
segment starts a new ξ there.

Energy: the engine books the dissipative and tangential forces' work in the lab frame. Against a
moving wall the power u·F flows from the wall, so the walls book ``wall_work`` = ∫ Σ u·F dt
(F = conservative + dissipative + tangential force on the grains) and move u·F_d and u·F_t of it
into ``dissipated_work`` and ``friction_work``, which then hold the work relative to the wall
(what the contacts dissipate). Each step books the trapezoid ½dt(P(n) + P(n+1)) of the two
half kicks that apply F(n) and F(n+1), so the budget total − wall_work + … closes to the
integrator's own error. Walls need rotating grains: a scene with walls integrates spins.

Cost: a grain whose cell lists no wall and that keeps no wall contact (most grains) gets zero
wall terms inline, from its cell and its four history slots alone; the others call ``near``,
compiled as a function of its own. Inlined into the engine's per-grain code, the walls' loops
kept numba from pairing up the reference counts of the arrays the engine passes: atomic
increments and decrements on every grain, 67 % of the samples perf took of a silo of [[walls]]
of 20 000 grains (33 % of the silo's; scripts/bench_walls.py's scenes). 8 increments and 8
decrements per grain stay around the engine's per-grain code (the silo's force pass has none;
an inlined contact whose helpers take numbers keeps them too: docs/geometry_drum.md).
"""

from __future__ import annotations

import numpy as np

from granmd.effects.base import Effect, Observable
from granmd.effects.friction import friction_numbers, pair_gamma_t, stick_or_slide
from granmd.effects import rough_base as rb
from granmd.effects import wall_shapes as ws
from granmd.effects.wall_rolling import PSI0, make_wall_rolling, wall_rolling, wall_rolling_mu
from granmd.jit import jit

#: Wall contacts a grain keeps a history of at once; columns of ``wxi``: their wall indices + 1,
#: their ξ, then the grain's wall power (total, dissipative, tangential) at the last force pass.
SLOTS = 4
HISTORY_WIDTH = 2 * SLOTS + 3


class GeometryWalls(Effect):
    name = "geometry_walls"
    params = ("wall_cells_x", "wall_cells_y", "wall_inv_cell_x", "wall_inv_cell_y",
              "wall_built", "wall_kt", "wall_inv_kt", "wall_gamma_t")
    accumulators = ("wall_work", "wall_power", "wall_power_d", "wall_power_t")
    observables = (Observable("wall_work", "ε", "work done by the moving walls on the grains",
                              "accumulator", budget_sign=-1.0),)
    rotates = True
    body_history_width = HISTORY_WIDTH
    #: The tangential force's lever arm: "contact", h (to the wall's contact point, the mirror
    #: pair's a − δ/2), or "radius", a (LAMMPS ``fix wall/gran``: granular_model.cpp scales a
    #: wall's torque by radi). Only scripts/lammps_walls.py sets "radius", to show that the rest
    #: of the law is LAMMPS's (docs/geometry_lammps.md).
    lever_arm = "contact"

    @staticmethod
    def enabled(scene):
        return bool(scene.walls)

    def key(self, scene):
        from granmd.config.geometry import wall_partners

        key = (self.name, ws.kinds(scene.walls), ws.motions(scene.walls),
               tuple(w.inside for w in scene.walls), tuple(wall_partners(scene.walls)),
               pair_gamma_t(scene), scene.sized, self.lever_arm) + (
                   ("rolling",) if wall_rolling(scene) else ())
        if rb.has_rough_base(scene):  # (granmd/effects/rough_base.py)
            key += (tuple(w.rough_base is not None for w in scene.walls),
                    tuple(rb.endless(w, scene.system.lx) for w in scene.walls))
        return key

    def parameter_values(self, scene):
        fr = friction_numbers(scene)
        ncx, ncy = ws.grid_shape(scene)
        return {"wall_cells_x": ncx, "wall_cells_y": ncy, "wall_inv_cell_x": ncx / scene.system.lx,
                "wall_inv_cell_y": ncy / scene.system.ly, "wall_built": 0.0,
                "wall_kt": fr["kt"], "wall_inv_kt": 1.0 / fr["kt"], "wall_gamma_t": fr["gamma_t"]}

    def prm_tail(self, scene):
        """The walls' rows and grid (granmd/effects/wall_shapes.py), then, with rolling
        resistance at the walls, each wall's μ_r,w (granmd/effects/wall_rolling.py)."""
        ncx, ncy = ws.grid_shape(scene)
        table = ws.wall_table(scene.walls, ncx * ncy)
        if wall_rolling(scene):  # each wall's μ_r,w after the grid's cells
            table = np.concatenate([table, wall_rolling_mu(scene)])
        if rb.has_rough_base(scene):  # the rough bases' rows after them
            table = np.concatenate([table, rb.rough_table(scene)])
        return table

    @staticmethod
    def moving(scene) -> bool:
        return any(w.motion != "fixed" for w in scene.walls)

    def place_bodies(self, s, scene):
        """f(prm, t): the walls at time t, their grid rebuilt where they moved more than half the
        skin since its last build (or never built)."""
        NW, T0 = len(scene.walls), len(s.prm)
        G = T0 + NW * ws.WCOL
        KINDS, MOTIONS = ws.kinds(scene.walls), ws.motions(scene.walls)
        P = s.prm
        P_NCX, P_NCY, P_BUILT = P["wall_cells_x"], P["wall_cells_y"], P["wall_built"]
        P_LX, P_LY, P_RL, P_SKIN = P["lx"], P["ly"], P["r_list"], P["skin"]
        ROUGH, BUMP = rb.has_rough_base(scene), rb.largest_bump_radius(scene)

        @jit(inline="always")
        def place(prm, t):
            most = 0.0
            for k in range(NW):
                most = max(most, ws.place_wall(MOTIONS[k], prm, T0 + k * ws.WCOL, t))
            if most > 0.5 * prm[P_SKIN] or prm[P_BUILT] == 0.0:
                ws.build_grid(KINDS, NW, prm, T0, G, int(prm[P_NCX]), int(prm[P_NCY]),
                              prm[P_LX], prm[P_LY], prm[P_RL] + BUMP if ROUGH else prm[P_RL])
                prm[P_BUILT] = 1.0

        return place

    def book_bodies(self, s, scene):
        """f(wxi, facc, dt, first): the trapezoid of the walls' power over the step's two half
        kicks (``first``: only remember P(0))."""
        A = s.accumulator
        A_W, A_P, A_PD, A_PT = (A["wall_work"], A["wall_power"], A["wall_power_d"],
                                A["wall_power_t"])
        A_DISS, A_FRIC = A["dissipated_work"], A["friction_work"]
        C0 = 2 * SLOTS

        @jit(inline="always")
        def book(wxi, facc, dt, first):
            p = pd = pt = 0.0
            for i in range(wxi.shape[0]):
                p += wxi[i, C0]
                pd += wxi[i, C0 + 1]
                pt += wxi[i, C0 + 2]
            if not first:
                h = 0.5 * dt
                facc[A_W] += h * (facc[A_P] + p)
                facc[A_DISS] += h * (facc[A_PD] + pd)
                facc[A_FRIC] += h * (facc[A_PT] + pt)
            facc[A_P] = p
            facc[A_PD] = pd
            facc[A_PT] = pt

        return book

    def body_contact(self, s, scene, pair, normal_damping):
        return _make_contact(s, scene, pair, normal_damping,
                             self.moving(scene), self.lever_arm == "radius")


@jit(inline="always")
def _no_rolling(a, w, om_w, fn, psi, dt, mu_r, prm):
    return 0.0, 0.0


def _make_contact(s, scene, pair, normal_damping, moving, radius_lever=False):
    """The body_contact hook: grain i's contacts with the walls listed in its cell."""
    NW, T0 = len(scene.walls), len(s.prm)
    G = T0 + NW * ws.WCOL
    P = s.prm
    P_NCX, P_NCY, P_ICX, P_ICY = (P["wall_cells_x"], P["wall_cells_y"], P["wall_inv_cell_x"],
                                  P["wall_inv_cell_y"])
    P_KT, P_IKT, P_GT = P["wall_kt"], P["wall_inv_kt"], P["wall_gamma_t"]
    PAIR_GT, MOVING, RADIUS_LEVER = pair_gamma_t(scene), moving, radius_lever
    ROUGH = tuple(w.rough_base is not None for w in scene.walls)
    ANY_ROUGH = any(ROUGH)
    ROLL = wall_rolling(scene)
    roll_term = make_wall_rolling(s) if ROLL else _no_rolling
    ncx, ncy = ws.grid_shape(scene)
    rough_rows = G + ncx * ncy + (NW if ROLL else 0)
    bumps = (rb.make_bumps(scene, T0, rough_rows, pair, normal_damping, PAIR_GT, moving,
                           SLOTS) if ANY_ROUGH else rb.no_bumps)

    closest = ws.make_closest(scene, T0)

    @jit  # (a call, not inlined: see the module docstring, "Cost")
    def near(i, x, y, vx, vy, w, a, size, m, hist, prm, lx, ly, dt):
        """Σ over the walls near grain i: (F_x, F_y, U (a pair's: the engine halves it),
        F_d,x, F_d,y, F_t,x, F_t,y, torque); its wall power into ``hist``."""
        fx = fy = u = gx = gy = hx = hy = tq = 0.0
        pw = pwd = pwt = 0.0
        mask = ws.cell_walls(x, y, prm, G, int(prm[P_NCX]), int(prm[P_NCY]), prm[P_ICX],
                             prm[P_ICY])
        k = 0
        while mask != 0:
            if mask & 1:
                ok, qx, qy, h, nx, ny = closest(k, x, y, prm)
                if ok and 0.0 < h < a:
                    r = T0 + k * ws.WCOL
                    om = prm[r + ws.OMEGA]
                    ux = prm[r + ws.UX] - om * (qy - prm[r + ws.PY])
                    uy = prm[r + ws.UY] + om * (qx - prm[r + ws.PX])
                    rvx = vx - ux
                    rvy = vy - uy
                    vn = rvx * nx + rvy * ny
                    cx, cy, cu, dx, dy = pair(2.0 * h * nx, 2.0 * h * ny, 4.0 * h * h,
                                              2.0 * vn * nx, 2.0 * vn * ny, size, 0.5 * a,
                                              0.5 * m, prm)
                    fn = max((cx + dx) * nx + (cy + dy) * ny, 0.0)
                    tx = -ny
                    ty = nx
                    vt = rvx * tx + rvy * ty - a * w
                    gt = (0.5 * normal_damping(2.0 * (a - h), 0.5 * a, 0.5 * m, prm) if PAIR_GT
                          else prm[P_GT])
                    c = ws.history_slot(i, k + 1.0, hist, SLOTS)
                    xi0 = hist[i, SLOTS + c] if c >= 0 else 0.0
                    ft, xi1 = stick_or_slide(vt, fn, xi0, dt, prm[P_KT], prm[P_IKT], gt,
                                             prm[r + ws.MU])
                    if ROLL:  # μ_r,w of wall k: after the grid's cells
                        tr, psi1 = roll_term(a, w, om, fn, hist[i, PSI0 + c] if c >= 0 else 0.0,
                                             dt, prm[G + int(prm[P_NCX]) * int(prm[P_NCY]) + k],
                                             prm)
                    if c < 0:  # a new contact: the first free slot (none: no history kept)
                        c = ws.free_slot(i, hist, SLOTS)
                    if c >= 0:
                        hist[i, c] = -(k + 1.0)  # (negative: touched in this pass)
                        hist[i, SLOTS + c] = xi1
                        if ROLL:
                            hist[i, PSI0 + c] = psi1
                    fx += cx
                    fy += cy
                    u += cu
                    gx += dx
                    gy += dy
                    hx += ft * tx
                    hy += ft * ty
                    tq += -(a if RADIUS_LEVER else h) * ft
                    if MOVING:
                        pwd += dx * ux + dy * uy
                        pwt += ft * (tx * ux + ty * uy)
                        pw += cx * ux + cy * uy
                    if ROLL:  # the rolling torque, and its power at the wall's spin Ω_w
                        tq += tr
                        if MOVING:
                            pwt += tr * om
                if ANY_ROUGH and ROUGH[k]:  # the bumps of its rough base
                    b = bumps(i, k, x, y, vx, vy, w, a, size, m, hist, prm, dt, prm[P_KT],
                              prm[P_IKT], prm[P_GT])
                    fx += b[0]
                    fy += b[1]
                    u += b[2]
                    gx += b[3]
                    gy += b[4]
                    hx += b[5]
                    hy += b[6]
                    tq += b[7]
                    pw += b[8]
                    pwd += b[9]
                    pwt += b[10]
            mask >>= 1
            k += 1
        for c in range(SLOTS):  # contacts not touched in this pass are over
            if hist[i, c] > 0.0:
                hist[i, c] = 0.0
                hist[i, SLOTS + c] = 0.0
                if ROLL:
                    hist[i, PSI0 + c] = 0.0
            elif hist[i, c] < 0.0:
                hist[i, c] = -hist[i, c]
        if MOVING:
            hist[i, 2 * SLOTS] = pw + pwd + pwt
            hist[i, 2 * SLOTS + 1] = pwd
            hist[i, 2 * SLOTS + 2] = pwt
        return fx, fy, u, gx, gy, hx, hy, tq

    @jit(inline="always")
    def contact(i, x, y, vx, vy, w, a, size, m, hist, prm, lx, ly, dt):
        """Grain i's wall terms: zero, without a call, when its cell lists no wall and it keeps
        no wall contact (most grains); else those of :func:`near`."""
        ncx = int(prm[P_NCX])
        ci = min(max(int(x * prm[P_ICX]), 0), ncx - 1)
        cj = min(max(int(y * prm[P_ICY]), 0), int(prm[P_NCY]) - 1)
        kept = abs(hist[i, 0]) + abs(hist[i, 1]) + abs(hist[i, 2]) + abs(hist[i, 3])
        if prm[G + cj * ncx + ci] == 0.0 and kept == 0.0:
            if MOVING:
                hist[i, 2 * SLOTS] = 0.0
                hist[i, 2 * SLOTS + 1] = 0.0
                hist[i, 2 * SLOTS + 2] = 0.0
            return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
        return near(i, x, y, vx, vy, w, a, size, m, hist, prm, lx, ly, dt)

    return contact


__all__ = ["GeometryWalls", "HISTORY_WIDTH", "SLOTS"]
