"""Stokes drag of a still fluid on every grain: F = −b·v (``[drag] coefficient`` = b > 0; the
low-Reynolds-number drag of a sphere, F = −6πηa·v, G. G. Stokes, Trans. Camb. Phil. Soc. 9, 8
(1851); per unit length of a disk b is the coefficient of the model, not a closed formula).

Applied after the final half kick, exactly over the step: dv/dt = −(b/m_i)·v gives
v ← v·exp(−b·dt/m_i), so a heavier grain slows less. It books the kinetic energy it removes
as ``drag_work``, an energy-budget term, so total_energy + drag_work stays constant to the
integrator's accuracy. The grains' spins feel no drag.
"""

import numpy as np

from granmd.effects.base import Effect, Observable
from granmd.jit import jit


class StokesDrag(Effect):
    name = "drag"
    params = ("drag_coefficient",)
    accumulators = ("drag_work",)
    observables = (Observable("drag_work", "ε", "kinetic energy the fluid's drag removed",
                              "accumulator", budget_sign=+1.0),)

    @staticmethod
    def enabled(scene):
        return scene.drag.coefficient > 0.0

    def parameter_values(self, scene):
        return {"drag_coefficient": scene.drag.coefficient}

    def key(self, scene):
        return (self.name, scene.sized)

    def end_of_step(self, s, scene):
        I_B = s.prm["drag_coefficient"]
        A_DT, A_W = s.accumulator["dt_current"], s.accumulator["drag_work"]
        SIZED = scene.sized  # (one size: every mass is 1, and the mass array is not read)

        @jit(inline="always")
        def drag(step, x, v, mass, prm, state, facc, icnt, events):
            b_dt = prm[I_B] * facc[A_DT]
            removed = 0.0
            for i in range(v.shape[0]):
                m = mass[i] if SIZED else 1.0
                k = np.exp(-b_dt / m)
                before = 0.5 * m * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
                v[i, 0] *= k
                v[i, 1] *= k
                removed += before - 0.5 * m * (v[i, 0] * v[i, 0] + v[i, 1] * v[i, 1])
            facc[A_W] += removed

        return drag
