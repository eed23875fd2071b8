"""Silbert's rough base (``walls.rough_base``): a row of frozen grains glued to a segment, as the
base of a chute (L. E. Silbert, D. Ertaş, G. S. Grest, T. C. Halsey, D. Levine and S. J.
Plimpton, Phys. Rev. E 64, 051302 (2001), §II: a layer of fixed grains at the bottom; LAMMPS
``examples/granular/in.chute``; MercuryDPM ``Chute::setRoughBottomType``).

The bumps are part of the wall, not grains in the arrays: bump b (b = 0, 1, …) of a segment
from A to B has its centre at c_b = A + b·s·ê (ê = (B − A)/|B − A|, s = ``spacing``, σ) and the
diameter d_b = ``diameter``·r_c, and moves with the wall. A segment that spans a box periodic in
x (horizontal, from x = 0 to x = L_x) carries an endless row (b any integer, L_x/s bumps a
period: the row has no seam); another carries the bumps b = 0 … ⌊|B − A|/s⌋. A grain finds the
bumps it may touch from its projection σ_p = (x − A)·ê alone — those with |σ_p − b·s| < a + R_b
—, without a cost per bump.

Contact: each bump is a grain of infinite mass (LAMMPS ``fix wall/gran``'s frozen partner):
the scene's pair law (WCA, Hooke, Hertz) with the separation r = x − c_b, the contact distance
(d_i + d_b)/2, R_eff = a·R_b/(a + R_b), m_eff = m_i and the relative velocity v − u (u the
wall's velocity field at the contact point c_b + (R_b − δ/2)n̂), so a grain bounces off a bump
with the pair law's restitution for m_eff = m_i (Hooke and Hertz with ``dynamics.restitution``:
e itself; a fixed dashpot γ_n: the e of that γ_n at m_eff = m_i). Its energy is the pair's
U(r). Friction: the Cundall–Strack spring and dashpot of the walls (k_t, γ_t as the grains'),
capped at μ_w·F_n,crit with the wall's ``friction`` μ_w and the pairs' bound (|F_n| for Hooke and
Hertz, as LAMMPS; max(F_n, 0) for WCA), from the slip
v_t = (v − u)·t̂ − aω of the contact point (t̂ = ẑ × n̂); force F_t t̂ and torque −(a − δ/2)F_t
(the lever arm to the middle of the overlap, as between grains). Each bump contact keeps its own
history ξ in the grain's wall slots, keyed by wall and bump, (k + 1) + 64(b mod n + 1). The
segment beneath stays a wall: a grain that slips between two bumps meets it. This is LAMMPS's
frozen grain (``fix freeze``, whose partner's m_eff is the moving grain's mass in ``pair
granular``) with ``tangential linear_history`` (x_γt = ½): tests/test_lammps_rough_base.py
compares a grain's oblique, spinning collision with one (agreement to 1e-15). The grains'
Mindlin spring (``friction.model``) is not used for bumps.
"""

from __future__ import annotations

import math

import numpy as np

from granmd.effects.friction import stick_or_slide
from granmd.jit import jit

#: Numbers of a rough base in its table (one row a wall, after the walls' grid): the bump size
#: d_b/r_c, its radius R_b (σ), the spacing s (σ), the last bump's index (a period's count of
#: bumps for an endless row).
SIZE, RADIUS, SPACING, LAST = range(4)
RCOL = 4
#: Bump history codes: (wall + 1) + CODE·(bump + 1), never a wall's own code k + 1.
CODE = 64.0


def has_rough_base(scene) -> bool:
    return any(w.rough_base is not None for w in scene.walls)


def endless(wall, lx: float) -> bool:
    """Whether the segment spans a box periodic in x: horizontal from x = 0 to x = L_x."""
    if wall.kind != "segment":
        return False
    (ax, ay), (bx, by) = wall.start, wall.to
    tol = 1e-9 * max(1.0, lx)
    return abs(ay - by) <= tol and abs(min(ax, bx)) <= tol and abs(max(ax, bx) - lx) <= tol


def bumps_of(wall, lx: float) -> int:
    """The last bump's index (endless row: the bumps in a period)."""
    length = math.dist(wall.start, wall.to)
    return int(math.floor(length / wall.rough_base.spacing + 1e-9))


def rough_table(scene) -> np.ndarray:
    """The rough bases' rows (zeros for a wall without one)."""
    out = np.zeros(len(scene.walls) * RCOL)
    for k, w in enumerate(scene.walls):
        if w.rough_base is not None:
            rb = w.rough_base
            out[k * RCOL:(k + 1) * RCOL] = (rb.diameter, 0.5 * rb.diameter * scene.cutoff,
                                           rb.spacing, bumps_of(w, scene.system.lx))
    return out


def largest_bump_radius(scene) -> float:
    """The walls' grid lists a wall this much farther out (σ), so that each grain near a bump
    finds its wall."""
    return max((0.5 * w.rough_base.diameter * scene.cutoff for w in scene.walls
                if w.rough_base is not None), default=0.0)


def check_rough_bases(scene, where: str) -> None:
    """Refuse a rough base that cannot be built: an endless row whose spacing does not divide
    L_x (a seam), bumps so dense that a grain would touch more than four of them."""
    from granmd.errors import ConfigError

    for k, w in enumerate(scene.walls):
        if w.rough_base is None:
            continue
        rb = w.rough_base
        d_b = rb.diameter * scene.cutoff
        if rb.spacing < 0.25 * d_b:
            raise ConfigError(
                f"{where}: walls[{k}]: rough_base.spacing = {rb.spacing:g} is less than a "
                f"quarter of the bumps' diameter {d_b:.4g} σ (diameter·r_c): the row is a flat "
                f"wall; use a plain segment or a spacing ≥ {0.25 * d_b:.4g}")
        lx = scene.system.lx
        if endless(w, lx):
            n = lx / rb.spacing
            if abs(n - round(n)) > 1e-9 * n:
                raise ConfigError(
                    f"{where}: walls[{k}] spans the periodic box (system.lx = {lx:g}) but "
                    f"rough_base.spacing = {rb.spacing:g} does not divide it ({n:.6g} bumps): "
                    f"the row would have a seam; use a spacing of L_x/n, e.g. "
                    f"{lx / max(1, round(n)):.10g}")


@jit(inline="always")
def no_bumps(i, k, x, y, vx, vy, w, a, size, m, hist, prm, dt, kt, ikt, gt0):
    """Walls without a rough base (never called: their branch is compiled out)."""
    return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0


def make_bumps(scene, t0: int, table: int, pair, normal_damping, gamma_t, moving, slots: int):
    """f(i, k, x, y, vx, vy, w, a, size, m, hist, prm, dt, kt, ikt, gt0) -> (F_x, F_y, 2U,
    F_d,x, F_d,y, F_t,x, F_t,y, torque, P, P_d, P_t): grain i's contacts with the bumps of wall k
    (its row from ``prm[t0 + k·WCOL]``, its base's from ``prm[table + k·RCOL]``); ``gamma_t``:
    the tangential dashpot follows the pair's γ_n (else gt0); P: the wall's power on it."""
    from granmd.effects import wall_shapes as ws

    ENDLESS = tuple(endless(w, scene.system.lx) for w in scene.walls)
    RC = scene.cutoff
    PAIR_GT, MOVING, SLOTS = gamma_t, moving, slots
    from granmd.effects import enabled_effects

    ABS = any(getattr(e, "coulomb_abs", False) for e in enabled_effects(scene))

    @jit(inline="always")
    def bumps(i, k, x, y, vx, vy, w, a, size, m, hist, prm, dt, kt, ikt, gt0):
        fx = fy = u = gx = gy = hx = hy = tq = pw = pwd = pwt = 0.0
        r = t0 + k * ws.WCOL
        q = table + k * RCOL
        ax = prm[r + ws.AX]
        ay = prm[r + ws.AY]
        ex = prm[r + ws.BX] - ax
        ey = prm[r + ws.BY] - ay
        el = math.hypot(ex, ey)
        ex /= el
        ey /= el
        rb = prm[q + RADIUS]
        sp = prm[q + SPACING]
        last = int(prm[q + LAST])
        sij = 0.5 * (size + prm[q + SIZE])
        reach = sij * RC
        reff = a * rb / (a + rb)
        proj = (x - ax) * ex + (y - ay) * ey
        b0 = int(math.ceil((proj - reach) / sp))
        b1 = int(math.floor((proj + reach) / sp))
        if not ENDLESS[k]:
            b0 = max(b0, 0)
            b1 = min(b1, last)
        om = prm[r + ws.OMEGA]
        for b in range(b0, b1 + 1):
            cx = ax + b * sp * ex
            cy = ay + b * sp * ey
            dx = x - cx
            dy = y - cy
            r2 = dx * dx + dy * dy
            if r2 >= reach * reach or r2 == 0.0:
                continue
            d = math.sqrt(r2)
            nx = dx / d
            ny = dy / d
            delta = reach - d
            qx = cx + (rb - 0.5 * delta) * nx  # the middle of the overlap
            qy = cy + (rb - 0.5 * delta) * ny
            ux = prm[r + ws.UX] - om * (qy - prm[r + ws.PY])
            uy = prm[r + ws.UY] + om * (qx - prm[r + ws.PX])
            rvx = vx - ux
            rvy = vy - uy
            ex_, ey_, eu, dfx, dfy = pair(dx, dy, r2, rvx, rvy, sij, reff, m, prm)
            fn = (ex_ + dfx) * nx + (ey_ + dfy) * ny
            fn = abs(fn) if ABS else max(fn, 0.0)  # (the pairs' Coulomb bound)
            tx = -ny
            ty = nx
            vt = rvx * tx + rvy * ty - a * w
            gt = 0.5 * normal_damping(delta, reff, m, prm) if PAIR_GT else gt0
            bm = b % last if ENDLESS[k] else b
            code = k + 1.0 + CODE * (bm + 1.0)
            c = ws.history_slot(i, code, hist, SLOTS)
            xi0 = hist[i, SLOTS + c] if c >= 0 else 0.0
            ft, xi1 = stick_or_slide(vt, fn, xi0, dt, kt, ikt, gt, prm[r + ws.MU])
            if c < 0:  # a new contact: the first free slot (none: no history kept)
                c = ws.free_slot(i, hist, SLOTS)
            if c >= 0:
                hist[i, c] = -code  # (negative: touched in this pass)
                hist[i, SLOTS + c] = xi1
            fx += ex_
            fy += ey_
            u += 2.0 * eu  # (the engine halves a body's energy as a pair's)
            gx += dfx
            gy += dfy
            hx += ft * tx
            hy += ft * ty
            tq += -(a - 0.5 * delta) * ft
            if MOVING:
                pwd += dfx * ux + dfy * uy
                pwt += ft * (tx * ux + ty * uy)
                pw += ex_ * ux + ey_ * uy
        return fx, fy, u, gx, gy, hx, hy, tq, pw, pwd, pwt

    return bumps
