"""Rolling resistance at the ``[[walls]]``: where the scene's grains have rolling resistance
(``friction.rolling_mu`` > 0, granmd/effects/rolling.py, LAMMPS ``rolling sds``), a grain's
contact with a wall gets it too, with the wall's own Coulomb limit μ_r,w (``rolling_friction``
of the wall; default the grains' ``friction.rolling_mu``) and the grains' k_r and γ_r.

The wall is a body of infinite radius, as LAMMPS ``fix wall/gran`` treats it (its
``GranularModel::check_contact``: radj = 0, so R_eff = a, the grain's radius): a grain of
radius a spinning at ω against a wall whose points turn at Ω_w (its ``angular_velocity``; 0 for
the other motions) rolls with

    v_r = R_eff (ω − Ω_w) = a (ω − Ω_w)   along t̂ = ẑ × n̂

(Wang et al., Particuology 23, 49 (2015), eq. 31; LAMMPS ``granular_model.cpp``: v_r = R_eff
(ω_i − ω_j) × n̂, ω_j the wall's). Its history ψ (per grain and wall contact, beside the
tangential ξ of granmd/effects/geometry_walls.py) grows by v_r·dt; F_r = −k_r ψ − γ_r v_r is
capped at μ_r,w F_n with ψ reset (the stick-or-slide rule of granmd/effects/friction.py), and
acts on the grain as the torque +R_eff F_r = a F_r only (LAMMPS: R_eff n̂ × F_r).

Where granmd differs from LAMMPS: LAMMPS ``fix wall/gran`` takes ω_j = 0 for every wall, moving
or not (``model->omegaj = w0``), so a grain carried round a rotating drum in rigid rotation
(ω = Ω_w) would feel a rolling torque; granmd takes the wall's own spin, as LAMMPS's surface
walls do (``fix surface/global``: ``omegaj = omegasurf``), so rigid co-rotation is free of it.
A circle is treated as flat (R_eff = a); LAMMPS ``fix wall/gran/region`` gives a curved
region's radius of curvature R_c as radj (R_eff = a R_c/(a + R_c)), which differs by a/R_c:
1.5 % in configs/drum.toml.

Energy: the torque's work on the grain's spin is booked with the torques' (``friction_work``);
against a turning wall the reaction torque −a F_r does work at Ω_w on the wall, so the power
a F_r Ω_w is booked into ``wall_work`` and moved into ``friction_work``, which then holds what
the rolling contact dissipates, −a F_r (ω − Ω_w) (granmd/effects/geometry_walls.py's booking).

History: each of a grain's four wall-contact slots gets a ψ column after the tangential ξ's and
the wall power's (``wxi``: 2·SLOTS + 3 + SLOTS columns), created at 0 at contact, dropped at
separation, sorted and saved with the grains.
"""

from __future__ import annotations

from granmd.effects.base import Effect
from granmd.effects.friction import stick_or_slide
from granmd.jit import jit

#: As granmd/effects/geometry_walls.py: wall contacts kept per grain, and the columns before ψ's.
SLOTS = 4
PSI0 = 2 * SLOTS + 3


def wall_rolling(scene) -> bool:
    """Whether ``scene``'s wall contacts have rolling resistance (walls and rolling grains)."""
    return bool(scene.walls) and scene.friction.enabled and scene.friction.rolling_mu > 0.0


def wall_rolling_mu(scene) -> list[float]:
    """μ_r,w of each wall: its ``rolling_friction``, or the grains' ``friction.rolling_mu``."""
    mu = scene.friction.rolling_mu
    return [mu if w.rolling_friction is None else w.rolling_friction for w in scene.walls]


class WallRolling(Effect):
    """Declares the wider wall history; the term is compiled into the walls' contact loop
    (granmd/effects/geometry_walls.py) through :func:`make_wall_rolling`."""

    name = "wall_rolling"
    body_history_width = PSI0 + SLOTS

    @staticmethod
    def enabled(scene):
        return wall_rolling(scene)


def make_wall_rolling(s):
    """``term(a, w, om_w, fn, psi, dt, mu_r, prm) -> (torque a F_r on the grain, new ψ)``, with
    the grains' k_r and γ_r (granmd/effects/rolling.py's numbers)."""
    I_KR, I_IKR, I_GR = s.prm["rolling_kr"], s.prm["inv_rolling_kr"], s.prm["rolling_gamma"]

    @jit(inline="always")
    def term(a, w, om_w, fn, psi, dt, mu_r, prm):
        fr, psi = stick_or_slide(a * (w - om_w), fn, psi, dt, prm[I_KR], prm[I_IKR], prm[I_GR],
                                 mu_r)
        return a * fr, psi

    return term


__all__ = ["PSI0", "WallRolling", "make_wall_rolling", "wall_rolling", "wall_rolling_mu"]
