"""Sinks and sources (``[[sinks]]``, ``[[sources]]``): a grain whose centre enters a sink is fed
back at a free spot of the sink's source — the silo's aperture and re-feed
(granmd/effects/refeed.py) for a container of any walls.

Detection: after the drift (the ``wall`` hook) a centre inside a sink's rectangle or circle
(borders included) leaves; the sinks are tested in their order.

Re-feed (the ``relocate`` hook): up to TRIES random spots, uniform in the source's rectangle,
from the run's generator (:mod:`granmd.rng`: reproducible and resumable bit for bit). A spot is
free for grain i when no other grain's centre is within the pair's contact distance
(d_i + d_j)/2 (checked against every grain, so the new grain never overlaps) and no wall's point
within its radius d_i/2 (checked against every wall). None free: the run stops with "no free
spot to re-feed a grain". The grain keeps its velocity and spin, or leaves with the source's
``velocity`` (set at the end of the step, its spin kept); its contacts' and wall contacts'
histories are dropped (granmd/engine/loop.py). In a periodic box the jump of a re-fed grain is
counted as an image crossing when it is longer than half the box, as any step across an edge.

Energy: the move changes the total energy by ΔE = U_g(new) − U_g(old) + Σ_j [U_ij(new) −
U_ij(old)] − U_wall(old) (U_g = −m g·x of ``[gravity]``, granmd/effects/gravity_field.py; the
pair terms beyond contact, if any, at the new spot too; the wall potential, half the mirror
pair's energy as in granmd/effects/geometry_walls.py, is 0 at the free spot), plus
½m(|v_src|² − |v|²) where the source sets the velocity; ΔE is booked as ``refeed_energy``
(budget sign −1, as the silo's re-feed), so the budget closes across re-feeds.

Exits: ``exited`` counts them, ``silo_count`` (the grains in the container minus the initial
number) drops by one each — its slope is the flow rate (granmd/analysis/flow.py) — and each is
an event of the log ``exit`` (step, grain, its x when it entered the sink), logged at the end of
the step through a stash of accumulators as the silo's re-feed does (its module docstring);
an exit beyond STASH in one step is counted in ``exits_unlogged`` and keeps its own velocity.
"""

from __future__ import annotations

import math

from granmd import rng as _rng
from granmd.config.openings import MAX_OPENINGS
from granmd.effects import wall_shapes as ws
from granmd.effects.base import Effect, EventLog, Observable
from granmd.jit import jit

#: Random spots tried in a source before the re-feed gives up.
TRIES = 4096
#: Exits a step the stash keeps for the exit log and the source's velocity.
STASH = 16
SINK_COLS = ("kind", "a", "b", "c", "d", "source")
SOURCE_COLS = ("x0", "y0", "x1", "y1", "set_v", "vx", "vy")
_SINK_SLOTS = tuple(f"sink{k}_{c}" for k in range(MAX_OPENINGS) for c in SINK_COLS)
_SOURCE_SLOTS = tuple(f"source{k}_{c}" for k in range(MAX_OPENINGS) for c in SOURCE_COLS)
_STASH_SLOTS = tuple(f"sink_stash_{k}_{what}" for k in range(STASH)
                     for what in ("x", "nx", "ny", "src"))
RECTANGLE, CIRCLE = 0.0, 1.0


class Sinks(Effect):
    name = "sinks"
    params = ("rc", "rc2", "gravity_x", "gravity_y") + _SINK_SLOTS + _SOURCE_SLOTS
    counters = ("exited", "silo_count", "exits_unlogged")
    accumulators = ("refeed_energy", "sink_stash_count") + _STASH_SLOTS
    observables = (
        Observable("refeed_energy", "ε", "energy the re-feeds added", "accumulator",
                   budget_sign=-1.0),
        Observable("silo_count", "grains", "grains in the container minus the initial number",
                   "counter"),
        Observable("exited", "grains", "grains that entered a sink", "counter"),
    )
    events = EventLog("exit", "x", "a grain entered a sink: its x there (σ)")

    @staticmethod
    def enabled(scene):
        return bool(scene.sinks)

    def key(self, scene):
        from granmd.config.geometry import wall_partners

        return (self.name, len(scene.sinks), len(scene.sources), scene.sized,
                ws.kinds(scene.walls), tuple(w.inside for w in scene.walls),
                tuple(wall_partners(scene.walls)))

    def parameter_values(self, scene):
        g, th = scene.gravity.g, math.radians(scene.gravity.angle)
        out = {"rc": scene.cutoff, "rc2": scene.cutoff**2, "gravity_x": g * math.sin(th),
               "gravity_y": -g * math.cos(th)}
        out.update(dict.fromkeys(_SINK_SLOTS + _SOURCE_SLOTS, 0.0))
        for k, sink in enumerate(scene.sinks):
            if sink.kind == "rectangle":
                row = (RECTANGLE, *sink.region)
            else:
                row = (CIRCLE, *sink.center, sink.radius**2, 0.0)
            out.update({f"sink{k}_{c}": float(v) for c, v in zip(SINK_COLS, (*row, sink.source))})
        for k, src in enumerate(scene.sources):
            v = src.velocity or (0.0, 0.0)
            row = (*src.region, 1.0 if src.velocity is not None else 0.0, *v)
            out.update({f"source{k}_{c}": float(x) for c, x in zip(SOURCE_COLS, row)})
        return out

    def wall(self, s, scene):
        NS, S0 = len(scene.sinks), _first(s.prm, _SINK_SLOTS)

        @jit(inline="always")
        def into_sink(x, y, vx, vy, prm, lx, ly, dt, fy):
            return x, y, vx, vy, which_sink(NS, S0, x, y, prm) >= 0

        return into_sink

    def relocate(self, s, scene, pair_energy):
        return _make_relocate(s, scene, pair_energy)

    def end_of_step(self, s, scene):
        A_NS, A_S0 = s.accumulator["sink_stash_count"], _first(s.accumulator, _STASH_SLOTS)
        A_E = s.accumulator["refeed_energy"]
        Q0 = _first(s.prm, _SOURCE_SLOTS)
        NQ = len(SOURCE_COLS)
        C_LOST, C_PENDING = s.counter["exits_unlogged"], s.counter["events_pending"]
        LOG = s.event_log[self.events.name]
        SIZED = scene.sized

        @jit(inline="always")
        def log_exits(step, x, v, mass, prm, state, facc, icnt, events):
            k = int(facc[A_NS])
            if k == 0:
                return
            for e in range(k):
                nx = facc[A_S0 + 4 * e + 1]
                ny = facc[A_S0 + 4 * e + 2]
                grain = -1
                for i in range(x.shape[0]):
                    if x[i, 0] == nx and x[i, 1] == ny:
                        grain = i
                        break
                if grain < 0:
                    icnt[C_LOST] += 1
                    continue
                q = Q0 + NQ * int(facc[A_S0 + 4 * e + 3])
                if prm[q + 4] != 0.0:  # the source's velocity
                    m = mass[grain] if SIZED else 1.0
                    vx, vy = prm[q + 5], prm[q + 6]
                    facc[A_E] += 0.5 * m * (vx * vx + vy * vy - v[grain, 0] ** 2
                                            - v[grain, 1] ** 2)
                    v[grain, 0] = vx
                    v[grain, 1] = vy
                row = icnt[C_PENDING]
                if row >= events.shape[0]:
                    icnt[C_LOST] += 1
                    continue
                events[row, 0] = step
                events[row, 1] = grain
                events[row, 2] = facc[A_S0 + 4 * e]
                events[row, 3] = LOG
                icnt[C_PENDING] = row + 1
            facc[A_NS] = 0.0

        return log_exits


@jit(inline="always")
def which_sink(ns, s0, x, y, prm):
    """The index of the first sink whose region holds (x, y) (−1: none)."""
    for k in range(ns):
        r = s0 + 6 * k
        if prm[r] == RECTANGLE:
            if prm[r + 1] <= x <= prm[r + 3] and prm[r + 2] <= y <= prm[r + 4]:
                return k
        elif (x - prm[r + 1]) ** 2 + (y - prm[r + 2]) ** 2 <= prm[r + 3]:
            return k
    return -1


def _first(table: dict, names) -> int:
    """The slot of ``names[0]``, the others following it contiguously (checked)."""
    first = table[names[0]]
    if [table[n] for n in names] != list(range(first, first + len(names))):
        raise AssertionError(f"the slots {names[0]}… are not contiguous")
    return first


def _make_relocate(s, scene, pair_energy):
    """The relocate hook (see the module docstring)."""
    from granmd.effects.sinks_walls import make_wall_energy

    NS, S0 = len(scene.sinks), _first(s.prm, _SINK_SLOTS)
    Q0, NQ = _first(s.prm, _SOURCE_SLOTS), len(SOURCE_COLS)
    I_RC, I_RC2, I_GX, I_GY = s.prm["rc"], s.prm["rc2"], s.prm["gravity_x"], s.prm["gravity_y"]
    C_EXIT, C_SILO, C_LOST = s.counter["exited"], s.counter["silo_count"], s.counter["exits_unlogged"]
    A_E, A_NS = s.accumulator["refeed_energy"], s.accumulator["sink_stash_count"]
    A_S0 = _first(s.accumulator, _STASH_SLOTS)
    SIZED = scene.sized
    wall_energy, wall_near = make_wall_energy(s, scene, pair_energy)

    @jit(inline="always")
    def pairs_energy(i, px, py, x, size, mass, prm):
        """Σ_j U_ij of grain i were it at (px, py)."""
        u = 0.0
        rc = prm[I_RC]
        for j in range(x.shape[0]):
            if j != i:
                dx = px - x[j, 0]
                dy = py - x[j, 1]
                sij = 0.5 * (size[i] + size[j]) if SIZED else 1.0
                ai = 0.5 * rc * (size[i] if SIZED else 1.0)
                aj = 0.5 * rc * (size[j] if SIZED else 1.0)
                meff = mass[i] * mass[j] / (mass[i] + mass[j]) if SIZED else 0.5
                u += pair_energy(dx, dy, dx * dx + dy * dy, sij, ai * aj / (ai + aj), meff, prm)
        return u

    @jit(inline="always")
    def free(i, px, py, x, size, prm):
        rc = prm[I_RC]
        for j in range(x.shape[0]):
            if j != i:
                dx = px - x[j, 0]
                dy = py - x[j, 1]
                c2 = (0.5 * (size[i] + size[j]) * rc) ** 2 if SIZED else prm[I_RC2]
                if dx * dx + dy * dy < c2:
                    return False
        return True

    @jit
    def relocate(i, x, size, mass, prm, state, lx, ly, facc, icnt):
        xi, yi = x[i, 0], x[i, 1]
        k = which_sink(NS, S0, xi, yi, prm)
        src = int(prm[S0 + 6 * k + 5]) if k >= 0 else 0
        q = Q0 + NQ * src
        si = size[i] if SIZED else 1.0
        m = mass[i] if SIZED else 1.0
        a = 0.5 * prm[I_RC] * si
        gx, gy = prm[I_GX], prm[I_GY]
        u_old = (pairs_energy(i, xi, yi, x, size, mass, prm) + wall_energy(xi, yi, a, si, m, prm)
                 - m * (gx * xi + gy * yi))
        for _ in range(TRIES):
            nx = prm[q] + (prm[q + 2] - prm[q]) * _rng.uniform(state)
            ny = prm[q + 1] + (prm[q + 3] - prm[q + 1]) * _rng.uniform(state)
            if not free(i, nx, ny, x, size, prm) or wall_near(nx, ny, a, prm):
                continue
            u_new = pairs_energy(i, nx, ny, x, size, mass, prm) - m * (gx * nx + gy * ny)
            x[i, 0] = nx
            x[i, 1] = ny
            facc[A_E] += u_new - u_old
            icnt[C_EXIT] += 1
            icnt[C_SILO] -= 1
            e = int(facc[A_NS])
            if e < STASH:
                facc[A_S0 + 4 * e] = xi
                facc[A_S0 + 4 * e + 1] = nx
                facc[A_S0 + 4 * e + 2] = ny
                facc[A_S0 + 4 * e + 3] = src
                facc[A_NS] = e + 1
            else:
                icnt[C_LOST] += 1
            return True
        return False

    return relocate
