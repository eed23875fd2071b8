"""Unclogging: after a clog lasting ``silo.unclog_after``, an air blast kicks the grains over the
aperture.

The experiments on silo clogging break each arch by blowing air through the outlet and count
the grains of the next avalanche (I. Zuriguel, A. Garcimartín, D. Maza, L. A. Pugnaloni,
J. M. Pastor, Phys. Rev. E 71, 051303 (2005); in a 2D silo A. Janda, I. Zuriguel,
A. Garcimartín, L. A. Pugnaloni, D. Maza, EPL 84, 44002 (2008)), so that one long run yields
hundreds of avalanches. Here: the time since the last exit (or since the last blast) grows by
each step's dt; when it reaches ``unclog_after`` the grains whose centres lie within
R = ``unclog_radius``·⟨d⟩ of the aperture's centre (L_x/2, 0) get a random kick, and the clock
starts again (a blast that did not free the outlet is followed by another ``unclog_after`` later).

The kick: each grain i of the k within R draws g_i = (g_x, g_y), two standard normals from the
run's generator (:mod:`granmd.rng`, so a run stays reproducible and resumable bit for bit), and
gets Δv_i = λ·g_i/√m_i with λ = √(2E/Σ_i|g_i|²), E = ``unclog_energy``: the kick itself carries
Σ ½m_i|Δv_i|² = E, an isotropic Gaussian direction and the same mean energy per grain whatever
its mass (as :mod:`granmd.effects.kicks` does). The energy it injects, ΔKE =
Σ ½m_i(|v_i + Δv_i|² − |v_i|²) = E + Σ m_i v_i·Δv_i (≈ E: the grains of a clog are nearly at
rest), is booked exactly as ``unclog_energy_injected`` (budget sign −1, like ``kick_energy``); the
grains' rotation is not touched, so with friction the rotational energy does not change.

Each kicked grain is one event of the log ``unclog`` (step, grain, the ΔKE it received); the
counters ``unclog_blasts`` and ``unclog_kicked`` count the blasts and the grains kicked. Grains
of several sizes: R is in mean diameters ⟨d⟩ (the unit of ``silo.aperture``) and the masses are
read (``scene.sized``); otherwise every mass is 1 and none is read.

A container of walls (``[[sinks]]``, granmd/effects/sinks.py) is unclogged the same way, the
blast centred on its first sink's ``outlet`` (x, y) instead of (L_x/2, 0): the exits are the
grains entering the sinks.
"""

import numpy as np

from granmd import rng as _rng
from granmd.effects.base import Effect, EventLog, Observable
from granmd.jit import jit


class Unclog(Effect):
    name = "unclog"
    params = ("unclog_after", "unclog_radius2", "unclog_energy")
    counters = ("exited", "unclog_blasts", "unclog_kicked")
    accumulators = ("unclog_energy_injected", "unclog_quiet", "unclog_seen")
    observables = (Observable("unclog_energy_injected", "ε",
                              "kinetic energy the unclogging blasts injected", "accumulator",
                              budget_sign=-1.0),
                   Observable("unclog_blasts", "blasts", "unclogging blasts so far", "counter"))
    events = EventLog("unclog", "energy", "a grain kicked by an unclogging blast: the kinetic "
                                          "energy it received (ε)")

    @staticmethod
    def enabled(scene):
        return scene.silo.unclog and (scene.silo.enabled or sink_outlet(scene) is not None)

    def key(self, scene):
        return (self.name,) if scene.silo.enabled else (self.name, sink_outlet(scene))

    def parameter_values(self, scene):
        radius = scene.silo.unclog_radius * scene.cutoff * scene.mean_size
        return {"unclog_after": scene.silo.unclog_after, "unclog_radius2": radius * radius,
                "unclog_energy": scene.silo.unclog_energy}

    def end_of_step(self, s, scene):
        I_AFTER, I_R2, I_E = s.prm["unclog_after"], s.prm["unclog_radius2"], s.prm["unclog_energy"]
        I_LX = s.prm["lx"]
        C_EXIT, C_BLASTS, C_KICKED = (s.counter["exited"], s.counter["unclog_blasts"],
                                      s.counter["unclog_kicked"])
        C_PENDING = s.counter["events_pending"]
        A_E, A_QUIET, A_SEEN = (s.accumulator["unclog_energy_injected"],
                                s.accumulator["unclog_quiet"], s.accumulator["unclog_seen"])
        A_DT = s.accumulator["dt_current"]
        LOG = s.event_log[self.events.name]
        SIZED = scene.sized
        AT_SINK = not scene.silo.enabled
        OX, OY = sink_outlet(scene) if AT_SINK else (0.0, 0.0)

        @jit
        def blast(step, x, v, mass, prm, state, facc, icnt, events):
            n = x.shape[0]
            cx = OX if AT_SINK else 0.5 * prm[I_LX]
            r2 = prm[I_R2]
            near = np.empty(n, np.int64)
            k = 0
            for i in range(n):
                dx = x[i, 0] - cx
                dy = x[i, 1] - OY if AT_SINK else x[i, 1]
                if dx * dx + dy * dy <= r2:
                    near[k] = i
                    k += 1
            icnt[C_BLASTS] += 1
            if k == 0:
                return
            g = np.empty((k, 2))
            total = 0.0
            for j in range(k):
                g[j, 0], g[j, 1] = _rng.normal_pair(state)
                total += g[j, 0] * g[j, 0] + g[j, 1] * g[j, 1]
            lam = np.sqrt(2.0 * prm[I_E] / total) if total > 0.0 else 0.0
            for j in range(k):
                i = near[j]
                m = mass[i] if SIZED else 1.0
                scale = lam / np.sqrt(m) if SIZED else lam
                before = 0.5 * m * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
                v[i, 0] += scale * g[j, 0]
                v[i, 1] += scale * g[j, 1]
                gained = 0.5 * m * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1]) - before
                facc[A_E] += gained
                row = icnt[C_PENDING]
                if row < events.shape[0]:  # (the engine keeps n rows free; this blast logs ≤ n)
                    events[row, 0] = step
                    events[row, 1] = i
                    events[row, 2] = gained
                    events[row, 3] = LOG
                    icnt[C_PENDING] = row + 1
            icnt[C_KICKED] += k

        @jit(inline="always")
        def unclog(step, x, v, mass, prm, state, facc, icnt, events):
            exited = float(icnt[C_EXIT])
            if exited != facc[A_SEEN]:  # an exit this step: the outlet flows
                facc[A_SEEN] = exited
                facc[A_QUIET] = 0.0
                return
            facc[A_QUIET] += facc[A_DT]
            if facc[A_QUIET] >= prm[I_AFTER]:
                facc[A_QUIET] = 0.0
                blast(step, x, v, mass, prm, state, facc, icnt, events)

        return unclog


def sink_outlet(scene):
    """The ``outlet`` (x, y) of the scene's first sink (None: no sink, or none given)."""
    if not scene.sinks or scene.sinks[0].outlet is None:
        return None
    return tuple(float(c) for c in scene.sinks[0].outlet)
