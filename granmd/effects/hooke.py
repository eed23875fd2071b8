"""Hooke contacts: a linear spring and dashpot on the overlap, as LAMMPS ``pair granular``
``hooke`` (``contact.model = "hooke"``).

For a pair of radii a_i, a_j in contact (overlap δ = a_i + a_j − r > 0, n̂ = r_ij/r from j to
i, normal relative velocity v_n = (v_i − v_j)·n̂):

    F_n = k_n δ − γ_n v_n,   U = ½ k_n δ²

along n̂ on i (−F_n n̂ on j). With ``dynamics.restitution`` = e the dashpot is LAMMPS's
``damping coeff_restitution``: γ_n = β(e)·√(m_eff k_n) with the pair's own effective mass
m_eff = m_i m_j/(m_i + m_j) and β(e) = −2 ln e/√(π² + ln² e), so every pair of sizes rebounds
with e at every speed (granmd/contact_numbers.py); otherwise γ_n = ``dynamics.damping`` for
every pair (``damping velocity``). ``contact.limit_damping``: F_n = max(F_n, 0), the dashpot never
pulls (LAMMPS ``limit_damping``; its work is still booked as dissipated). k_n is
``contact.kn`` or the one of ``contact.collision_time``. The Coulomb limit of friction and
rolling is μ|F_n| (LAMMPS's F_n,crit of non-cohesive laws).
"""

import math

from granmd.contact_numbers import hooke_damping_factor, normal_stiffness
from granmd.effects.base import Effect
from granmd.effects.rough_base import has_rough_base
from granmd.jit import jit


class HookeContact(Effect):
    name = "hooke"
    params = ("rc", "kn", "damp_factor", "base_gamma_n")
    dissipative = True
    pair_props = True  # the pair term reads R_eff and m_eff
    coulomb_abs = True  # the Coulomb limit from |F_n| (LAMMPS F_n,crit)

    @staticmethod
    def enabled(scene):
        return scene.contact.model == "hooke"

    def parameter_values(self, scene):
        """k_n; β(e) (0 without a restitution); γ_n of the base pair (β√(½k_n), or the fixed
        ``dynamics.damping``)."""
        d = scene.dynamics
        kn = normal_stiffness(scene)
        beta = hooke_damping_factor(d.restitution) if d.restitution > 0.0 else 0.0
        base = beta * math.sqrt(0.5 * kn) if d.restitution > 0.0 else d.damping
        return {"rc": scene.cutoff, "kn": kn, "damp_factor": beta, "base_gamma_n": base}

    def key(self, scene):
        key = (self.name, scene.dynamics.restitution > 0.0, scene.contact.limit_damping,
               scene.sized)
        return key + (("rough_base",) if has_rough_base(scene) else ())

    def normal_damping(self, s, scene):
        I_KN, I_BETA, I_BASE = s.prm["kn"], s.prm["damp_factor"], s.prm["base_gamma_n"]
        # (a rough base's bumps are partners of m_eff = m_i: granmd/effects/rough_base.py)
        per_pair = scene.dynamics.restitution > 0.0 and (scene.sized or has_rough_base(scene))

        @jit(inline="always")
        def gamma_n(delta, reff, meff, prm):
            """The pair's normal dashpot γ_n."""
            if per_pair:
                return prm[I_BETA] * math.sqrt(meff * prm[I_KN])
            return prm[I_BASE]  # (one size, or a fixed γ_n: the same for every pair)

        return gamma_n

    def pair_term(self, s, scene):
        I_RC, I_KN = s.prm["rc"], s.prm["kn"]
        LIMIT = scene.contact.limit_damping
        gamma_n = self.normal_damping(s, scene)

        @jit(inline="always")
        def term(dx, dy, r2, dvx, dvy, sij, reff, meff, prm):
            r = math.sqrt(r2)
            ir = 1.0 / r
            delta = sij * prm[I_RC] - r
            kn = prm[I_KN]
            fe = kn * delta
            fd = -gamma_n(delta, reff, meff, prm) * (dvx * dx + dvy * dy) * ir
            if LIMIT:
                fd = max(fd, -fe)
            return fe * ir * dx, fe * ir * dy, 0.5 * kn * delta * delta, fd * ir * dx, fd * ir * dy

        return term
