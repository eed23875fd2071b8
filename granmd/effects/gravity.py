"""Uniform gravity along −y (silo scenes): F = (0, −g), U = g·y per grain (m = 1)."""

from granmd.jit import jit

from granmd.effects import Effect


class Gravity(Effect):
    name = "gravity"
    params = ("g",)

    def parameter_values(self, scene):
        return {"g": scene.silo.gravity}

    def external(self, s, scene):
        I_G = s.prm["g"]

        @jit(inline="always")
        def force(x, y, prm):
            g = prm[I_G]
            return 0.0, -g, g * y

        return force
