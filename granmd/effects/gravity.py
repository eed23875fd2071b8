"""Uniform gravity along −y (silo scenes): F = (0, −g), U = g·y per grain (m = 1)."""

from granmd.jit import jit

from granmd.effects.base import Effect, Observable


class Gravity(Effect):
    name = "gravity"
    params = ("g",)
    observables = (Observable("gravitational_energy", "ε", "Σ g·y_i", "external_potential",
                              budget_sign=+1.0),)

    @staticmethod
    def enabled(scene):
        return scene.silo.enabled

    def parameter_values(self, scene):
        return {"g": scene.silo.gravity}

    def external(self, s, scene):
        I_G = s.prm["g"]

        @jit(inline="always")
        def force(x, y, prm):
            g = prm[I_G]
            return 0.0, -g, g * y

        return force
