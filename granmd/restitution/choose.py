"""Restitution as an input (``dynamics.restitution = e``): the γ that gives it, phase-averaged.

γ is the damping with which a head-on pair of grains, each approaching at the speed
u = ``dynamics.restitution_speed`` in the pair's centre-of-mass frame (relative speed 2u; default
u = √(2·initial_ke), a grain of mass 1 with the scene's initial kinetic energy), separates with
e = ṙ_out/|ṙ_in| averaged over where in a step the contact begins — the normal coefficient of
restitution of LAMMPS ``pair granular`` (``damping coeff_restitution``) and of MercuryDPM's
``setStiffnessAndRestitutionCoefficient``, there for a linear spring, here measured for the
WCA + dashpot contact by the engine itself (:func:`~granmd.restitution.kernel_restitution_phases`:
the pair started at K ≥ PHASES evenly spaced phases of the step, at the scene's dt,
cutoff_factor and adaptive setting). γ is found by bisection on log γ (:func:`choose_gamma`).

Each phase's e(γ) decreases with γ, with small jumps (≈ 2γ·dt·e) where the step on which the
pair leaves r_c changes; the phases jump at different γ, so their average falls in K jumps of
≈ 1/K that size and is, to within them, continuous. The search checks both on the values it
measures: e must not rise with γ, and where the bisection closes on a jump wider than
2·E_ACCEPT, or the average over 2K phases differs from the K phases' by more than E_CONVERGED
at the γ found, K is doubled (up to MAX_PHASES) and the search done again, so every target
between the scheme's extremes (the phase-averaged e at the largest stable γ and at γ → 0) is
met, by a K-phase average that is the phase average.

Grains of several sizes: γ is chosen on the pair of base-size grains (d = r_c, m = 1) and is the
same for every pair; e of a WCA + dashpot contact depends on the pair's size and mass (its
contact time scales as σ_ij·√μ while γ stays), so the report adds e of small–small, small–large
and large–large pairs (bidisperse: d = r_c and size_ratio·r_c; uniform: min and max; lognormal:
the 5 % and 95 % quantiles), each at the same relative speed 2u and the three speed factors,
phase-averaged the same way.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from granmd.restitution.kernel import kernel_restitution_phases

#: The bisection stops when the phase-averaged e is this close to the requested value (or γ's
#: bracket has shrunk to rounding).
E_TOLERANCE = 1e-7
#: The phase-averaged e is the requested one to within this, or K is doubled.
E_ACCEPT = 1e-4
#: A measured rise of e with γ larger than this is refused (rounding is ~1e-15).
E_RISE = 1e-7
#: The K phases' average and the 2K phases' (K more, in between) agree to this at the γ
#: chosen, or K is doubled: the average is then the phase average to well within E_ACCEPT.
E_CONVERGED = 2.5e-5
#: Phases of the step at which contact begins, at least (the search doubles it where needed).
#: Measured at the default scene (dt = 10⁻³, e = 0.5-0.95): 16 phases' average is within
#: 1.2·10⁻⁴ of 4 096 phases', 64 phases' within 3.2·10⁻⁵; one phase's e jumps once a step.
PHASES = 64
#: Most phases: a jump of one phase's e is ≤ 2γ·dt·e ≤ e/3 (γ·dt ≤ 1/6), so K = 4096 leaves
#: jumps of the average ≤ 8·10⁻⁵ < 2·E_ACCEPT.
MAX_PHASES = 4096
#: The smallest γ tried, relative to the largest (the explicit damping's stability limit).
GAMMA_SPAN = 1e-12
#: Speeds of the report's table, in units of the impact speed.
TABLE_FACTORS = (0.25, 1.0, 4.0)


def impact_speed(scene) -> float:
    """u: each grain's speed in the pair's centre-of-mass frame (relative speed 2u):
    ``dynamics.restitution_speed``, or √(2·initial_ke) when that is 0."""
    u = scene.dynamics.restitution_speed
    return u if u > 0.0 else math.sqrt(2.0 * scene.system.initial_ke)


def _stats(e: np.ndarray) -> tuple[float, float, float]:
    """(mean, min, max) of e over the phases (NaN: the run stopped, the step does not resolve
    that collision)."""
    return float(e.mean()), float(e.min()), float(e.max())


@dataclass(frozen=True)
class Chosen:
    """The γ chosen for ``restitution`` at impact ``speed``, and what it gives: ``achieved``
    (phase-averaged e) and its phase scatter ``achieved_range`` (min, max over the phases),
    ``table`` rows (speed factor, speed, e, e_min, e_max), ``reachable`` = (e at the largest
    stable γ, e at γ → 0), all averaged over ``phases`` phases; ``seconds``: the search's time."""

    restitution: float
    speed: float
    gamma: float
    achieved: float
    dt: float
    table: tuple
    reachable: tuple
    pair_table: tuple = ()  # (pair, d₁/r_c, d₂/r_c, speed factor, e, e_min, e_max)
    phases: int = PHASES
    achieved_range: tuple = ()
    runs: int = 0
    seconds: float = 0.0

    def record(self) -> dict:
        """Attributes of the output's ``/granmd/restitution`` (granmd.io.layout)."""
        out = {"restitution": self.restitution, "achieved": self.achieved,
               "achieved_min": self.achieved_range[0], "achieved_max": self.achieved_range[1],
               "phases": self.phases, "speed": self.speed, "relative_speed": 2.0 * self.speed,
               "gamma": self.gamma, "dt": self.dt,
               "table_speed_factor": [r[0] for r in self.table],
               "table_speed": [r[1] for r in self.table], "table_e": [r[2] for r in self.table],
               "table_e_min": [r[3] for r in self.table],
               "table_e_max": [r[4] for r in self.table],
               "reachable_min": self.reachable[0], "reachable_max": self.reachable[1],
               "method": (f"bisection on log γ of the phase-averaged e of the kernel's two-grain "
                          f"head-on run: the mean over {self.phases} starts k/{self.phases} of "
                          f"one step's travel apart from contact (one Simulation of "
                          f"{2 * self.phases} grains); *_min, *_max: the phases' extremes"),
               "pairs": "base-size grains (d = r_c, m = 1)"}
        if self.pair_table:
            out.update({"pair_name": [r[0] for r in self.pair_table],
                        "pair_size_1": [r[1] for r in self.pair_table],
                        "pair_size_2": [r[2] for r in self.pair_table],
                        "pair_speed_factor": [r[3] for r in self.pair_table],
                        "pair_e": [r[4] for r in self.pair_table],
                        "pair_e_min": [r[5] for r in self.pair_table],
                        "pair_e_max": [r[6] for r in self.pair_table]})
        return out


_CHOSEN: dict = {}


def _key(scene) -> tuple:
    d = scene.dynamics
    return (d.restitution, impact_speed(scene), d.dt, scene.system.cutoff_factor, d.adaptive,
            d.max_move if d.adaptive else 0.0, size_pairs(scene), scene.grains.mass)


def size_pairs(scene) -> tuple:
    """(name, d₁/r_c, d₂/r_c) of the pairs whose e the report shows: none for one size."""
    g = scene.grains
    if g.dispersity == "bidisperse":
        small, large = 1.0, g.size_ratio
    elif g.dispersity == "uniform":
        small, large = g.min, g.max
    elif g.dispersity == "lognormal":
        s = math.sqrt(math.log1p(g.spread**2))
        small, large = math.exp(-0.5 * s * s - 1.645 * s), math.exp(-0.5 * s * s + 1.645 * s)
    else:
        return ()
    return (("small-small", small, small), ("small-large", small, large),
            ("large-large", large, large))


def is_chosen(scene) -> bool:
    """Whether :func:`choose_gamma` has already searched for ``scene`` in this process."""
    return _key(scene) in _CHOSEN


def choose_gamma(scene, notice=None) -> Chosen:
    """γ with which the kernel's head-on pair at :func:`impact_speed` separates with the
    phase-averaged e = ``dynamics.restitution`` (to E_ACCEPT), once per (e, speed, dt, cutoff,
    adaptive, sizes) in a process. γ lies between 0 and the explicit damping's stability limit
    MAX_GAMMA_DT/dt; a restitution outside what that range gives is refused (ConfigError) with
    the range. ``notice``: the compile notice of the two-grain runs (it speaks only when one
    compiles: the first, and the first of several sizes)."""
    key = _key(scene)
    if key not in _CHOSEN:
        _CHOSEN[key] = _search(scene, notice)
    return _CHOSEN[key]


class _Measure:
    """The phase-averaged e(γ) at K phases, checked to fall with γ; counts the kernel runs."""

    def __init__(self, scene, notice):
        self.scene, self.notice, self.runs = scene, notice, 0
        self.phases = PHASES
        self.seen: dict = {}  # γ → e over the phases, at self.phases

    def __call__(self, gamma: float) -> float:
        from granmd.errors import ConfigError

        if gamma not in self.seen:
            self.seen[gamma] = kernel_restitution_phases(
                self.scene, gamma, impact_speed(self.scene), self.phases, notice=self.notice)
            self.runs += 1
        ordered = sorted((g, float(e.mean())) for g, e in self.seen.items())
        for a, b in zip(ordered, ordered[1:]):
            if b[1] > a[1] + E_RISE:
                d = self.scene.dynamics
                raise ConfigError(
                    f"dynamics.restitution = {d.restitution:g}: the scheme's phase-averaged e "
                    f"rises with γ at dt = {d.dt:g} (e({a[0]:.6g}) = {a[1]:.7f} < "
                    f"e({b[0]:.6g}) = {b[1]:.7f}), so no unique γ: a smaller dynamics.dt, or "
                    f"set dynamics.damping")
        return float(self.seen[gamma].mean())

    def double(self, gamma: float, finer: np.ndarray) -> None:
        """Twice the phases from here on; ``finer``: e at ``gamma`` over them, measured."""
        self.phases *= 2
        self.seen = {gamma: finer}


def _bisect(e_of, target: float, g_max: float, e_stiff: float, refuse):
    """(γ, e) closest to ``target`` found by bisection on log γ, and the bracket's (e_lo, e_hi):
    e(lo) > target ≥ e(hi)."""
    lo, hi, e_lo, e_hi = None, g_max, None, e_stiff
    g = g_max
    while lo is None:
        g *= 0.1
        if g < g_max * GAMMA_SPAN:
            refuse(f"closer to e(γ → 0) than γ ≥ {g_max * GAMMA_SPAN:.3g} resolves")
        e = e_of(g)
        if e > target:
            lo, e_lo = g, e
        else:
            hi, e_hi = g, e
    best = (hi, e_hi) if abs(e_hi - target) < abs(e_lo - target) else (lo, e_lo)
    while abs(best[1] - target) > E_TOLERANCE and hi / lo - 1.0 > 1e-14:
        mid = math.sqrt(lo * hi)
        e = e_of(mid)
        if e > target:
            lo, e_lo = mid, e
        else:
            hi, e_hi = mid, e
        if abs(e - target) < abs(best[1] - target):
            best = (mid, e)
    return best, (e_lo, e_hi)


def _search(scene, notice=None) -> Chosen:
    from granmd.config import MAX_GAMMA_DT
    from granmd.errors import ConfigError, GranmdError

    t0 = time.perf_counter()
    target, u, dt = scene.dynamics.restitution, impact_speed(scene), scene.dynamics.dt
    e_of = _Measure(scene, notice)
    g_max = MAX_GAMMA_DT / dt
    while True:
        e_free, e_stiff = e_of(0.0), e_of(g_max)

        def refuse(why):
            raise ConfigError(
                f"dynamics.restitution = {target:g} cannot be reached at impact speed "
                f"{u:.6g} (dynamics.restitution_speed; relative {2 * u:.6g}) with dt = {dt:g}: "
                f"{why}; reachable: {e_stiff:.6f} (γ = {g_max:.6g}, the stability limit "
                f"1/(6·dt)) ≤ e < {e_free:.6f} (γ → 0, the scheme's own), e averaged over "
                f"{e_of.phases} phases of the step at which contact begins")

        if target >= e_free:
            refuse("above what γ → 0 gives")
        if target < e_stiff:
            refuse("below what the largest stable γ gives" if e_stiff > 0.0 else
                   "the pair sticks")
        (gamma, achieved), (e_lo, e_hi) = _bisect(e_of, target, g_max, e_stiff, refuse)
        # the K phases' average is the phase average where the 2K phases' agrees with it
        finer = kernel_restitution_phases(scene, gamma, u, 2 * e_of.phases)
        e_of.runs += 1
        if abs(achieved - target) > E_ACCEPT:  # a jump of the average wider than 2·E_ACCEPT
            why = (f"the phase-averaged e still jumps from {e_lo:.6f} to {e_hi:.6f} at "
                   f"γ = {gamma:.6g} with {e_of.phases} phases")
        elif abs(float(finer.mean()) - achieved) <= E_CONVERGED:
            break
        else:
            why = (f"the average over {e_of.phases} phases ({achieved:.7f}) and over "
                   f"{2 * e_of.phases} ({float(finer.mean()):.7f}) still differ")
        if e_of.phases >= MAX_PHASES:
            refuse(why)
        e_of.double(gamma, finer)
    k = e_of.phases
    at_gamma = e_of.seen[gamma]

    def row(factor, sizes=None):
        try:
            e = at_gamma if factor == 1.0 and sizes is None else \
                kernel_restitution_phases(scene, gamma, factor * u, k, sizes=sizes,
                                          notice=notice)
        except GranmdError:  # a table speed the step does not resolve: reported, not refused
            e = np.full(k, np.nan)
        return (factor, factor * u, *_stats(e)) if sizes is None else (factor, *_stats(e))

    table = tuple(row(f) for f in TABLE_FACTORS)
    pairs = tuple((name, a, b, *row(f, (a, b))) for name, a, b in size_pairs(scene)
                  for f in TABLE_FACTORS)
    runs = e_of.runs + len(TABLE_FACTORS) - 1 + len(pairs)
    return Chosen(target, u, gamma, achieved, dt, table, (e_stiff, e_free), pairs, k,
                  _stats(at_gamma)[1:], runs, time.perf_counter() - t0)


def damping_gamma(scene) -> float:
    """The damping γ of ``scene``'s kernel: ``dynamics.damping``, or the γ chosen for
    ``dynamics.restitution`` when that is set. The one place a scene's γ is read."""
    if scene.dynamics.restitution > 0.0:
        return choose_gamma(scene).gamma
    return scene.dynamics.damping


def fixed_damping(scene):
    """``scene`` with its restitution replaced by the γ chosen for it (unchanged when it sets
    damping, or when its contact law is hooke or hertz, whose dashpot follows from e at any
    dt): the same equations at any dt, for studies that vary dt."""
    if scene.dynamics.restitution == 0.0 or scene.contact.model != "wca":
        return scene
    dyn = scene.dynamics.model_copy(update={"damping": damping_gamma(scene), "restitution": 0.0,
                                            "restitution_speed": 0.0})
    return scene.model_copy(update={"dynamics": dyn})
