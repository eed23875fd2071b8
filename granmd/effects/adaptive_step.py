"""Adaptive step: the principled form of the seed's "slow time down".

Each step's dt is the smallest of the scene's dt and two limits (re-evaluated every step at
x(n+1), v(n+1/2), applied from step n+1):

* no grain moves more than ``max_move``: dt ≤ max_move / |v_i|;
* every touching pair's stiffness is resolved: with the pair curvature
  U″(r) = 4(156 r⁻¹⁴ − 42 r⁻⁸) and reduced mass ½, ω² = 2U″(r) and dt ≤ η/ω, η = 0.05
  (velocity Verlet is stable for ω·dt < 2; its energy error scales as (ω·dt)², so η = 0.05
  keeps it well below 10⁻³ of the pair's energy, cf. Allen & Tildesley §3.2).

When the danger passes the limits exceed the scene's dt, which returns. The output's ``time`` is
the sum of the steps taken. The engine counts the steps shorter than the scene's dt (``slowed_steps``).
"""

import numpy as np
from granmd.jit import jit

from granmd.effects import Effect

ETA = 0.05


class AdaptiveStep(Effect):
    name = "adaptive_step"
    params = ("max_move",)

    def parameter_values(self, scene):
        return {"max_move": scene.dynamics.max_move}

    def particle_dt_limit(self, s, scene):
        I_MOVE = s.prm["max_move"]

        @jit(inline="always")
        def limit(vx, vy, prm):
            v2 = vx * vx + vy * vy
            if v2 == 0.0:
                return np.inf
            return prm[I_MOVE] / np.sqrt(v2)

        return limit

    def pair_dt_limit(self, s, scene):
        @jit(inline="always")
        def limit(dx, dy, r2, dvx, dvy, prm):
            ir2 = 1.0 / r2
            ir6 = ir2 * ir2 * ir2
            curvature = 4.0 * ir6 * ir2 * (156.0 * ir6 - 42.0)
            if curvature <= 0.0:
                return np.inf
            return ETA / np.sqrt(2.0 * curvature)

        return limit
