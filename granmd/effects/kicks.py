"""Random kicks: every step one grain, chosen uniformly, gets a fresh Maxwellian velocity.

v_x, v_y ~ N(0, desired_ke) by Box–Muller on the run's own generator, so a kicked grain's mean
kinetic energy is ½·2·desired_ke = desired_ke. The seed says the kicked grain is "forced to take
the value Desired KE" and that it gets "anything from 0 up to Desired KE"; a Maxwellian draw at
that temperature reconciles both (its KE is exponential with mean desired_ke). The energy each
kick injects, ΔKE = ½|v_new|² − ½|v_old|², is accumulated for the energy budget.
"""

import numpy as np
from granmd.jit import jit

from granmd import rng as _rng
from granmd.effects.base import Effect, Observable


class RandomKicks(Effect):
    name = "kicks"
    params = ("kick_sigma",)
    counters = ("kicks",)
    accumulators = ("kick_energy",)
    observables = (Observable("kick_energy", "ε", "energy injected by the kicks",
                              "accumulator", budget_sign=-1.0),)

    @staticmethod
    def enabled(scene):
        return scene.kicks.enabled

    def parameter_values(self, scene):
        return {"kick_sigma": np.sqrt(scene.kicks.desired_ke)}

    def end_of_step(self, s, scene):
        I_SIG = s.prm["kick_sigma"]
        C_KICKS = s.counter["kicks"]
        A_E = s.accumulator["kick_energy"]

        @jit(inline="always")
        def kick(step, x, v, prm, state, facc, icnt, events):
            i = _rng.below(state, x.shape[0])
            gx, gy = _rng.normal_pair(state)
            sig = prm[I_SIG]
            old = 0.5 * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
            v[i, 0] = sig * gx
            v[i, 1] = sig * gy
            facc[A_E] += 0.5 * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1]) - old
            icnt[C_KICKS] += 1

        return kick
