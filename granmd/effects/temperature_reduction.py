"""Artificial temperature reduction (seed safeguard): a grain whose kinetic energy exceeds
ke_factor·initial_ke is slowed, direction kept, to the speed of a grain with KE initial_ke:
v → v·√(initial_ke / KE).

Each event (step, grain, KE before) is logged and the energy removed is accumulated for the
energy budget.
"""

import numpy as np
from granmd.jit import jit

from granmd.effects import Effect


class TemperatureReduction(Effect):
    name = "temperature_reduction"
    params = ("ke_limit", "ke_target")
    counters = ("temperature_reductions", "events_pending")
    accumulators = ("safeguard_energy",)

    def parameter_values(self, scene):
        ke0 = scene.system.initial_ke
        return {"ke_limit": scene.safeguards.ke_factor * ke0, "ke_target": ke0}

    def end_of_step(self, s, scene):
        I_LIM, I_TGT = s.prm["ke_limit"], s.prm["ke_target"]
        C_N = s.counter["temperature_reductions"]
        C_PENDING = s.counter["events_pending"]
        A_E = s.accumulator["safeguard_energy"]

        @jit(inline="always")
        def reduce(step, x, v, prm, state, facc, icnt, events):
            lim = prm[I_LIM]
            tgt = prm[I_TGT]
            for i in range(v.shape[0]):
                ke = 0.5 * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
                if ke > lim:
                    scale = np.sqrt(tgt / ke)
                    v[i, 0] *= scale
                    v[i, 1] *= scale
                    facc[A_E] += ke - tgt
                    k = icnt[C_PENDING]  # the engine drains the log before it can overflow
                    events[k, 0] = step
                    events[k, 1] = i
                    events[k, 2] = ke
                    icnt[C_PENDING] += 1
                    icnt[C_N] += 1

        return reduce
