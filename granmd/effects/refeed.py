"""Re-feed: a grain that left through the aperture is put back at a free spot near the top.

Random x in a band of height r_c below the ceiling, up to ``tries`` attempts a band; when a band
is full, the next band down. A spot is free when no other grain is within r_c (checked against
every grain, so the new grain never overlaps). The grain keeps its velocity, as the seed moved
it "as it would have with periodic boundaries". The energy the move adds,
ΔU = m·g·(y_new − y_old) − Σ_j U_ij(old), is booked as ``refeed_energy`` (the new spot has no
pair energy); ``exited`` counts the exits. Grains of several sizes: the spot must be free for
that grain — no centre closer than the pair's contact distance (d_i + d_j)/2 — its margin from
the walls is its own radius, and the bands are as high as the largest contact distance. The silo count drops by one per exit, as in the seed; its slope is the flow rate.

Every exit is an event of the log ``exit`` (``/granmd/events/exit``): the step of the exit, the
grain (original index) and its ``x`` where it crossed the floor (σ, box coordinates; the
aperture is centred at L_x/2), so the analysis has the time of each exit
(:mod:`granmd.analysis.clogging`). The relocate hook gets no event log, so it notes each exit
(its x and the grain's new position) in a stash of accumulators, and the end-of-step hook of the
same step logs the stashed exits, naming each grain by finding the one at its new position (the
grains may have been reordered in memory by the list build in between; positions do not change
until the next drift). The stash holds STASH exits a step — at dt = 10⁻³ the widest aperture of
configs/beverloo-sweep.toml lets out ≈ 0.016 grains a step; an exit beyond it, or one logged
into a full event buffer, is counted in ``exits_unlogged`` (reported by the run's summary; the
analysis refuses exit times with unlogged exits).
"""

from granmd.jit import jit

from granmd import rng as _rng
from granmd.effects.base import Effect, EventLog, Observable

TRIES_PER_BAND = 64
#: Exits a step the stash keeps for the exit log (see the module docstring).
STASH = 16
_STASH_SLOTS = tuple(f"exit_stash_{k}_{what}" for k in range(STASH) for what in ("x", "nx", "ny"))


class Refeed(Effect):
    name = "refeed"
    params = ("rc", "rc2", "g")
    counters = ("exited", "silo_count", "exits_unlogged")
    accumulators = ("refeed_energy", "exit_stash_count") + _STASH_SLOTS
    observables = (
        Observable("refeed_energy", "ε", "energy the re-feeds added", "accumulator",
                   budget_sign=-1.0),
        Observable("silo_count", "grains", "grains in the silo minus the initial number",
                   "counter"),
        Observable("exited", "grains", "grains that left through the aperture", "counter"),
    )
    events = EventLog("exit", "x", "a grain left through the aperture: its x at the floor (σ)")

    @staticmethod
    def enabled(scene):
        return scene.silo.enabled

    def parameter_values(self, scene):
        return {"rc": scene.cutoff, "rc2": scene.cutoff**2, "g": scene.silo.gravity}

    def relocate(self, s, scene, pair_energy):
        I_RC, I_RC2, I_G = s.prm["rc"], s.prm["rc2"], s.prm["g"]
        C_EXIT, C_SILO = s.counter["exited"], s.counter["silo_count"]
        A_E = s.accumulator["refeed_energy"]
        A_NS, A_S0 = _stash_slots(s)
        C_LOST = s.counter["exits_unlogged"]
        SIZED = scene.sized

        @jit(inline="always")
        def contact2(size, i, j, rc, rc2):
            """The squared contact distance of pair i, j (r_c² for one size)."""
            if SIZED:
                c = 0.5 * (size[i] + size[j]) * rc
                return c * c
            return rc2

        @jit
        def relocate(i, x, size, mass, prm, state, lx, ly, facc, icnt):
            n = x.shape[0]
            rc = prm[I_RC]
            rc2 = prm[I_RC2]
            margin = 0.5 * rc * size[i] if SIZED else 0.5 * rc
            band_height = rc
            if SIZED:
                most = 0.0
                for j in range(n):
                    most = max(most, size[j])
                band_height = 0.5 * (size[i] + most) * rc
            xi, yi = x[i, 0], x[i, 1]
            u_old = 0.0
            for j in range(n):  # (pair_energy is 0 beyond the pair terms' reach)
                if j != i:
                    dx = xi - x[j, 0]
                    dy = yi - x[j, 1]
                    r2 = dx * dx + dy * dy
                    sij = 0.5 * (size[i] + size[j]) if SIZED else 1.0
                    ai = 0.5 * rc * (size[i] if SIZED else 1.0)
                    aj = 0.5 * rc * (size[j] if SIZED else 1.0)
                    meff = mass[i] * mass[j] / (mass[i] + mass[j]) if SIZED else 0.5
                    u_old += pair_energy(dx, dy, r2, sij, ai * aj / (ai + aj), meff, prm)
            top = ly - margin
            band = 0
            while top - band * band_height > margin:
                hi = top - band * band_height
                lo = max(hi - band_height, margin)
                for _ in range(TRIES_PER_BAND):
                    nx = margin + (lx - 2.0 * margin) * _rng.uniform(state)
                    ny = lo + (hi - lo) * _rng.uniform(state)
                    free = True
                    for j in range(n):
                        if j != i:
                            dx = nx - x[j, 0]
                            dy = ny - x[j, 1]
                            if dx * dx + dy * dy < contact2(size, i, j, rc, rc2):
                                free = False
                                break
                    if free:
                        x[i, 0] = nx
                        x[i, 1] = ny
                        m = mass[i] if SIZED else 1.0
                        facc[A_E] += m * prm[I_G] * (ny - yi) - u_old
                        icnt[C_EXIT] += 1
                        icnt[C_SILO] -= 1
                        k = int(facc[A_NS])
                        if k < STASH:
                            facc[A_S0 + 3 * k] = xi
                            facc[A_S0 + 3 * k + 1] = nx
                            facc[A_S0 + 3 * k + 2] = ny
                            facc[A_NS] = k + 1
                        else:
                            icnt[C_LOST] += 1
                        return True
                band += 1
            return False

        return relocate

    def end_of_step(self, s, scene):
        A_NS, A_S0 = _stash_slots(s)
        C_LOST = s.counter["exits_unlogged"]
        C_PENDING = s.counter["events_pending"]
        LOG = s.event_log[self.events.name]

        @jit(inline="always")
        def log_exits(step, x, v, mass, prm, state, facc, icnt, events):
            k = int(facc[A_NS])
            if k == 0:
                return
            for e in range(k):
                nx = facc[A_S0 + 3 * e + 1]
                ny = facc[A_S0 + 3 * e + 2]
                grain = -1
                for i in range(x.shape[0]):
                    if x[i, 0] == nx and x[i, 1] == ny:
                        grain = i
                        break
                row = icnt[C_PENDING]
                if grain < 0 or row >= events.shape[0]:
                    icnt[C_LOST] += 1
                    continue
                events[row, 0] = step
                events[row, 1] = grain
                events[row, 2] = facc[A_S0 + 3 * e]
                events[row, 3] = LOG
                icnt[C_PENDING] = row + 1
            facc[A_NS] = 0.0

        return log_exits


def _stash_slots(s):
    """The accumulator slots of the stash's count and of its first entry (the entries follow
    it, three slots each: x at the exit, new x, new y)."""
    first = s.accumulator[_STASH_SLOTS[0]]
    if [s.accumulator[name] for name in _STASH_SLOTS] != list(range(first, first + 3 * STASH)):
        raise AssertionError("the exit stash's accumulators are not contiguous")
    return s.accumulator["exit_stash_count"], first
