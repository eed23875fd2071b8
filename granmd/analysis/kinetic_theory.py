"""Haff's cooling time of a gas of inelastic hard disks, from kinetic theory, for comparison with
the τ fitted to a run (:mod:`granmd.analysis.cooling`).

Homogeneous cooling of smooth inelastic hard disks (Enskog, Maxwellian velocities, every species
at the one temperature T = mean kinetic energy per grain, which in 2D is kT): a collision of a
pair a, b with normal relative speed g_n loses (1 − e_ab²)μ_ab g_n²/2, and the collisions per
unit area and time with normal speed g_n are c_ab n_a n_b χ_ab d_ab |g_n| (per unit of the
relative-velocity distribution and contact angle; c_ab = ½ for a = b, 1 otherwise). Integrating
over a Maxwellian of relative velocity (variance T/μ_ab per axis) gives

    dT/dt = −(1/n) Σ_{a≤b} c_ab n_a n_b χ_ab d_ab (1 − e_ab²) √(2π/μ_ab) T^{3/2} ≡ −A·T^{3/2},

so T(t) = T0/(1 + t/τ)² with τ = 2/(A√T0) (P. K. Haff, J. Fluid Mech. 134, 401 (1983); for one
size A = (1 − e²) n χ d √(π/m), N. V. Brilliantov & T. Pöschel, *Kinetic Theory of Granular
Gases*, Oxford 2004, ch. 7, at d = 2). The contact value of the pair correlation of a hard-disk
mixture is that of J. T. Jenkins & F. Mancini, J. Appl. Mech. 54, 27 (1987),

    χ_ab = 1/(1 − φ) + (9/16)·φ/(1 − φ)²·(d_a d_b / d_ab)·(M₁/M₂),  M_k = Σ_i x_i d_i^k,

which for one size is Henderson's (1 − 7φ/16)/(1 − φ)² (Mol. Phys. 30, 971 (1975)).

granmd's grains are soft: a WCA contact of σ_ij is given the Barker–Henderson hard-disk diameter
d_ab = s_ab·∫₀^{r_c} [1 − exp(−U_sf(r)/T)] dr (J. A. Barker & D. Henderson, J. Chem. Phys. 47,
4714 (1967)), and a WCA + dashpot contact's e depends on the impact energy (it falls as the
collisions slow, see granmd/restitution/scheme.py), so (1 − e_ab²) is averaged over the collisions'
normal energy in the pair's centre-of-mass frame, E = ½μ_ab g_n², whose energy-loss-weighted
distribution in a Maxwell gas is ∝ E·exp(−E/T): ⟨1 − e²⟩ = ∫(1 − e(Tx)²) x e^{−x} dx
(Gauss–Laguerre, 12 nodes), with e(E) of the scene's head-on pair integrated by the kernel's
scheme (:func:`granmd.restitution.restitution_at`). A(T) then varies with T, and
:meth:`HaffPrediction.temperature` integrates dT/dt = −A(T)T^{3/2}; with e and d fixed that is
Haff's law exactly. Equal temperatures of the species are assumed (their ratio departs from 1 by
a few per cent at e = 0.9).
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import quad
from scipy.special import roots_genlaguerre

from granmd.effects.lj import shifted_force_energy

#: Above this many distinct diameters the sizes are binned into this many species.
MAX_SPECIES = 24


def barker_henderson_diameter(rc: float, temperature: float) -> float:
    """∫₀^{r_c} [1 − exp(−U_sf(r)/T)] dr of the base pair (scale by s_ij for σ_ij = s_ij·σ)."""
    def integrand(r):
        return -math.expm1(-float(shifted_force_energy(r, rc)) / temperature)

    lo = 0.5 * rc  # below, U_sf/T > 4000 at any T of a run: the integrand is 1 to rounding
    return lo + quad(integrand, lo, rc, epsabs=1e-12, epsrel=1e-10, limit=200)[0]


def contact_value(phi: float, da: float, db: float, m1: float, m2: float) -> float:
    """χ_ab of a hard-disk mixture at area fraction φ (Jenkins & Mancini 1987)."""
    dab = 0.5 * (da + db)
    return 1.0 / (1.0 - phi) + 9.0 / 16.0 * phi / (1.0 - phi) ** 2 * (da * db / dab) * (m1 / m2)


class HaffPrediction:
    """Kinetic theory of a cooling gas of inelastic hard disks (see the module text).

    ``restitution(s_ab, mu_ab, energy)`` gives e of a head-on pair of size s_ab = σ_ab/σ and
    reduced mass μ_ab at centre-of-mass ``energy``. :meth:`compute` takes the grains; then
    :meth:`cooling_rate` A(T), :attr:`tau` = 2/(A(T0)√T0) (Haff's τ at the start) and
    :meth:`temperature` T(t) of dT/dt = −A(T)·T^{3/2}. ``species``: (diameter, mass, count)."""

    def __init__(self, restitution, nodes: int = 12):
        self.restitution = restitution
        self.nodes, self.weights = roots_genlaguerre(nodes, 1.0)
        self.tau = self.t0 = math.nan
        self.species: list[tuple[float, float, int]] = []

    def compute(self, diameters, masses, area: float, t0: float, rc: float) -> "HaffPrediction":
        """``diameters`` (σ) and ``masses`` per grain, box ``area``, initial temperature ``t0``,
        base diameter ``rc``; returns self."""
        d, m = np.asarray(diameters, float), np.asarray(masses, float)
        values = np.unique(d)
        if len(values) > MAX_SPECIES:  # bins of equal width; each species at its mean
            edges = np.linspace(d.min(), d.max(), MAX_SPECIES + 1)
            which = np.clip(np.digitize(d, edges) - 1, 0, MAX_SPECIES - 1)
        else:
            which = np.searchsorted(values, d)
        groups = [g for g in (np.flatnonzero(which == k) for k in range(which.max() + 1))
                  if len(g)]
        self.species = [(float(d[g].mean()), float(m[g].mean()), len(g)) for g in groups]
        self.rc, self.n_total, self.area, self.t0 = rc, len(d), area, t0
        self.tau = 2.0 / (self.cooling_rate(t0) * math.sqrt(t0))
        return self

    def area_fraction(self, temperature: float) -> float:
        """Area fraction of the effective hard disks at ``temperature``."""
        bh = barker_henderson_diameter(self.rc, temperature) / self.rc
        return sum(c * math.pi * (s * bh) ** 2 / 4.0 for s, _, c in self.species) / self.area

    def cooling_rate(self, temperature: float) -> float:
        """A(T) of dT/dt = −A·T^{3/2}."""
        bh = barker_henderson_diameter(self.rc, temperature) / self.rc
        x = np.array([c for _, _, c in self.species]) / self.n_total
        hard = np.array([s * bh for s, _, _ in self.species])
        dens = x * self.n_total / self.area
        phi = float(np.sum(dens * math.pi * hard**2 / 4.0))
        m1, m2 = float(np.sum(x * hard)), float(np.sum(x * hard**2))
        total = 0.0
        for a, (da, ma, _) in enumerate(self.species):
            for b in range(a, len(self.species)):
                db, mb, _ = self.species[b]
                mu = ma * mb / (ma + mb)
                sab = 0.5 * (da + db) / self.rc
                loss = sum(w * (1.0 - self.restitution(sab, mu, temperature * e) ** 2)
                           for e, w in zip(self.nodes, self.weights))
                chi = contact_value(phi, hard[a], hard[b], m1, m2)
                c = 0.5 if a == b else 1.0
                total += (c * dens[a] * dens[b] * chi * 0.5 * (hard[a] + hard[b]) * loss
                          * math.sqrt(2.0 * math.pi / mu))
        return total / (self.n_total / self.area)

    def temperature(self, times) -> np.ndarray:
        """T(t) from T0 at t = 0, dT/dt = −A(T)·T^{3/2}, A tabulated on a log grid of T down to
        T0/10⁴ and interpolated in log T (scipy's solve_ivp, rtol 1e-8)."""
        from scipy.integrate import solve_ivp

        grid = np.geomspace(self.t0 * 1e-4, self.t0, 25)
        rates = np.array([self.cooling_rate(t) for t in grid])

        def rhs(_, y):
            t = min(max(y[0], grid[0]), grid[-1])
            return [-np.interp(math.log(t), np.log(grid), rates) * max(y[0], 0.0) ** 1.5]

        times = np.asarray(times, float)
        sol = solve_ivp(rhs, (0.0, float(times.max())), [self.t0], t_eval=times, rtol=1e-8,
                        atol=1e-12 * self.t0)
        return sol.y[0]
