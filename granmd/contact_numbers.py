"""The numbers of the Hooke and Hertz contact laws, derived from the scene before a kernel is
built: the damping factors that give a coefficient of restitution e, k_n from a collision time,
the collision time a stiffness gives, and the per-pair effective radius and mass.

A pair of radii a_i, a_j and masses m_i, m_j has R_eff = a_i a_j/(a_i + a_j) and
m_eff = m_i m_j/(m_i + m_j) (LAMMPS ``pair granular``); δ = a_i + a_j − r is its overlap.

- Hooke, ``damping coeff_restitution`` (LAMMPS ``gran_sub_mod_damping.cpp``): the dashpot
  γ_n = β(e)·√(m_eff k_n), β(e) = −2 ln e/√(π² + ln² e), makes the linear spring–dashpot a
  damped oscillator whose half period ends with the velocity reversed and scaled by e, for
  every speed and every pair (the pair's own m_eff enters γ_n).
- Hertz, ``damping tsuji`` (Tsuji, Tanaka & Ishida, Powder Technol. 71, 239 (1992); the
  polynomial of Marshall, J. Comput. Phys. 228, 1541 (2009), eq. 53, as LAMMPS has it): the
  dashpot γ_n = √2·α(e)·√(m_eff k_n a), a = √(δ R_eff) the contact radius; with the force
  k_n a δ that scales as the spring does, so e is again the same at every speed.
- Collision time of hooke (MercuryDPM ``setCollisionTimeAndRestitutionCoefficient``): the damped
  half period t_c = π/√(k_n/m_eff − (γ_n/2m_eff)²), so k_n = m_eff(π² + ln² e)/t_c² for a
  restitution e, or k_n = m_eff(π²/t_c² + γ_n²/4m_eff²) for a dashpot γ_n.
- Collision time of hertz, elastic (Johnson, *Contact Mechanics*, §11.4): m_eff δ̈ = −K δ^{3/2},
  K = k_n √R_eff, at relative speed v turns at δ_m = (5 m_eff v²/4K)^{2/5} after
  t_c = 2·I·δ_m/v, I = ∫₀¹ (1 − x^{5/2})^{-1/2} dx = 1.4716….
"""

from __future__ import annotations

import math

from scipy.integrate import quad

#: ∫₀¹ (1 − x^{5/2})^{-1/2} dx: a Hertzian collision lasts 2·HERTZ_TIME·δ_m/v.
HERTZ_TIME = quad(lambda x: (1.0 - x**2.5) ** -0.5, 0.0, 1.0)[0]
#: Fewest steps a collision may last (refused below: the scheme no longer resolves it).
MIN_COLLISION_STEPS = 20


def hooke_damping_factor(e: float) -> float:
    """β(e) = −2 ln e/√(π² + ln² e): γ_n = β·√(m_eff k_n) gives restitution e (0 for e = 1)."""
    if e >= 1.0:
        return 0.0
    le = math.log(e)
    return -2.0 * le / math.sqrt(math.pi**2 + le * le)


def tsuji_damping_factor(e: float) -> float:
    """√2·α(e), Tsuji's damping coefficient from e (Marshall 2009, eq. 53, times √2 for the
    effective-mass convention, as LAMMPS ``damping tsuji``)."""
    alpha = (1.2728 - 4.2783 * e + 11.087 * e**2 - 22.348 * e**3 + 27.467 * e**4
             - 18.022 * e**5 + 4.8218 * e**6)
    return math.sqrt(2.0) * alpha


def base_pair(scene) -> tuple[float, float]:
    """(R_eff, m_eff) of two base grains: d = r_c, m = 1."""
    return 0.25 * scene.cutoff, 0.5


def hooke_stiffness(t_c: float, meff: float, e: float = 0.0, gamma: float = 0.0) -> float:
    """k_n whose damped half period is ``t_c`` for a pair of mass ``meff``: with a restitution
    ``e`` > 0, or with a dashpot ``gamma``."""
    if e > 0.0:
        le = math.log(e)
        return meff * (math.pi**2 + le * le) / t_c**2
    return meff * ((math.pi / t_c) ** 2 + (gamma / (2.0 * meff)) ** 2)


def hooke_collision_time(kn: float, meff: float, gamma_n: float) -> float:
    """The damped half period π/√(k_n/m_eff − (γ_n/2m_eff)²) (inf when overdamped)."""
    w2 = kn / meff - (gamma_n / (2.0 * meff)) ** 2
    return math.pi / math.sqrt(w2) if w2 > 0.0 else math.inf


def hertz_stiffness(t_c: float, meff: float, reff: float, v_rel: float) -> float:
    """k_n whose elastic collision at relative speed ``v_rel`` lasts ``t_c``."""
    delta_m = t_c * v_rel / (2.0 * HERTZ_TIME)
    big_k = 1.25 * meff * v_rel**2 / delta_m**2.5
    return big_k / math.sqrt(reff)


def hertz_collision_time(kn: float, meff: float, reff: float, v_rel: float) -> float:
    """The elastic Hertz collision time at relative speed ``v_rel``."""
    big_k = kn * math.sqrt(reff)
    delta_m = (1.25 * meff * v_rel**2 / big_k) ** 0.4
    return 2.0 * HERTZ_TIME * delta_m / v_rel


def impact_relative_speed(scene) -> float:
    """2u, u = ``dynamics.restitution_speed`` or √(2·initial_ke) (restitution.impact_speed)."""
    u = scene.dynamics.restitution_speed
    return 2.0 * (u if u > 0.0 else math.sqrt(2.0 * scene.system.initial_ke))


def normal_stiffness(scene) -> float:
    """k_n of a hooke or hertz scene: ``contact.kn``, or the one of ``contact.collision_time``
    for the pair of base grains."""
    c, d = scene.contact, scene.dynamics
    if c.kn != "auto":
        return float(c.kn)
    reff, meff = base_pair(scene)
    if c.model == "hooke":
        return hooke_stiffness(c.collision_time, meff, d.restitution, d.damping)
    v = impact_relative_speed(scene)
    if v <= 0.0:
        from granmd.errors import ConfigError

        raise ConfigError("contact.kn = \"auto\" with hertz needs an impact speed: set "
                          "dynamics.restitution_speed > 0 or contact.kn")
    return hertz_stiffness(c.collision_time, meff, reff, v)


def shortest_collision_time(scene, smallest: float, lightest: float) -> tuple[float, str]:
    """(t_c, which pair) of the scene's quickest collision: the pair of its smallest and
    lightest grains (d = ``smallest``·r_c, m = ``lightest``), hertz at the impact speed."""
    kn = normal_stiffness(scene)
    meff = 0.5 * lightest
    reff = 0.25 * scene.cutoff * smallest
    d = scene.dynamics
    if scene.contact.model == "hooke":
        gamma = (hooke_damping_factor(d.restitution) * math.sqrt(meff * kn)
                 if d.restitution > 0.0 else d.damping)
        return hooke_collision_time(kn, meff, gamma), "at any speed"
    v = impact_relative_speed(scene)
    if v <= 0.0:  # (no impact speed: a Hertz collision's time is not set by the scene)
        return math.inf, "at no impact speed"
    return hertz_collision_time(kn, meff, reff, v), f"at relative speed {v:.4g}"


def record(scene) -> dict:
    """Attributes of the output's ``/granmd/contact`` (granmd.io.layout): the law and its
    resolved numbers."""
    d = scene.dynamics
    reff, meff = base_pair(scene)
    kn = normal_stiffness(scene)
    out = {"model": scene.contact.model, "kn": kn, "restitution": d.restitution,
           "limit_damping": int(scene.contact.limit_damping)}
    if scene.contact.model == "hooke":
        gamma = hooke_damping_factor(d.restitution) * math.sqrt(meff * kn) \
            if d.restitution > 0.0 else d.damping
        out.update(damping="coeff_restitution" if d.restitution > 0.0 else "velocity",
                   base_gamma_n=gamma, base_collision_time=hooke_collision_time(kn, meff, gamma))
    else:
        v = impact_relative_speed(scene)
        out.update(damping="tsuji" if d.restitution > 0.0 else "velocity",
                   tsuji_factor=tsuji_damping_factor(d.restitution) if d.restitution else 0.0,
                   impact_relative_speed=v,
                   base_collision_time=hertz_collision_time(kn, meff, reff, v) if v > 0 else 0.0)
    return out


def describe(scene) -> str:
    """The line a hooke or hertz run starts with: the law, k_n, the dashpot and the base pair's
    collision time in steps."""
    rec = record(scene)
    d = scene.dynamics
    t_c = rec["base_collision_time"]
    law = ("F_n = k_n·δ − γ_n·v_n" if rec["model"] == "hooke" else "F_n = k_n·a·δ − γ_n·v_n")
    if d.restitution > 0.0:
        damp = (f"e = {d.restitution:g} for every pair and speed ("
                f"{'γ_n = β(e)·√(m_eff·k_n)' if rec['model'] == 'hooke' else 'Tsuji: γ_n = √2·α(e)·√(m_eff·k_n·a)'})")
    else:
        damp = f"a fixed dashpot γ_n = {d.damping:g} (dynamics.damping)"
    when = "" if rec["model"] == "hooke" else f" at relative speed {rec['impact_relative_speed']:.4g}"
    lasts = (f"; two base grains collide for {t_c:.4g} τ{when} ({t_c / d.dt:.4g} steps)"
             if t_c > 0.0 else "")
    return (f"contact: {rec['model']}, {law}, k_n = {rec['kn']:.6g}; {damp}"
            f"{'; limit_damping' if scene.contact.limit_damping else ''}{lasts}")
