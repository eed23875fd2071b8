"""Adhesion with a range beyond contact: a linear reversible pull, as MercuryDPM's
``LinearReversibleAdhesiveInteraction`` (``[adhesion] max_force`` > 0; MercuryDPM docs,
Kernel/Interactions/AdhesiveForceInteractions/LinearReversibleAdhesiveInteraction; S. Luding,
Granular Matter 10, 235 (2008), §2.2 for the adhesive branch of contact laws).

For a pair at overlap δ = a_i + a_j − r (n̂ = r_ij/r), with f = ``max_force`` and k =
``stiffness``, a normal force on i along n̂ that pulls (is negative) out to δ = −f/k, a gap of
f/k beyond contact:

    F_a = −f                for δ ≥ 0,
    F_a = −(f + k δ)        for −f/k < δ < 0,
    F_a = 0                 beyond,

with the potential U_a = −f²/2k − f δ (δ ≥ 0), −(f + k δ)²/2k (−f/k < δ < 0), 0 beyond, so
F_a = dU_a/dδ is conservative (reversible: the same path in and out) and U_a is continuous.
It adds to the scene's contact law (``contact.model``); the Coulomb bound of friction and
rolling stays that law's normal force alone (MercuryDPM bounds sliding by the normal force of
its normal interaction). The pull reaches f/k beyond contact: the effect declares that range
(``pair_range``), so the engine lists pairs out to it and evaluates the contact law within
contact only. Walls feel no adhesion (their contact is the law's, within a radius).
"""

from granmd.effects.base import Effect
from granmd.jit import jit


class LinearAdhesion(Effect):
    name = "adhesion"
    params = ("rc", "adhesion_force", "adhesion_stiffness")

    @staticmethod
    def enabled(scene):
        return scene.adhesion.max_force > 0.0

    def parameter_values(self, scene):
        a = scene.adhesion
        return {"rc": scene.cutoff, "adhesion_force": a.max_force,
                "adhesion_stiffness": a.stiffness}

    def pair_range(self, scene) -> float:
        """How far beyond contact the pull acts: f/k (σ)."""
        return scene.adhesion.max_force / scene.adhesion.stiffness

    def pair_term(self, s, scene):
        I_RC, I_F, I_K = s.prm["rc"], s.prm["adhesion_force"], s.prm["adhesion_stiffness"]

        @jit(inline="always")
        def term(dx, dy, r2, dvx, dvy, sij, reff, meff, prm):
            r = r2**0.5
            f = prm[I_F]
            k = prm[I_K]
            delta = sij * prm[I_RC] - r
            if delta >= 0.0:
                fa = -f
                u = -0.5 * f * f / k - f * delta
            elif delta > -f / k:
                fa = -(f + k * delta)
                u = -0.5 * (f + k * delta) ** 2 / k
            else:
                return 0.0, 0.0, 0.0, 0.0, 0.0
            c = fa / r
            return c * dx, c * dy, u, 0.0, 0.0

        return term
