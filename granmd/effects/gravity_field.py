"""Gravity of a scene without a silo (``[gravity]``: ``g``, ``angle`` θ): a uniform field tilted
by θ from −y toward +x, F = m·g(sin θ, −cos θ), U = m·g(y cos θ − x sin θ) — a chute inclined by θ
with its base along x (the frame of LAMMPS ``examples/granular/in.chute``, whose ``fix gravity
1.0 chute 26.0`` tilts gravity the same way; L. E. Silbert et al., Phys. Rev. E 64, 051302
(2001)). A silo keeps its own gravity (granmd/effects/gravity.py, along −y, silo.gravity).

In a box periodic in x a tilted field's potential is not periodic: a grain crossing x = L_x
changes U by m·g·L_x sin θ, so ``gravitational_energy`` jumps there and the energy budget of a
periodic chute is not closed (it is with θ = 0 or walls closing the box in x); the chute analysis
books the jumps from the frames' image counts (granmd/analysis/chute.py)."""

import math

from granmd.effects.base import Effect, Observable
from granmd.jit import jit


class GravityField(Effect):
    name = "gravity_field"
    params = ("gravity_x", "gravity_y")
    observables = (Observable("gravitational_energy", "ε", "Σ m·g(y cos θ − x sin θ)",
                              "external_potential", budget_sign=+1.0),)

    @staticmethod
    def enabled(scene):
        return not scene.silo.enabled and scene.gravity.g > 0.0

    def parameter_values(self, scene):
        g, th = scene.gravity.g, math.radians(scene.gravity.angle)
        return {"gravity_x": g * math.sin(th), "gravity_y": -g * math.cos(th)}

    def external(self, s, scene):
        I_GX, I_GY = s.prm["gravity_x"], s.prm["gravity_y"]

        @jit(inline="always")
        def force(x, y, prm):
            gx = prm[I_GX]
            gy = prm[I_GY]
            return gx, gy, -(gx * x + gy * y)

        return force
