"""The engine: assemble the scene's enabled effects into one jitted step kernel.

Structure is fixed at compile time, numbers at run time (PyMPDATA's pattern): which effects run,
the boundary kind and serial/parallel are the kernel's cache key; every number (γ, g, dt,
aperture, box) sits in the float array ``prm``, so a sweep over numbers compiles once. A hook
that no enabled effect provides is never called: its guard is a compile-time constant and the
branch is pruned, so a disabled effect leaves no code in the kernel.

One step, n → n+1 (velocity Verlet; the order of LAMMPS ``fix nve``):

1. half kick  v(n+½) = v(n) + ½dt·F(n);  drift  x(n+1) = x(n) + dt·v(n+½);
2. boundary: periodic wrap, or silo walls (reflection, exit through the aperture);
3. grains that left are re-fed at the top;
4. neighbour list rebuilt when due (interval, displacement beyond half the skin, or a re-feed);
   from ``neighbors.sort_from`` grains on, the grains are first reordered in memory by cell;
5. forces F(n+1) from x(n+1) and v(n+½): pair terms (LJ, damping) behind the pair filter
   (close cutoff), one-body terms (gravity); pair and grain dt limits (slow time down, adaptive);
6. half kick  v(n+1) = v(n+½) + ½dt·F(n+1);
7. end-of-step effects: kicks, temperature reduction;
8. step and time advance; the next dt is the scene's dt or the smallest limit from 5–6;
9. at every step that records something, first the KE-jump guard (so no exploded row or frame
   is ever recorded); every ``observables_every`` steps: energies, temperature, histograms,
   stop condition; every ``steps_per_display`` steps: a frame into the frame buffer.

The chunk returns to Python with a status when the requested step is reached, a buffer is full,
a stop condition is met, or a guard fires (non-finite state, grain outside the box, KE jump,
nowhere to re-feed).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import prange

from granmd.jit import jit

from granmd.effects import Slots, enabled_effects
from granmd.engine.neighbors import make_builder, pair_array
from granmd.engine.space import make_space

# --- status codes returned by a chunk -------------------------------------------------------
END, OBS_FULL, FRAMES_FULL, EVENTS_FULL, STOP_TEMPERATURE = 0, 1, 2, 3, 4
FAULT_NONFINITE, FAULT_OUTSIDE, FAULT_KE_JUMP, FAULT_REFEED = 10, 11, 12, 13
STATUS_NAMES = {
    END: "end", OBS_FULL: "observables buffer full", FRAMES_FULL: "frame buffer full",
    EVENTS_FULL: "event log full", STOP_TEMPERATURE: "temperature target reached",
    FAULT_NONFINITE: "non-finite position or velocity", FAULT_OUTSIDE: "grain outside the box",
    FAULT_KE_JUMP: "kinetic-energy jump", FAULT_REFEED: "no free spot to re-feed a grain",
}

# --- run-time numbers every kernel reads ----------------------------------------------------
ENGINE_PARAMS = ("lx", "ly", "dt", "rc2", "r_list", "half_skin2", "interval", "obs_every",
                 "frame_every", "stop_temperature", "ke_jump_factor", "ke_floor", "hist_width",
                 "hist_vmin")
# --- integer counters and float accumulators the engine keeps -------------------------------
ENGINE_COUNTERS = ("step", "since_build", "builds_interval", "builds_displacement",
                   "builds_forced", "slowed_steps", "time_ref_step", "obs_pending",
                   "frames_pending", "fault_particle", "pairs")
ENGINE_ACCUMULATORS = ("time_ref", "dt_current", "dissipated_work", "last_ke")

#: Columns of one row of the observables buffer.
OBS_COLUMNS = ("step", "time", "temperature", "kinetic_energy", "potential_energy",
               "total_energy", "gravitational_energy", "dissipated_work", "kick_energy",
               "safeguard_energy", "refeed_energy", "silo_count", "exited")


@dataclass
class Kernel:
    """A compiled kernel for one structure, with the slot tables that index its arrays."""

    effects: list
    slots: Slots
    init: object
    run_chunk: object
    structure: tuple
    compute_forces: object = None
    build_list: object = None
    sort_and_build: object = None
    lay_out: object = None
    terms_width: int = 5

    def pack_params(self, scene, extra: dict) -> np.ndarray:
        values = dict(extra)
        for e in self.effects:
            values.update(e.parameter_values(scene))
        prm = np.zeros(len(self.slots.prm))
        for name, i in self.slots.prm.items():
            prm[i] = values[name]
        return prm


def _assign(names_iter) -> dict:
    out: dict = {}
    for name in names_iter:
        out.setdefault(name, len(out))
    return out


def _sum_pair(a, b):
    @jit(inline="always")
    def both(dx, dy, r2, dvx, dvy, prm):
        ax, ay, au, adx, ady = a(dx, dy, r2, dvx, dvy, prm)
        bx, by, bu, bdx, bdy = b(dx, dy, r2, dvx, dvy, prm)
        return ax + bx, ay + by, au + bu, adx + bdx, ady + bdy

    return both


def _either(a, b):
    @jit(inline="always")
    def any_(dx, dy, prm):
        return a(dx, dy, prm) or b(dx, dy, prm)

    return any_


def _min_pair(a, b):
    @jit(inline="always")
    def smallest(dx, dy, r2, dvx, dvy, prm):
        return min(a(dx, dy, r2, dvx, dvy, prm), b(dx, dy, r2, dvx, dvy, prm))

    return smallest


def _min_particle(a, b):
    @jit(inline="always")
    def smallest(vx, vy, prm):
        return min(a(vx, vy, prm), b(vx, vy, prm))

    return smallest


def _then(a, b):
    @jit(inline="always")
    def both(step, x, v, prm, state, facc, icnt, events):
        a(step, x, v, prm, state, facc, icnt, events)
        b(step, x, v, prm, state, facc, icnt, events)

    return both


def _chain(fns, combine):
    if not fns:
        return None
    out = fns[0]
    for fn in fns[1:]:
        out = combine(out, fn)
    return out


@jit(inline="always")
def _no_pair_filter(dx, dy, prm):
    return False


@jit(inline="always")
def _no_dt_limit_pair(dx, dy, r2, dvx, dvy, prm):
    return np.inf


@jit(inline="always")
def _no_dt_limit_particle(vx, vy, prm):
    return np.inf


@jit(inline="always")
def _no_external(x, y, prm):
    return 0.0, 0.0, 0.0


@jit(inline="always")
def _no_wall(x, y, vx, vy, prm, lx, ly, dt, fy):
    return x, y, vx, vy, False


@jit
def _no_relocate(i, x, prm, state, lx, ly):
    return False, 0.0


@jit(inline="always")
def _no_end_of_step(step, x, v, prm, state, facc, icnt, events):
    pass


@jit(inline="always")
def _bin(b, nb):
    """Histogram slot of a value b in bin widths: 0 below, nb + 1 above, else ⌊b⌋ + 1."""
    if b < 0.0:
        return 0
    if b >= nb:
        return nb + 1
    return int(b) + 1


def _hooks(effects, name, slots, scene, *args):
    return [getattr(e, name)(slots, scene, *args) for e in effects if hasattr(e, name)]


_KERNELS: dict = {}


def sorts(scene) -> bool:
    """Whether the grains are reordered by cell at list builds (``neighbors.sort_from``)."""
    return 0 < scene.neighbors.sort_from <= scene.system.n_particles


def structure_of(scene, parallel: bool) -> tuple:
    """The compile-time structure of a scene: its kernel's cache key."""
    return (tuple(e.key(scene) for e in enabled_effects(scene)), not scene.silo.enabled, parallel,
            sorts(scene))


def kernel_for(scene, parallel: bool = False) -> Kernel:
    """The kernel for ``scene``'s structure, compiled once per process (and cached on disk)."""
    key = structure_of(scene, parallel)
    if key not in _KERNELS:
        _KERNELS[key] = _build(scene, parallel, key)
    return _KERNELS[key]


def _build(scene, parallel: bool, key) -> Kernel:
    effects = enabled_effects(scene)
    periodic = not scene.silo.enabled
    slots = Slots(
        prm=_assign(list(ENGINE_PARAMS) + [p for e in effects for p in e.params]),
        counter=_assign(list(ENGINE_COUNTERS) + [c for e in effects for c in e.counters]),
        accumulator=_assign(list(ENGINE_ACCUMULATORS) + [a for e in effects for a in e.accumulators]),
    )
    P, C, A = slots.prm, slots.counter, slots.accumulator

    pair = _chain(_hooks(effects, "pair_term", slots, scene), _sum_pair)
    filters = _hooks(effects, "pair_filter", slots, scene)
    pair_dt = _hooks(effects, "pair_dt_limit", slots, scene)
    particle_dt = _hooks(effects, "particle_dt_limit", slots, scene)
    externals = _hooks(effects, "external", slots, scene)
    walls = _hooks(effects, "wall", slots, scene)
    ends = _hooks(effects, "end_of_step", slots, scene)

    HAS_DISSIPATION = any(getattr(e, "dissipative", False) for e in effects)
    HAS_FILTER = bool(filters)
    HAS_PAIR_DT = bool(pair_dt)
    HAS_PARTICLE_DT = bool(particle_dt)
    HAS_DT_LIMIT = HAS_PAIR_DT or HAS_PARTICLE_DT
    HAS_EXTERNAL = bool(externals)
    HAS_WALLS = bool(walls)
    HAS_END = bool(ends)
    pair_filter = _chain(filters, _either) or _no_pair_filter
    pair_dt_limit = _chain(pair_dt, _min_pair) or _no_dt_limit_pair
    particle_dt_limit = _chain(particle_dt, _min_particle) or _no_dt_limit_particle
    external = externals[0] if externals else _no_external
    wall = walls[0] if walls else _no_wall
    end_of_step = _chain(ends, _then) or _no_end_of_step

    @jit(inline="always")
    def pair_energy(dx, dy, r2, prm):
        """U_ij of one pair at rest (the energy a re-feed removes)."""
        if HAS_FILTER and pair_filter(dx, dy, prm):
            return 0.0
        return pair(dx, dy, r2, 0.0, 0.0, prm)[2]

    relocators = _hooks(effects, "relocate", slots, scene, pair_energy)
    HAS_REFEED = bool(relocators)
    relocate = relocators[0] if relocators else _no_relocate

    displacement, wrap = make_space(periodic)
    build_list, sort_and_build = make_builder(displacement, periodic, parallel)
    SORT = sorts(scene)

    P_LX, P_LY, P_DT, P_RC2, P_RL = P["lx"], P["ly"], P["dt"], P["rc2"], P["r_list"]
    P_HS2, P_INT, P_OBS, P_FRAME = P["half_skin2"], P["interval"], P["obs_every"], P["frame_every"]
    P_STOP, P_JUMP, P_HW, P_HV = P["stop_temperature"], P["ke_jump_factor"], P["hist_width"], P["hist_vmin"]
    P_FLOOR = P["ke_floor"]
    C_PAIRS = C["pairs"]
    C_STEP, C_SINCE, C_BI, C_BD, C_BF = (C["step"], C["since_build"], C["builds_interval"],
                                         C["builds_displacement"], C["builds_forced"])
    C_SLOW, C_TREF, C_OBS, C_FRAMES, C_FAULT = (C["slowed_steps"], C["time_ref_step"],
                                                C["obs_pending"], C["frames_pending"],
                                                C["fault_particle"])
    C_EXIT = C.get("exited", -1)
    C_SILO = C.get("silo_count", -1)
    C_EVENTS = C.get("events_pending", -1)
    C_CLOSE = C.get("close_cutoff", -1)
    HAS_EVENTS = C_EVENTS >= 0
    A_TREF, A_DT, A_DISS, A_LASTKE = (A["time_ref"], A["dt_current"], A["dissipated_work"],
                                      A["last_ke"])
    A_KICK = A.get("kick_energy", -1)
    A_SAFE = A.get("safeguard_energy", -1)
    A_REFEED = A.get("refeed_energy", -1)

    # Candidates beyond r_c: in the common kernels the pair term is evaluated anyway and
    # multiplied by m = 0 (no branch to mispredict: about half the candidates of a 0.3·r_c
    # skin are outside r_c; −25 % of the force time at N = 16 384, ρ = 0.7); ×1 and +0 are exact, so the
    # sums equal the branching ones. Kernels with a pair dt limit or a pair filter branch.
    BRANCHY = HAS_PAIR_DT or HAS_FILTER

    @jit(inline="always")
    def store_grain(i, xi, yi, fx, fy, gx, gy, u, f, fd, pe, prm):
        """Add the one-body force and store grain i's force, its dissipative part and ½ΣU."""
        if HAS_EXTERNAL:
            ex, ey, eu = external(xi, yi, prm)
            fx += ex
            fy += ey
        if HAS_DISSIPATION:
            f[i, 0] = fx + gx
            f[i, 1] = fy + gy
            fd[i, 0] = gx
            fd[i, 1] = gy
        else:
            f[i, 0] = fx
            f[i, 1] = fy
        pe[i] = 0.5 * u

    @jit(inline="always")
    def pair_term_at(p, pairs, x, v, lx, ly, rc2, prm):
        """Pair p of the pair array: its grains i < j, the pair term on i masked beyond r_c
        (F_x, F_y, U, F_d,x, F_d,y; ×1 inside, ×0 outside), the pair's dt limit, and its state:
        0 evaluated, 1 beyond r_c in a branching kernel (nothing evaluated), 2 dropped by the
        pair filter (dt limit evaluated, no term)."""
        i = pairs[p, 0]
        j = pairs[p, 1]
        dx, dy = displacement(x[i, 0], x[i, 1], x[j, 0], x[j, 1], lx, ly)
        r2 = dx * dx + dy * dy
        inside = r2 < rc2
        m = 1.0 if inside else 0.0
        ax = 0.0
        ay = 0.0
        au = 0.0
        adx = 0.0
        ady = 0.0
        lp = np.inf
        state = 0
        if BRANCHY and not inside:
            state = 1
        else:
            dvx = v[i, 0] - v[j, 0]
            dvy = v[i, 1] - v[j, 1]
            if HAS_PAIR_DT:
                lp = pair_dt_limit(dx, dy, r2, dvx, dvy, prm)
            if HAS_FILTER and pair_filter(dx, dy, prm):
                state = 2
            else:
                ax, ay, au, adx, ady = pair(dx, dy, r2, dvx, dvy, prm)
                ax *= m
                ay *= m
                au *= m
                adx *= m
                ady *= m
        return i, j, ax, ay, au, adx, ady, lp, state

    #: Columns of the parallel kernel's per-pair buffer: the pair term (F_x, F_y, U, F_d,x,
    #: F_d,y) on the lower grain, then the pair's dt limit and whether the filter dropped it.
    T_LIM = 5
    T_FILT = 5 + HAS_PAIR_DT
    TERMS_WIDTH = 5 + HAS_PAIR_DT + HAS_FILTER

    @jit(parallel=True)
    def forces_pairs_parallel(x, v, f, fd, pe, dtl, ncl, pairs, npairs, links, terms, prm):
        """Parallel: each pair's term once into ``terms`` (threads write only their own pairs),
        then each grain sums the terms of its pairs in the order the serial loop adds them
        (its pairs (k, i), k < i, in ascending pair index, then its row; see
        neighbors.pair_array), so the sums equal the serial kernel's bit for bit whatever the
        number of threads."""
        n = x.shape[0]
        lx = prm[P_LX]
        ly = prm[P_LY]
        rc2 = prm[P_RC2]
        for p in prange(npairs):
            i, j, ax, ay, au, adx, ady, lp, state = pair_term_at(p, pairs, x, v, lx, ly, rc2, prm)
            terms[p, 0] = ax
            terms[p, 1] = ay
            terms[p, 2] = au
            terms[p, 3] = adx
            terms[p, 4] = ady
            if HAS_PAIR_DT:
                terms[p, T_LIM] = lp
            if HAS_FILTER:
                terms[p, T_FILT] = 1.0 if state == 2 else 0.0
        for g in prange(n):
            fx = 0.0
            fy = 0.0
            gx = 0.0
            gy = 0.0
            u = 0.0
            lim = np.inf
            nc = 0
            for q in range(links[1, g], links[1, g + 1]):
                p = pairs[q, 2]
                fx += -terms[p, 0]
                fy += -terms[p, 1]
                u += terms[p, 2]
                if HAS_DISSIPATION:
                    gx += -terms[p, 3]
                    gy += -terms[p, 4]
                if HAS_PAIR_DT:
                    lim = min(lim, terms[p, T_LIM])
                if HAS_FILTER:
                    nc += int(terms[p, T_FILT])
            for p in range(links[0, g], links[0, g + 1]):
                fx += terms[p, 0]
                fy += terms[p, 1]
                u += terms[p, 2]
                if HAS_DISSIPATION:
                    gx += terms[p, 3]
                    gy += terms[p, 4]
                if HAS_PAIR_DT:
                    lim = min(lim, terms[p, T_LIM])
                if HAS_FILTER:
                    nc += int(terms[p, T_FILT])
            store_grain(g, x[g, 0], x[g, 1], fx, fy, gx, gy, u, f, fd, pe, prm)
            if HAS_PAIR_DT:
                dtl[g] = lim
            if HAS_FILTER:
                ncl[g] = nc

    @jit
    def forces_pairs(x, v, f, fd, pe, dtl, ncl, pairs, npairs, links, terms, prm):
        """Serial: each pair once, from the flat pair array (the rows, row after row), Newton's
        third law; every grain receives its pairs (k, i), k < i, in ascending pair index, then
        its row. f and fd hold the conservative and dissipative sums until the last pass.
        (``links`` and ``terms`` are the parallel kernel's.)"""
        n = x.shape[0]
        lx = prm[P_LX]
        ly = prm[P_LY]
        rc2 = prm[P_RC2]
        for i in range(n):
            f[i, 0] = 0.0
            f[i, 1] = 0.0
            pe[i] = 0.0
            if HAS_DISSIPATION:
                fd[i, 0] = 0.0
                fd[i, 1] = 0.0
            if HAS_PAIR_DT:
                dtl[i] = np.inf
            if HAS_FILTER:
                ncl[i] = 0
        for p in range(npairs):
            i, j, ax, ay, au, adx, ady, lp, state = pair_term_at(p, pairs, x, v, lx, ly, rc2, prm)
            if state == 1:
                continue
            if HAS_PAIR_DT:
                dtl[i] = min(dtl[i], lp)
                dtl[j] = min(dtl[j], lp)
            if state == 2:
                ncl[i] += 1
                ncl[j] += 1
                continue
            f[i, 0] += ax
            f[i, 1] += ay
            pe[i] += au
            f[j, 0] += -ax
            f[j, 1] += -ay
            pe[j] += au
            if HAS_DISSIPATION:
                fd[i, 0] += adx
                fd[i, 1] += ady
                fd[j, 0] += -adx
                fd[j, 1] += -ady
        for i in range(n):
            store_grain(i, x[i, 0], x[i, 1], f[i, 0], f[i, 1],
                        fd[i, 0] if HAS_DISSIPATION else 0.0,
                        fd[i, 1] if HAS_DISSIPATION else 0.0, pe[i], f, fd, pe, prm)

    compute_forces = forces_pairs_parallel if parallel else forces_pairs

    @jit
    def reduce_forces(dtl, ncl, prm, icnt):
        """Serial reductions (fixed order, independent of threads): dt limit, filtered pairs."""
        n = dtl.shape[0]
        lim = np.inf
        if HAS_DT_LIMIT:
            for i in range(n):
                lim = min(lim, dtl[i])
        if HAS_FILTER:
            nc = 0
            for i in range(n):
                nc += ncl[i]
            icnt[C_CLOSE] += nc // 2
        return lim

    @jit
    def kinetic_energy(v):
        ke = 0.0
        for i in range(v.shape[0]):
            ke += 0.5 * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
        return ke

    @jit
    def observe(x, v, pe, prm, icnt, facc, hist, obs):
        """Append one row of observables; fill the histograms. Returns KE."""
        n = x.shape[0]
        ke = 0.0
        for i in range(n):
            ke += 0.5 * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
        u = 0.0
        for i in range(n):
            u += pe[i]
        ug = 0.0
        if HAS_EXTERNAL:
            for i in range(n):
                ug += external(x[i, 0], x[i, 1], prm)[2]
        inv_w = 1.0 / prm[P_HW]
        vmin = prm[P_HV]
        nb = hist.shape[1] - 2
        for i in range(n):  # bin k + 1 holds [vmin + k·w, vmin + (k + 1)·w); 0 and nb + 1 the tails
            vx = v[i, 0]
            vy = v[i, 1]
            hist[0, _bin((vx - vmin) * inv_w, nb)] += 1
            hist[1, _bin((vy - vmin) * inv_w, nb)] += 1
            hist[2, _bin(np.sqrt(vx * vx + vy * vy) * inv_w, nb)] += 1
        row = icnt[C_OBS]
        step = icnt[C_STEP]
        obs[row, 0] = step
        obs[row, 1] = facc[A_TREF] + (step - icnt[C_TREF]) * facc[A_DT]
        obs[row, 2] = ke / n
        obs[row, 3] = ke
        obs[row, 4] = u
        obs[row, 5] = ke + u
        obs[row, 6] = ug
        obs[row, 7] = facc[A_DISS]
        obs[row, 8] = facc[A_KICK] if A_KICK >= 0 else 0.0
        obs[row, 9] = facc[A_SAFE] if A_SAFE >= 0 else 0.0
        obs[row, 10] = facc[A_REFEED] if A_REFEED >= 0 else 0.0
        obs[row, 11] = icnt[C_SILO] if C_SILO >= 0 else 0
        obs[row, 12] = icnt[C_EXIT] if C_EXIT >= 0 else 0
        icnt[C_OBS] = row + 1
        return ke

    @jit
    def store_frame(x, v, ids, icnt, facc, fstep, ftime, fx, fv):
        """One frame, grains in their original order (ids[i] is grain i's original index)."""
        k = icnt[C_FRAMES]
        step = icnt[C_STEP]
        fstep[k] = step
        ftime[k] = facc[A_TREF] + (step - icnt[C_TREF]) * facc[A_DT]
        if SORT:
            for i in range(x.shape[0]):
                g = ids[i]
                fx[k, g, 0] = x[i, 0]
                fx[k, g, 1] = x[i, 1]
                fv[k, g, 0] = v[i, 0]
                fv[k, g, 1] = v[i, 1]
        else:
            fx[k, :, :] = x
            fv[k, :, :] = v
        icnt[C_FRAMES] = k + 1

    @jit(inline="always")
    def kick_drift_grain(i, x, v, f, fd, xb, prm, lx, ly, dt):
        """Half kick and drift of grain i, boundary; returns its squared displacement since the
        last build, its boundary flag (0 inside, 1 left through the aperture, 2 outside) and the
        work the dissipative force removes in this half kick, −(dt/2)·F_d·(v_before + v_after)/2."""
        h = 0.5 * dt
        vx = v[i, 0] + h * f[i, 0]
        vy = v[i, 1] + h * f[i, 1]
        w = 0.0
        if HAS_DISSIPATION:
            w = -h * (fd[i, 0] * 0.5 * (v[i, 0] + vx) + fd[i, 1] * 0.5 * (v[i, 1] + vy))
        px = x[i, 0] + dt * vx
        py = x[i, 1] + dt * vy
        px, py = wrap(px, py, lx, ly)
        out = 0
        if HAS_WALLS:
            fc = f[i, 1] - fd[i, 1] if HAS_DISSIPATION else f[i, 1]
            px, py, vx, vy, gone = wall(px, py, vx, vy, prm, lx, ly, dt, fc)
            if gone:
                out = 1
        if out == 0 and not (0.0 <= px <= lx and 0.0 <= py <= ly):
            out = 2
        x[i, 0] = px
        x[i, 1] = py
        v[i, 0] = vx
        v[i, 1] = vy
        ddx, ddy = displacement(px, py, xb[i, 0], xb[i, 1], lx, ly)
        return ddx * ddx + ddy * ddy, out, w

    @jit(parallel=True)
    def kick_drift_parallel(x, v, f, fd, xb, d2, wd, flag, prm, dt):
        """kick_drift_grain for every grain; the per-grain results go to d2, flag and wd."""
        lx = prm[P_LX]
        ly = prm[P_LY]
        for i in prange(x.shape[0]):
            d2[i], flag[i], wd[i] = kick_drift_grain(i, x, v, f, fd, xb, prm, lx, ly, dt)

    @jit
    def first_bad(d2, flag):
        """The largest squared displacement, and the first grain whose state is not finite
        (kind FAULT_NONFINITE) or which is outside the box (FAULT_OUTSIDE); −1, 0 if none."""
        most = 0.0
        for i in range(d2.shape[0]):
            if not (d2[i] < 1e300):
                return most, i, FAULT_NONFINITE
            if flag[i] == 2:
                return most, i, FAULT_OUTSIDE
            most = max(most, d2[i])
        return most, -1, 0

    @jit
    def kick_drift_serial(x, v, f, fd, xb, d2, wd, flag, prm, dt):
        """kick_drift_grain for every grain with the reductions done in the same pass: the
        largest displacement, the first bad grain (as first_bad) and the dissipated work summed
        in grain order (as total(wd)). Only flag is stored (the re-feed reads it)."""
        lx = prm[P_LX]
        ly = prm[P_LY]
        most = 0.0
        bad = -1
        kind = 0
        wsum = 0.0
        for i in range(x.shape[0]):
            d, out, w = kick_drift_grain(i, x, v, f, fd, xb, prm, lx, ly, dt)
            if HAS_WALLS:
                flag[i] = out
            wsum += w
            if bad < 0:
                if not (d < 1e300):
                    bad = i
                    kind = FAULT_NONFINITE
                elif out == 2:
                    bad = i
                    kind = FAULT_OUTSIDE
                else:
                    most = max(most, d)
        return most, bad, kind, wsum

    @jit(inline="always")
    def half_kick_grain(i, v, f, fd, dtl, prm, h):
        """Second half kick of grain i (returns its dissipated work) and its dt limit."""
        vx = v[i, 0] + h * f[i, 0]
        vy = v[i, 1] + h * f[i, 1]
        w = 0.0
        if HAS_DISSIPATION:
            w = -h * (fd[i, 0] * 0.5 * (v[i, 0] + vx) + fd[i, 1] * 0.5 * (v[i, 1] + vy))
        v[i, 0] = vx
        v[i, 1] = vy
        if HAS_PARTICLE_DT:
            lim = particle_dt_limit(vx, vy, prm)
            dtl[i] = min(dtl[i], lim) if HAS_PAIR_DT else lim
        return w

    @jit(parallel=True)
    def half_kick_parallel(v, f, fd, wd, dtl, prm, dt):
        for i in prange(v.shape[0]):
            wd[i] = half_kick_grain(i, v, f, fd, dtl, prm, 0.5 * dt)

    @jit
    def half_kick_serial(v, f, fd, wd, dtl, prm, dt):
        wsum = 0.0
        for i in range(v.shape[0]):
            wsum += half_kick_grain(i, v, f, fd, dtl, prm, 0.5 * dt)
        return wsum

    @jit
    def total(a):
        s = 0.0
        for i in range(a.shape[0]):
            s += a[i]
        return s

    @jit
    def lay_out(nbr, nnb, pairs, links, terms, icnt):
        """The pair array of the rows (with each grain's pairs, and a term buffer as long, for
        the parallel kernel); returns pairs, terms (either may be widened)."""
        pairs, icnt[C_PAIRS] = pair_array(nbr, nnb, pairs, links, parallel)
        if parallel and terms.shape[0] < pairs.shape[0]:
            terms = np.empty((pairs.shape[0], TERMS_WIDTH))
        return pairs, terms

    @jit
    def relist(x, v, ids, nbr, nnb, pairs, links, terms, prm, icnt):
        """Build the neighbour list (sorting the grains first from ``neighbors.sort_from``) and
        lay it out; returns nbr, pairs, terms (any may be widened)."""
        if SORT:
            nbr = sort_and_build(x, v, ids, prm[P_LX], prm[P_LY], prm[P_RL], nbr, nnb)
        else:
            nbr = build_list(x, prm[P_LX], prm[P_LY], prm[P_RL], nbr, nnb)
        pairs, terms = lay_out(nbr, nnb, pairs, links, terms, icnt)
        return nbr, pairs, terms

    @jit
    def init(x, v, ids, f, fd, xb, nbr, nnb, pairs, links, terms, sc, isc, prm, icnt, facc, hist,
             obs, fstep, ftime, fx, fv):
        """State at step 0: list, forces, the first observation and frame."""
        nbr, pairs, terms = relist(x, v, ids, nbr, nnb, pairs, links, terms, prm, icnt)
        xb[:] = x
        compute_forces(x, v, f, fd, sc[0], sc[2], isc[0], pairs, icnt[C_PAIRS], links, terms, prm)
        half_kick_serial(v, f, fd, sc[1], sc[2], prm, 0.0)  # v unchanged; fills the grains' dt limits
        lim = reduce_forces(sc[2], isc[0], prm, icnt)
        facc[A_DT] = min(prm[P_DT], lim)
        facc[A_LASTKE] = observe(x, v, sc[0], prm, icnt, facc, hist, obs)
        store_frame(x, v, ids, icnt, facc, fstep, ftime, fx, fv)
        return nbr, pairs, terms

    @jit(nogil=True)  # the runner's appender writes the previous chunk meanwhile
    def run_chunk(x, v, ids, f, fd, xb, nbr, nnb, pairs, links, terms, sc, isc, prm, icnt, facc,
                  rng, hist, events, obs, fstep, ftime, fx, fv, end_step):
        """Advance until ``end_step``, a full buffer, a stop condition or a fault."""
        n = x.shape[0]
        pe = sc[0]
        wd = sc[1]
        dtl = sc[2]
        d2 = sc[3]
        ncl = isc[0]
        flag = isc[1]
        lx = prm[P_LX]
        ly = prm[P_LY]
        interval = int(prm[P_INT])
        obs_every = int(prm[P_OBS])
        frame_every = int(prm[P_FRAME])
        dt0 = prm[P_DT]
        while icnt[C_STEP] < end_step:
            if HAS_EVENTS and icnt[C_EVENTS] + n > events.shape[0]:
                return EVENTS_FULL, nbr, pairs, terms
            if icnt[C_FRAMES] >= fx.shape[0]:  # not drained since it filled: step no further
                return FRAMES_FULL, nbr, pairs, terms
            if icnt[C_OBS] >= obs.shape[0]:
                return OBS_FULL, nbr, pairs, terms
            dt = facc[A_DT]
            # 1-2. half kick, drift, boundary
            if parallel:
                kick_drift_parallel(x, v, f, fd, xb, d2, wd, flag, prm, dt)
                most, bad, kind = first_bad(d2, flag)
                wsum = total(wd) if HAS_DISSIPATION else 0.0
            else:
                most, bad, kind, wsum = kick_drift_serial(x, v, f, fd, xb, d2, wd, flag, prm, dt)
            if HAS_DISSIPATION:
                facc[A_DISS] += wsum
            if bad >= 0:
                icnt[C_FAULT] = ids[bad]
                return kind, nbr, pairs, terms
            moved = False
            # 3. re-feed grains that left through the aperture
            if HAS_REFEED:
                for i in range(n):
                    if flag[i] == 1:
                        ok, du = relocate(i, x, prm, rng, lx, ly)
                        if not ok:
                            icnt[C_FAULT] = ids[i]
                            return FAULT_REFEED, nbr, pairs, terms
                        facc[A_REFEED] += du
                        icnt[C_EXIT] += 1
                        icnt[C_SILO] -= 1
                        moved = True
            # 4. neighbour list
            icnt[C_SINCE] += 1
            rebuild = True
            if icnt[C_SINCE] >= interval:
                icnt[C_BI] += 1
            elif most > prm[P_HS2]:
                icnt[C_BD] += 1
            elif moved:
                icnt[C_BF] += 1
            else:
                rebuild = False
            if rebuild:
                nbr, pairs, terms = relist(x, v, ids, nbr, nnb, pairs, links, terms, prm, icnt)
                xb[:] = x
                icnt[C_SINCE] = 0
            # 5-6. forces at x(n+1), v(n+1/2); second half kick
            compute_forces(x, v, f, fd, pe, dtl, ncl, pairs, icnt[C_PAIRS], links, terms, prm)
            if parallel:
                half_kick_parallel(v, f, fd, wd, dtl, prm, dt)
                wsum = total(wd) if HAS_DISSIPATION else 0.0
            else:
                wsum = half_kick_serial(v, f, fd, wd, dtl, prm, dt)
            if HAS_DISSIPATION:
                facc[A_DISS] += wsum
            lim = reduce_forces(dtl, ncl, prm, icnt)
            # 7. end-of-step effects
            step = icnt[C_STEP] + 1
            if HAS_END:
                first_event = icnt[C_EVENTS] if HAS_EVENTS else 0
                end_of_step(step, x, v, prm, rng, facc, icnt, events)
                if SORT and HAS_EVENTS:
                    for e in range(first_event, icnt[C_EVENTS]):
                        events[e, 1] = ids[int(events[e, 1])]
            # 8. step, time, next dt
            icnt[C_STEP] = step
            if dt < dt0:
                icnt[C_SLOW] += 1
            if HAS_DT_LIMIT:
                new_dt = min(dt0, lim)
                if new_dt != dt:
                    facc[A_TREF] = facc[A_TREF] + (step - icnt[C_TREF]) * dt
                    icnt[C_TREF] = step
                    facc[A_DT] = new_dt
            # 9. KE-jump guard before anything of this step is recorded, then observables
            #    and frames
            status = -1
            do_obs = step % obs_every == 0
            do_frame = step % frame_every == 0
            if prm[P_JUMP] > 0.0 and (do_obs or do_frame):
                ke = kinetic_energy(v)
                if ke > prm[P_JUMP] * max(facc[A_LASTKE], prm[P_FLOOR]):
                    icnt[C_FAULT] = -1
                    return FAULT_KE_JUMP, nbr, pairs, terms
                facc[A_LASTKE] = ke
            if do_obs:
                ke = observe(x, v, pe, prm, icnt, facc, hist, obs)
                if ke / n <= prm[P_STOP]:
                    status = STOP_TEMPERATURE
                elif icnt[C_OBS] == obs.shape[0]:
                    status = OBS_FULL
            if do_frame:
                store_frame(x, v, ids, icnt, facc, fstep, ftime, fx, fv)
                if status < 0 and icnt[C_FRAMES] == fx.shape[0]:
                    status = FRAMES_FULL
            if status >= 0:
                return status, nbr, pairs, terms
        return END, nbr, pairs, terms

    return Kernel(effects=effects, slots=slots, init=init, run_chunk=run_chunk, structure=key,
                  compute_forces=compute_forces, build_list=build_list,
                  sort_and_build=sort_and_build, lay_out=lay_out, terms_width=TERMS_WIDTH)
