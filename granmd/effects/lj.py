"""Shifted-force Lennard-Jones repulsion between grains closer than r_c.

U(r) = 4(r⁻¹² − r⁻⁶) (ε = σ = 1), and below the cutoff r_c = cutoff_factor·2^(1/6)
U_sf(r) = U(r) − U(r_c) − (r − r_c)U′(r_c), F_sf(r) = −U′(r) + U′(r_c),
continuous in energy and force at r_c (Allen & Tildesley, *Computer Simulation of Liquids*,
2nd ed., §5.2.3). At cutoff_factor 1, U′(r_c) = 0 and U_sf is the WCA potential; that case is
compiled without the linear term and without a square root.

Grains of several sizes: pair i, j has σ_ij = s_ij·σ, s_ij = (d_i + d_j)/(2r_c), and
U_ij(r) = U_sf(r/s_ij) with the cutoff s_ij·r_c (ε the same for every pair, the Lorentz rule
for σ as LAMMPS ``pair_coeff`` with per-type σ_ij and cutoffs): the force on i is
24(σ_ij/r)⁶(2(σ_ij/r)⁶ − 1)/r²·r_ij − F′(r_c)/(s_ij r)·r_ij. With s_ij = 1 every factor is
exactly 1, so one size gives the single-size arithmetic bit for bit.
"""

import numpy as np
from granmd.jit import jit

from granmd.effects.base import Effect


def lj_energy(r):
    """Plain LJ U(r) = 4(r⁻¹² − r⁻⁶)."""
    return 4.0 * (r**-12 - r**-6)


def lj_force(r):
    """Plain LJ radial force −U′(r) = 24(2r⁻¹³ − r⁻⁷)."""
    return 24.0 * (2.0 * r**-13 - r**-7)


def shifted_force_energy(r, rc):
    """U_sf(r) for r < r_c (numpy, for tests and references)."""
    r = np.asarray(r, dtype=float)
    return np.where(r < rc, lj_energy(r) - lj_energy(rc) + (r - rc) * lj_force(rc), 0.0)


def shifted_force_force(r, rc):
    """F_sf(r) = −dU_sf/dr for r < r_c (numpy)."""
    r = np.asarray(r, dtype=float)
    return np.where(r < rc, lj_force(r) - lj_force(rc), 0.0)


class ShiftedForceLJ(Effect):
    name = "lj"
    params = ("rc", "u_rc", "f_rc")

    @staticmethod
    def enabled(scene):
        return scene.contact.model == "wca"

    def parameter_values(self, scene):
        rc = scene.cutoff
        return {"rc": rc, "u_rc": lj_energy(rc), "f_rc": lj_force(rc)}

    def key(self, scene):
        return (self.name, scene.system.cutoff_factor == 1.0)

    def pair_term(self, s, scene):
        wca = scene.system.cutoff_factor == 1.0
        I_RC, I_URC, I_FRC = s.prm["rc"], s.prm["u_rc"], s.prm["f_rc"]

        if wca:

            @jit(inline="always")
            def term(dx, dy, r2, dvx, dvy, sij, reff, meff, prm):
                s2 = sij * sij
                ir2 = s2 / r2  # (σ_ij/r)²
                ir6 = ir2 * ir2 * ir2
                f_over_r = 24.0 * ir6 * (2.0 * ir6 - 1.0) * ir2 / s2
                u = 4.0 * ir6 * (ir6 - 1.0) - prm[I_URC]
                return f_over_r * dx, f_over_r * dy, u, 0.0, 0.0

        else:

            @jit(inline="always")
            def term(dx, dy, r2, dvx, dvy, sij, reff, meff, prm):
                s2 = sij * sij
                ir2 = s2 / r2
                ir6 = ir2 * ir2 * ir2
                r = np.sqrt(r2)
                f_rc = prm[I_FRC] / sij  # F′ at the pair's cutoff
                f_over_r = 24.0 * ir6 * (2.0 * ir6 - 1.0) * ir2 / s2 - f_rc / r
                u = 4.0 * ir6 * (ir6 - 1.0) - prm[I_URC] + (r - prm[I_RC] * sij) * f_rc
                return f_over_r * dx, f_over_r * dy, u, 0.0, 0.0

        return term
