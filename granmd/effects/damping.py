"""Viscous damping between touching grains (r < r_c).

F_i = −γ((v_i − v_j)·r̂_ij) r̂_ij: a dashpot along the line of centres, dissipating the power
γ((v_i − v_j)·r̂_ij)² per pair; the engine books the work it does in each half kick. Evaluated with x(n+1) and the half-step velocity v(n+1/2), the
order of LAMMPS ``fix nve`` with ``pair_style dpd/ext/tstat`` at T = 0 (which is this force).
γ is ``dynamics.damping``, or the one chosen for ``dynamics.restitution``
(:func:`granmd.restitution.damping_gamma`, put in its place by :func:`granmd.derived.resolve`
before the kernel is built); the same γ for every pair of sizes (one
``dpd/ext/tstat`` γ for all type pairs), acting within each pair's contact distance.
"""

from granmd.jit import jit

from granmd.effects.base import Effect


class PairDamping(Effect):
    name = "damping"
    params = ("gamma",)
    dissipative = True

    @staticmethod
    def enabled(scene):
        return scene.contact.model == "wca" and (scene.dynamics.damping > 0.0
                                                 or scene.dynamics.restitution > 0.0)

    def parameter_values(self, scene):
        return {"gamma": scene.dynamics.damping}  # (a restitution is resolved to it first)

    def pair_term(self, s, scene):
        I_GAMMA = s.prm["gamma"]

        @jit(inline="always")
        def term(dx, dy, r2, dvx, dvy, sij, reff, meff, prm):
            gamma = prm[I_GAMMA]
            inv_r2 = 1.0 / r2
            vr = dvx * dx + dvy * dy  # (v_ij · r_ij)
            c = -gamma * vr * inv_r2  # force = c·r_ij = −γ (v_ij·r̂) r̂
            return 0.0, 0.0, 0.0, c * dx, c * dy

        return term
