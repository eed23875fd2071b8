"""Hertz contacts with Tsuji damping, as LAMMPS ``pair granular`` ``hertz`` with ``damping
tsuji`` (``contact.model = "hertz"``).

For a pair in contact (overlap δ = a_i + a_j − r > 0, contact radius a = √(δ R_eff),
R_eff = a_i a_j/(a_i + a_j), v_n = (v_i − v_j)·n̂, n̂ = r_ij/r):

    F_n = k_n a δ − γ_n v_n,   U = (2/5) k_n a δ²

(Hertz's F ∝ δ^{3/2}, Johnson, *Contact Mechanics*, §4.2; k_n in LAMMPS's units, force per
overlap and contact radius). With ``dynamics.restitution`` = e the dashpot is Tsuji's:
γ_n = √2·α(e)·√(m_eff k_n a) (Tsuji, Tanaka & Ishida, Powder Technol. 71, 239 (1992); α(e) the
polynomial of Marshall, J. Comput. Phys. 228, 1541 (2009), eq. 53, LAMMPS ``damping tsuji``),
which scales with the spring so that e is the same at every speed and for every pair;
otherwise γ_n = ``dynamics.damping`` (``damping velocity``). ``contact.limit_damping``: the
normal force never attracts. δ enters a through max(δ, 0), so the term is finite (and zero)
out of contact. The Coulomb limit of friction and rolling is μ|F_n|.
"""

import math

from granmd.contact_numbers import normal_stiffness, tsuji_damping_factor
from granmd.effects.base import Effect
from granmd.jit import jit


class HertzContact(Effect):
    name = "hertz"
    params = ("rc", "kn", "damp_factor", "fixed_gamma_n")
    dissipative = True
    pair_props = True  # the pair term reads R_eff and m_eff
    coulomb_abs = True  # the Coulomb limit from |F_n| (LAMMPS F_n,crit)

    @staticmethod
    def enabled(scene):
        return scene.contact.model == "hertz"

    def parameter_values(self, scene):
        """k_n; √2·α(e) (0 without a restitution); the fixed γ_n (0 with a restitution)."""
        d = scene.dynamics
        tsuji = d.restitution > 0.0
        return {"rc": scene.cutoff, "kn": normal_stiffness(scene),
                "damp_factor": tsuji_damping_factor(d.restitution) if tsuji else 0.0,
                "fixed_gamma_n": 0.0 if tsuji else d.damping}

    def key(self, scene):
        return (self.name, scene.dynamics.restitution > 0.0, scene.contact.limit_damping)

    def normal_damping(self, s, scene):
        I_KN, I_ALPHA, I_GN = s.prm["kn"], s.prm["damp_factor"], s.prm["fixed_gamma_n"]
        TSUJI = scene.dynamics.restitution > 0.0

        @jit(inline="always")
        def gamma_n(delta, reff, meff, prm):
            """The pair's normal dashpot γ_n at overlap δ."""
            if TSUJI:
                return prm[I_ALPHA] * math.sqrt(meff * prm[I_KN] * math.sqrt(max(delta, 0.0) * reff))
            return prm[I_GN]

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
            ka = prm[I_KN] * math.sqrt(max(delta, 0.0) * reff)  # k_n·a
            fe = ka * delta
            fd = -gamma_n(delta, reff, meff, prm) * (dvx * dx + dvy * dy) * ir
            if LIMIT:
                fd = max(fd, -fe)
            return fe * ir * dx, fe * ir * dy, 0.4 * ka * delta * delta, fd * ir * dx, fd * ir * dy

        return term
