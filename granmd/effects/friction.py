"""Tangential friction with contact history: a Cundall–Strack spring with the Coulomb limit, in
the form of LAMMPS ``pair granular`` ``tangential linear_history`` (P. A. Cundall & O. D. L.
Strack, Géotechnique 29, 47 (1979); LAMMPS docs, pair_style granular; S. Luding, Granular
Matter 10, 235 (2008), eq. 17–18).

For a pair in contact (r < r_c,ij = (d_i + d_j)/2), with n̂ = r_ij/r (from j to i), t̂ = ẑ × n̂ =
(−n_y, n_x), radii a = d/2, the slip velocity of the contact point is

    v_t = (v_i − v_j)·t̂ − (a_i ω_i + a_j ω_j)

(the contact point of i moves with v_i − a_i ω_i t̂, that of j with v_j + a_j ω_j t̂; ω
counter-clockwise positive). The displacement ξ along t̂ is the contact's history: ξ ← ξ + v_t·dt,
then F_t = −k_t ξ − γ_t v_t; when |F_t| > μ|F_n| (F_n the pair's repulsive normal force, LJ plus
normal damping, clipped at 0) the contact slides: F_t → μ|F_n|·sign(F_t) and ξ is reset to
−(F_t + γ_t v_t)/k_t, the displacement the spring and dashpot of the limit need. The force on i
is F_t t̂, on j −F_t t̂; the torques are τ_i = −l_i F_t and τ_j = −l_j F_t with the lever arms
l = a − δ/2 to the middle of the overlap δ = r_c,ij − r (LAMMPS's ``dist_to_contact``: l_i + l_j
= r, so the pair's torques and forces conserve angular momentum exactly). In 2D the tangent plane
is the line t̂, so the history is one number kept along t̂ as the pair turns: the rotation into
the new tangent plane LAMMPS applies to its 3-D history vector is exact here.

History is per contact: created at 0 when a pair comes into contact, dropped when it separates,
and kept across neighbour-list rebuilds, sorting, re-feeds and checkpoints
(:mod:`granmd.engine.contacts`). The work of the tangential forces and torques is booked in each
half kick as ``friction_work``; the rotation itself is the engine's (``fix nve/sphere disc``).

Defaults: k_t = κ/(1 + κ)·U″(r_min) with κ = ``inertia_factor`` and r_min the closest approach of
the head-on pair of base grains at the scene's impact speed (``dynamics.restitution_speed``):
with the tangential mass of a disk contact κ/(1 + κ) of the normal one, the tangential and normal
contact periods match (κ = 2/5, spheres: the classic k_t = 2/7·k_n); γ_t = γ/2. With hooke or
hertz contacts (``contact.model``) the Coulomb bound is μ|F_n| (LAMMPS F_n,crit), k_t = κ/(1 + κ)·k_n
and γ_t = ½·γ_n of each pair (LAMMPS ``tangential linear_history k_t 0.5 μ``);
``friction.model = "mindlin"`` (hertz): the spring k_t·a, a = √(δR_eff) the contact radius, as
LAMMPS ``tangential mindlin`` (R. D. Mindlin, J. Appl. Mech. 16, 259 (1949)), the Coulomb reset
then −(F_t + γ_t v_t)/(k_t a).
"""

import math

from granmd.effects.base import Effect
from granmd.jit import jit


@jit(inline="always")
def stick_or_slide(vt, fn, xi, dt, kt, inv_kt, gt, mu):
    """One contact's step: ξ ← ξ + v_t·dt, F_t = −k_t ξ − γ_t v_t, capped at μ|F_n| with ξ reset
    to −(F_t + γ_t v_t)/k_t (LAMMPS linear_history; a capped force with ξ = 0 is 0); returns
    (F_t, ξ). Written as selects, not branches: whether a contact slides is close to a coin
    toss in a dense flow (a branch on it cost 50 ns per grain-step at N = 65 536)."""
    xi = xi + vt * dt
    f = -kt * xi - gt * vt
    limit = mu * fn
    capped = math.copysign(limit, f)
    slide = abs(f) > limit
    held = xi != 0.0
    xi_slide = -(capped + gt * vt) * inv_kt
    f = (capped if held else 0.0) if slide else f
    xi = xi_slide if slide and held else xi
    return f, xi


def normal_stiffness(scene) -> float:
    """The base pair's normal stiffness: k_n of hooke and hertz (contact_numbers), or U″ of the
    WCA + shift at the closest approach of a head-on impact at ``restitution.impact_speed``
    (centre-of-mass energy u², reduced mass ½)."""
    from granmd import resolution
    from granmd.contact_numbers import impact_relative_speed
    from granmd.contact_numbers import normal_stiffness as granular_stiffness

    if scene.contact.model != "wca":
        return granular_stiffness(scene)
    u = 0.5 * impact_relative_speed(scene)
    energy = u * u  # ½·μ·(2u)² with μ = ½
    r = resolution.closest_approach(max(energy, 1e-12), scene.cutoff)
    return resolution.curvature(r)


def friction_numbers(scene) -> dict[str, float]:
    """μ, k_t and γ_t of ``scene`` (the automatic defaults resolved; with hooke or hertz an
    automatic γ_t is half of each pair's own normal dashpot, resolved per contact, and the
    number here is 0)."""
    fr = scene.friction
    kappa = fr.inertia_factor
    kt = fr.kt if fr.kt != "auto" else kappa / (1.0 + kappa) * normal_stiffness(scene)
    if fr.gamma_t != "auto":
        gamma_t = fr.gamma_t
    elif scene.contact.model == "wca":
        gamma_t = 0.5 * scene.dynamics.damping  # (a restitution is resolved to it first)
    else:
        gamma_t = 0.0
    return {"mu": fr.mu, "kt": float(kt), "gamma_t": float(gamma_t)}


class TangentialFriction(Effect):
    name = "friction"
    params = ("mu", "kt", "inv_kt", "gamma_t")
    rotates = True
    #: per contact: the tangential displacement ξ along t̂ (unchanged when the pair's grains
    #: change order: its slip velocity is the same either way)
    contact_state = (("xi", 1.0),)

    @staticmethod
    def enabled(scene):
        return scene.friction.enabled

    def parameter_values(self, scene):
        out = friction_numbers(scene)
        return {**out, "inv_kt": 1.0 / out["kt"]}

    def key(self, scene):
        return (self.name, scene.friction.model, pair_gamma_t(scene))

    def tangential(self, s, scene):
        I_MU, I_KT, I_IKT, I_GT = s.prm["mu"], s.prm["kt"], s.prm["inv_kt"], s.prm["gamma_t"]
        PAIR_GT, MINDLIN = pair_gamma_t(scene), scene.friction.model == "mindlin"

        @jit(inline="always")
        def term(vt, fn, xi, dt, gamma_n, a, prm):
            """(F_t along t̂ on i, the contact's new ξ), from the slip velocity, the Coulomb
            bound's F_n, the history, the pair's normal dashpot γ_n and its contact radius a."""
            gt = 0.5 * gamma_n if PAIR_GT else prm[I_GT]
            if MINDLIN:
                kt = prm[I_KT] * a
                return stick_or_slide(vt, fn, xi, dt, kt, 1.0 / kt, gt, prm[I_MU])
            return stick_or_slide(vt, fn, xi, dt, prm[I_KT], prm[I_IKT], gt, prm[I_MU])

        return term


def pair_gamma_t(scene) -> bool:
    """Whether γ_t is half of each pair's own normal dashpot (hooke or hertz with an automatic
    γ_t: LAMMPS's x_γ,t = 0.5) rather than one number."""
    return scene.contact.model != "wca" and scene.friction.gamma_t == "auto"
