"""Coefficient of restitution of a head-on pair: what a damping γ means, and the γ for an e.

* :mod:`granmd.restitution.scheme` — the collision integrated apart from the engine with the
  kernel's scheme (:func:`restitution`, :func:`restitution_at`) and by scipy
  (:func:`restitution_reference`): what every run prints for ``dynamics.damping``;
* :mod:`granmd.restitution.kernel` — e measured by the engine itself, a two-grain Simulation at
  the scene's dt, cutoff_factor and adaptive setting (:func:`kernel_restitution`), at K evenly
  spaced phases of the step at which contact begins in one run (:func:`kernel_restitution_phases`);
* :mod:`granmd.restitution.choose` — ``dynamics.restitution = e``: the γ whose phase-averaged e
  is the requested one (:func:`choose_gamma`), and the table a run prints (:func:`describe`).
"""

from __future__ import annotations

import math

from granmd.restitution.choose import (
    E_ACCEPT, E_CONVERGED, E_TOLERANCE, GAMMA_SPAN, MAX_PHASES, PHASES, TABLE_FACTORS, Chosen,
    choose_gamma, damping_gamma, fixed_damping, impact_speed, is_chosen, size_pairs)
from granmd.restitution.kernel import (T_MAX, kernel_restitution, kernel_restitution_phases,
                                       pair_scene)
from granmd.restitution.scheme import (MAX_STEPS, restitution, restitution_at,
                                       restitution_reference)


def _scatter(lo: float, hi: float) -> str:
    return f"{lo:.6f}–{hi:.6f}"


def _row_e(e: float, lo: float, hi: float) -> str:
    if math.isnan(e):
        return "—          (the step does not resolve this collision: the run stopped)"
    return f"{e:.6f}   {_scatter(lo, hi)}"


def describe(scene) -> str:
    """Line(s) for the start of a run: what the scene's γ does to a head-on pair; for a
    restitution scene, the γ chosen and a table of the phase-averaged e at TABLE_FACTORS × the
    impact speed, each with its scatter over the phases (min–max)."""
    if scene.dynamics.restitution > 0.0:
        c = choose_gamma(scene)
        lines = [f"restitution: e = {c.restitution:g} at impact speed {c.speed:.6g} (each grain, "
                 f"centre-of-mass frame; relative {2 * c.speed:.6g}) gives γ = {c.gamma:.8g} "
                 f"(the kernel's two-grain run at dt = {c.dt:g}, averaged over {c.phases} "
                 f"phases of the step at which contact begins: e = {c.achieved:.7f}, phases "
                 f"{_scatter(*c.achieved_range)}); a pair of base-size grains",
                 "  speed factor   speed        e          phase min–max"]
        lines += [f"  {f:<12g}   {v:<10.6g}   {_row_e(e, lo, hi)}" for f, v, e, lo, hi in c.table]
        if c.pair_table:
            lines.append("  pair          d1/r_c  d2/r_c  speed factor   e          phase min–max")
            lines += [f"  {name:<12}  {a:<6.4g}  {b:<6.4g}  {f:<12g}   {_row_e(e, lo, hi)}"
                      for name, a, b, f, e, lo, hi in c.pair_table]
        return "\n".join(lines)
    gamma = scene.dynamics.damping
    ke = scene.system.initial_ke
    if ke <= 0.0:
        return "restitution: no initial kinetic energy to collide with"
    e, t = restitution(scene.cutoff, gamma, ke, min(scene.dynamics.dt, 1e-4))
    if gamma == 0.0:
        return f"restitution: γ = 0, elastic collisions (e = {e:.4f})"
    if t < 0:
        return (f"restitution: γ = {gamma:g} is overdamped at KE {ke:g}: a head-on pair does not "
                f"separate (e = 0)")
    return f"restitution: γ = {gamma:g} gives e = {e:.3f} for a head-on pair at KE {ke:g} each"


__all__ = ["restitution", "restitution_at", "restitution_reference", "describe",
           "impact_speed", "pair_scene", "kernel_restitution", "kernel_restitution_phases",
           "Chosen", "choose_gamma", "is_chosen", "damping_gamma", "fixed_damping",
           "size_pairs", "E_ACCEPT", "E_CONVERGED", "E_TOLERANCE", "GAMMA_SPAN", "MAX_PHASES",
           "MAX_STEPS", "PHASES", "T_MAX", "TABLE_FACTORS"]
