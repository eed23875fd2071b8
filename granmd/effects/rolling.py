"""Rolling resistance: a spring–dashpot–slider on the relative rolling of two grains in
contact, as LAMMPS ``pair granular`` ``rolling sds`` (``friction.rolling_mu`` > 0, with
``friction.enabled``; Luding, Granular Matter 10, 235 (2008), §2.4; the rolling velocity of
Wang et al., Particuology 23, 49 (2015), eq. 31).

In 2D the rolling velocity of a contact is v_r = R_eff(ω_i − ω_j) along t̂ = ẑ × n̂, R_eff =
a_i a_j/(a_i + a_j). Its history ψ (the rolling displacement, kept per contact beside the
tangential ξ) grows by v_r·dt; the rolling force F_r = −k_r ψ − γ_r v_r is capped at μ_r|F_n|
(|F_n| the pair's normal force), the history then reset to −(F_r + γ_r v_r)/k_r — the same
stick-or-slide rule as the tangential spring (granmd/effects/friction.py). F_r moves no
centre: it acts as the torques +R_eff F_r on i and −R_eff F_r on j, so it brakes the relative
rolling and its work is booked with the torques' (``friction_work``). Created at contact,
dropped at separation, carried across rebuilds, sorting and checkpoints with the contact.
"""

from granmd.effects.base import Effect
from granmd.effects.friction import stick_or_slide
from granmd.jit import jit


class RollingResistance(Effect):
    name = "rolling"
    params = ("rolling_mu", "rolling_kr", "inv_rolling_kr", "rolling_gamma")
    #: per contact: the rolling displacement ψ along t̂ (its sign flips when the pair's grains
    #: change order: R_eff(ω_i − ω_j) along t̂ does)
    contact_state = (("psi", -1.0),)

    @staticmethod
    def enabled(scene):
        return scene.friction.enabled and scene.friction.rolling_mu > 0.0

    def parameter_values(self, scene):
        fr = scene.friction
        return {"rolling_mu": fr.rolling_mu, "rolling_kr": fr.rolling_kr,
                "inv_rolling_kr": 1.0 / fr.rolling_kr, "rolling_gamma": fr.rolling_gamma}

    def rolling(self, s, scene):
        I_MU, I_KR, I_IKR, I_GR = (s.prm["rolling_mu"], s.prm["rolling_kr"],
                                   s.prm["inv_rolling_kr"], s.prm["rolling_gamma"])

        @jit(inline="always")
        def term(vrl, fn, psi, dt, gamma_n, prm):
            """(F_r along t̂, the contact's new ψ) from the rolling velocity R_eff(ω_i − ω_j)."""
            return stick_or_slide(vrl, fn, psi, dt, prm[I_KR], prm[I_IKR], prm[I_GR], prm[I_MU])

        return term
