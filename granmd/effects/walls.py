"""Silo walls: the sides x = 0, x = Lx, the ceiling y = Ly and the floor y = 0 with an aperture.

Grain centres reflect elastically (speed and energy kept), as the seed treated grains as point
masses against walls: x → −x, v_x → −v_x at x = 0, and likewise at each wall. The aperture is the
part |x − Lx/2| ≤ w/2 of the floor, w = aperture·r_c; a centre crossing y = 0 there leaves the
silo (``exited``) and is handed to the re-feed effect.
"""

from granmd.jit import jit

from granmd.effects import Effect


class SiloWalls(Effect):
    name = "walls"
    params = ("aperture_half_width",)

    def parameter_values(self, scene):
        return {"aperture_half_width": 0.5 * scene.silo.aperture * scene.cutoff}

    def wall(self, s, scene):
        I_HALF = s.prm["aperture_half_width"]

        @jit(inline="always")
        def reflect(x, y, vx, vy, prm, lx, ly):
            if x < 0.0:
                x = -x
                vx = -vx
            elif x > lx:
                x = 2.0 * lx - x
                vx = -vx
            if y > ly:
                y = 2.0 * ly - y
                vy = -vy
            elif y < 0.0:
                if abs(x - 0.5 * lx) <= prm[I_HALF]:
                    return x, y, vx, vy, True
                y = -y
                vy = -vy
            return x, y, vx, vy, False

        return reflect
