"""Find, by measurement, the damping γ with which granmd reproduces both outcomes the seed reports
for its "Damping Factor 100" (issue #17, item 5).

The seed (64 grains, box 20 × 20, reduced units) reports:

(a) random kicks with desired KE 5.05 hold the gas at T = 5.0 (T = mean kinetic energy per grain);
(b) in free cooling T falls from 10 to 1 in about 68 time units.

granmd's literal γ = 100 does neither. For each γ this script measures, on the seed's own scenes:

- T_steady(γ): ``configs/kicks.toml`` (initial KE 10, kicks with desired KE 5.05) with
  ``dynamics.damping = γ``; T is sampled every 10 steps, the first TRANSIENT time units are
  discarded (the kicks renew every grain's velocity every 64 steps, 0.064 τ, so the start's
  T = 10 relaxes within a few τ) and T is averaged over the next WINDOW time units; mean and
  standard error (sample standard deviation / √n) over the seeds.
- t₁(γ): ``configs/cooling.toml`` with ``dynamics.damping = γ``, run until T first reaches
  10 % of T0 = 10 (``run.stop_temperature_fraction = 0.1``, T sampled every 10 steps; the time is
  interpolated between samples as ``granmd analyze`` reports t_10pct); mean and standard error
  over the seeds, seeds 1–6 as ``scripts/tune_cooling.py``.

The best compromise is the γ minimising

    S(γ) = ((T_steady(γ) − 5.0)/5.0)² + ((t₁(γ) − 68)/68)²

(the sum of squared relative deviations from the seed's two numbers). Steps: a log-spaced scan
of γ (half decades, 0.01 … 100); a finer log-spaced scan between the neighbours of the scan's
smallest S; quadratic fits in ln γ of T_steady and of ln t₁ there, whose S is minimised; a
third scan within ±10 % of that minimum with straight-line fits in ln γ, minimised again; the
minimum rounded to 3 significant figures and measured once more: that is the recommended γ.
The same fits give the γ at which each outcome alone is met (T_steady = 5.0: from the scan
points bracketing it, refined the same way; t₁ = 68), reported with their rows. Every γ also
gets the coefficient of restitution e of a head-on pair in the engine
(:func:`granmd.restitution.kernel_restitution`, the pair started touching: one of the phases
whose average ``dynamics.restitution`` inverts) at
each scene's default impact speed u = √(2·initial_ke) (``granmd.restitution.impact_speed``;
both scenes start at initial KE 10, so u = √20 for both).

    python scripts/calibrate_seed.py                      # ≈ 5 minutes on one core
    python scripts/calibrate_seed.py --quick              # a smoke run, ≈ 10 s (2 seeds, short)
    python scripts/calibrate_seed.py --docs docs/generated/seed_calibration.md

γ is a run-time number, so each scene's kernel compiles once. Progress goes to stderr.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from docs_output import Recorder

import granmd
from granmd.analysis.cooling import first_crossing
from granmd.engine import Status
from granmd.restitution import TABLE_FACTORS, impact_speed, kernel_restitution
from granmd.simulation import Simulation

ROOT = Path(__file__).resolve().parent.parent
KICKS = ROOT / "configs" / "kicks.toml"
COOLING = ROOT / "configs" / "cooling.toml"
#: The seed's two outcomes.
SEED_T = 5.0
SEED_T1 = 68.0
#: Observation stride (steps) of every measurement run.
EVERY = 10
#: No frames in the measurement runs (only the observables are read).
NO_FRAMES = 10**12
#: Line of the generated table the test and the configs' header point to.
RECOMMENDED = "Recommended: dynamics.damping = "
#: Redrawn fits behind each fitted γ's error.
BOOTSTRAP = 400


@dataclass
class Plan:
    seeds: list[int]
    transient: float      # τ discarded at the start of a kicked run
    window: float         # τ averaged after it
    max_time: float       # τ a cooling run may take to reach T = 1
    coarse: list[float]   # first scan
    fine_points: int      # points of the second scan
    close_points: int     # points of the third scan (and of the T_steady = 5.0 refinement)


def full_plan(seeds) -> Plan:
    return Plan(seeds, 20.0, 1000.0, 3000.0, [10.0 ** (k / 2) for k in range(-4, 5)], 9, 7)


def quick_plan(seeds) -> Plan:
    return Plan(seeds[:2], 10.0, 50.0, 3000.0, [0.1, 1.0, 10.0], 5, 3)


@dataclass
class Point:
    gamma: float
    temperature: float
    temperature_se: float
    t1: float
    t1_se: float
    e: float

    @property
    def dev_t(self) -> float:
        return (self.temperature - SEED_T) / SEED_T

    @property
    def dev_t1(self) -> float:
        return (self.t1 - SEED_T1) / SEED_T1

    @property
    def s(self) -> float:
        return self.dev_t ** 2 + self.dev_t1 ** 2


def _mean_se(values) -> tuple[float, float]:
    a = np.asarray(values, float)
    if not np.all(np.isfinite(a)):
        return math.inf, math.nan
    se = float(a.std(ddof=1) / math.sqrt(a.size)) if a.size > 1 else math.nan
    return float(a.mean()), se


def _observe(path: Path, gamma: float, seed: int, steps: int, extra=()):
    """Run ``path`` at γ and seed for ``steps`` (or to its stop): (simulation, observation rows,
    status)."""
    scene = granmd.load_scene(path, [f"dynamics.damping={gamma!r}", f"run.seed={seed}",
                                     f"run.steps={steps}", f"output.steps_per_display={NO_FRAMES}",
                                     f"output.observables_every={EVERY}", *extra])
    sim = Simulation(scene, threads=1)
    sim.start()
    rows = []
    status = sim.run_until(steps, lambda batch: rows.append(batch.rows))
    if status.is_fault:
        raise RuntimeError(f"{path.name} at γ = {gamma:g}, seed {seed}: {status.description}")
    return sim, np.concatenate(rows), status


def steady_temperature(gamma: float, seed: int, plan: Plan) -> float:
    """Mean T of the kicked scene over [transient, transient + window]."""
    dt = granmd.load_scene(KICKS).dynamics.dt
    steps = int(round((plan.transient + plan.window) / dt))
    sim, rows, _ = _observe(KICKS, gamma, seed, steps)
    cols = sim.observable_columns
    t, temp = rows[:, cols.index("time")], rows[:, cols.index("temperature")]
    return float(temp[t >= plan.transient].mean())


def time_to_one(gamma: float, seed: int, plan: Plan) -> float:
    """First time T of the cooling scene falls to 10 % of T0 (= 1); inf if not by max_time."""
    dt = granmd.load_scene(COOLING).dynamics.dt
    steps = int(round(plan.max_time / dt))
    sim, rows, status = _observe(COOLING, gamma, seed, steps,
                                 ["run.stop_temperature_fraction=0.1"])
    cols = sim.observable_columns
    t, temp = rows[:, cols.index("time")], rows[:, cols.index("temperature")]
    if status != Status.STOP_TEMPERATURE:
        return math.inf
    return float(first_crossing(t, temp, 0.1 * temp[0]))


def default_speed() -> float:
    """Each scene's default impact speed u = √(2·initial_ke); the two scenes share it, their dt
    and cutoff (so a γ has one e for both)."""
    kicks, cooling = granmd.load_scene(KICKS), granmd.load_scene(COOLING)
    same = (impact_speed(kicks), kicks.dynamics.dt, kicks.cutoff) == \
        (impact_speed(cooling), cooling.dynamics.dt, cooling.cutoff)
    if not same:
        raise RuntimeError("the kicked and the cooling scene differ in impact speed, dt or cutoff")
    return impact_speed(cooling)


def restitution_at(gamma: float, factor: float = 1.0) -> float:
    """e of the kernel's head-on pair at factor × the scenes' default impact speed."""
    scene = granmd.load_scene(COOLING, [f"dynamics.damping={gamma!r}"])
    return kernel_restitution(scene, gamma, factor * default_speed())


class Measurer:
    """Measures a γ once (cached) and prints progress to stderr."""

    def __init__(self, plan: Plan):
        self.plan = plan
        self.points: dict[float, Point] = {}

    def __call__(self, gamma: float) -> Point:
        gamma = float(f"{gamma:.4g}")
        if gamma not in self.points:
            t0 = time.perf_counter()
            temp = _mean_se([steady_temperature(gamma, s, self.plan) for s in self.plan.seeds])
            t1 = _mean_se([time_to_one(gamma, s, self.plan) for s in self.plan.seeds])
            p = self.points[gamma] = Point(gamma, *temp, *t1, restitution_at(gamma))
            print(f"  γ = {gamma:<8.4g} T_steady = {p.temperature:.4f} ± {p.temperature_se:.4f}  "
                  f"t1 = {p.t1:.3f} ± {p.t1_se:.3f}  S = {p.s:.3g}  "
                  f"({time.perf_counter() - t0:.1f} s)", file=sys.stderr, flush=True)
        return self.points[gamma]

    def scan(self, gammas) -> list[Point]:
        return [self(g) for g in gammas]


def _log_grid(lo: float, hi: float, n: int) -> list[float]:
    return list(np.exp(np.linspace(math.log(lo), math.log(hi), n)))


@dataclass
class Fit:
    """T_steady and ln t₁ as polynomials in ln γ over some scan points."""

    temp: np.ndarray
    log_t1: np.ndarray
    lo: float
    hi: float

    @classmethod
    def of(cls, points: list[Point], degree: int, rng=None) -> "Fit":
        """Least-squares fit over ``points``; with ``rng``, to values redrawn from normal
        distributions of the measured means and standard errors (a parametric bootstrap)."""
        pts = [p for p in points if math.isfinite(p.t1)]
        x = np.log([p.gamma for p in pts])
        temp = np.array([p.temperature for p in pts])
        t1 = np.array([p.t1 for p in pts])
        if rng is not None:
            temp = temp + rng.normal(size=temp.size) * [p.temperature_se for p in pts]
            t1 = t1 + rng.normal(size=t1.size) * [p.t1_se for p in pts]
        return cls(np.polyfit(x, temp, degree), np.polyfit(x, np.log(t1), degree),
                   float(np.exp(x.min())), float(np.exp(x.max())))

    @classmethod
    def spread(cls, points: list[Point], degree: int, what, draws: int = BOOTSTRAP) -> float:
        """Standard deviation of ``what(fit)`` over fits to redrawn values (None results, a root
        outside the points, are left out). The points' errors are independent: a change of γ
        by a per cent already gives each seed another trajectory (the gas is chaotic), so
        neighbouring γ do not share their deviations from the mean."""
        rng = np.random.default_rng(17)
        values = [what(cls.of(points, degree, rng)) for _ in range(draws)]
        values = [v for v in values if v is not None]
        return float(np.std(values, ddof=1)) if len(values) > 1 else math.nan

    def temperature(self, gamma):
        return np.polyval(self.temp, np.log(gamma))

    def t1(self, gamma):
        return np.exp(np.polyval(self.log_t1, np.log(gamma)))

    def s(self, gamma):
        return ((self.temperature(gamma) - SEED_T) / SEED_T) ** 2 + \
            ((self.t1(gamma) - SEED_T1) / SEED_T1) ** 2

    def minimum(self) -> float:
        """γ of the smallest fitted S in [lo, hi] (a dense log grid, then a golden search)."""
        grid = np.exp(np.linspace(math.log(self.lo), math.log(self.hi), 2001))
        i = int(np.argmin(self.s(grid)))
        a, b = math.log(grid[max(i - 1, 0)]), math.log(grid[min(i + 1, grid.size - 1)])
        for _ in range(60):
            c, d = b - 0.618034 * (b - a), a + 0.618034 * (b - a)
            if self.s(math.exp(c)) < self.s(math.exp(d)):
                b = d
            else:
                a = c
        return math.exp(0.5 * (a + b))

    def root(self, which: str) -> float | None:
        """γ in [lo, hi] at which the fitted outcome equals the seed's (None: not inside)."""
        f = ((lambda g: self.temperature(g) - SEED_T) if which == "T"
             else (lambda g: self.t1(g) - SEED_T1))
        grid = np.exp(np.linspace(math.log(self.lo), math.log(self.hi), 2001))
        v = f(grid)
        cross = np.flatnonzero(np.sign(v[:-1]) != np.sign(v[1:]))
        if cross.size == 0:
            return None
        a, b = math.log(grid[cross[0]]), math.log(grid[cross[0] + 1])
        for _ in range(60):
            m = 0.5 * (a + b)
            if np.sign(f(math.exp(m))) == np.sign(f(math.exp(a))):
                a = m
            else:
                b = m
        return math.exp(0.5 * (a + b))


def _round3(x: float) -> float:
    return float(f"{x:.3g}")


def _fmt(x: float, digits: int) -> str:
    return "> max" if math.isinf(x) else f"{x:.{digits}f}"


def print_scan(points: list[Point], root: str) -> None:
    print()
    print(f"| γ | e (u = {root}) | T_steady | s.e. | t₁ | s.e. | (T_steady − 5.0)/5.0 | "
          f"(t₁ − 68)/68 | S |")
    print("|---|---|---|---|---|---|---|---|---|")
    for p in sorted(points, key=lambda q: q.gamma):
        dev1 = "—" if math.isinf(p.t1) else f"{p.dev_t1:+.4f}"
        s = "—" if math.isinf(p.t1) else f"{p.s:.3g}"
        print(f"| {p.gamma:.4g} | {p.e:.4f} | {p.temperature:.4f} | {p.temperature_se:.4f} | "
              f"{_fmt(p.t1, 2)} | {p.t1_se:.2f} | {p.dev_t:+.4f} | {dev1} | {s} |")


def calibrate(plan: Plan) -> None:
    m = Measurer(plan)
    seeds = " ".join(map(str, plan.seeds))
    u = default_speed()
    ke = granmd.load_scene(COOLING).system.initial_ke
    root = f"√{2 * ke:g}"
    print(f"Seeds {seeds} for both scenes. T_steady: mean T over t = {plan.transient:g}–"
          f"{plan.transient + plan.window:g} τ of `configs/kicks.toml` (T sampled every "
          f"{EVERY} steps); t₁: first time T of `configs/cooling.toml` reaches 1 (= 0.1 T0), at "
          f"most {plan.max_time:g} τ. Standard errors: sample standard deviation over the seeds "
          f"/ √{len(plan.seeds)}. e: the kernel's head-on pair at each scene's default impact "
          f"speed u = √(2·initial_ke) = {root} = {u:.3f} (each grain, centre-of-mass "
          f"frame; both scenes start at initial KE {ke:g}). "
          f"S = ((T_steady − 5.0)/5.0)² + ((t₁ − 68)/68)².")

    print(f"\n### Scan\n")
    print("Log-spaced γ, the seed's literal 100 the last.")
    coarse = m.scan(plan.coarse)
    print_scan(coarse, root)

    finite = [p for p in coarse if math.isfinite(p.t1)]
    k = int(np.argmin([p.s for p in finite]))
    lo = finite[max(k - 1, 0)].gamma
    hi = finite[min(k + 1, len(finite) - 1)].gamma
    fine = m.scan(_log_grid(lo, hi, plan.fine_points))
    fit2 = Fit.of(fine, 2)
    g2 = fit2.minimum()
    print(f"\n### Refinement\n")
    print(f"Smallest S of the scan at γ = {finite[k].gamma:.4g}; {plan.fine_points} points "
          f"between its neighbours {lo:.4g} and {hi:.4g}. Quadratic fits in ln γ of T_steady and "
          f"ln t₁ over them put the smallest S at γ = {g2:.4g}; then {plan.close_points} points "
          f"within ±10 % of it, fitted with straight lines in ln γ.")
    close = m.scan(_log_grid(g2 / 1.1, g2 * 1.1, plan.close_points))
    print_scan(fine + [p for p in close if p not in fine], root)
    fit3 = Fit.of(close, 1)
    g_star = fit3.minimum()
    g_star_err = Fit.spread(close, 1, Fit.minimum)
    g_t1 = fit3.root("t1")
    g_t1_err = Fit.spread(close, 1, lambda f: f.root("t1"))

    # T_steady = 5.0 alone: between the first two measured points that bracket it
    pts = sorted(m.points.values(), key=lambda q: q.gamma)
    brackets = [(a, b) for a, b in zip(pts, pts[1:])
                if (a.temperature - SEED_T) * (b.temperature - SEED_T) <= 0]
    g_t = None
    if brackets:
        a, b = brackets[0]
        near = m.scan(_log_grid(a.gamma, b.gamma, plan.close_points))
        g_t = Fit.of(near, 1).root("T")
        g_t_err = Fit.spread(near, 1, lambda f: f.root("T"))
        print(f"\nT_steady crosses 5.0 between γ = {a.gamma:.4g} and {b.gamma:.4g}; "
              f"{plan.close_points} points there, fitted with a straight line in ln γ:")
        print_scan(near, root)

    best = m(_round3(g_star))
    chosen = [("best compromise: smallest S", best, f"{g_star:.4g} ± {g_star_err:.2g}")]
    if g_t1 is not None:
        chosen.append(("t₁ = 68 alone", m(_round3(g_t1)), f"{g_t1:.4g} ± {g_t1_err:.2g}"))
    if g_t is not None:
        chosen.append(("T_steady = 5.0 alone", m(_round3(g_t)), f"{g_t:.4g} ± {g_t_err:.2g}"))
    cooling_gamma = granmd.load_scene(COOLING).dynamics.damping
    chosen.append(("`configs/cooling.toml` (t₁ alone, `scripts/tune_cooling.py`)",
                   m(cooling_gamma), "—"))
    chosen.append(("the seed's literal value (`configs/kicks.toml`)",
                   m(granmd.load_scene(KICKS).dynamics.damping), "—"))

    print(f"\n### Result\n")
    print(f"The fitted γ (± the standard deviation of the fitted γ over {BOOTSTRAP} fits to "
          f"values redrawn within the points' standard errors), rounded to 3 significant "
          f"figures and measured again:\n")
    print(f"| γ of | fitted γ | γ measured | e (u = {root}) | T_steady | t₁ | "
          f"(T_steady − 5.0)/5.0 | (t₁ − 68)/68 | S |")
    print("|---|---|---|---|---|---|---|---|---|")
    for name, p, fitted in chosen:
        dev1 = "—" if math.isinf(p.t1) else f"{p.dev_t1:+.4f}"
        s = "—" if math.isinf(p.t1) else f"{p.s:.3g}"
        print(f"| {name} | {fitted} | {p.gamma:.4g} | {p.e:.4f} | {p.temperature:.4f} ± "
              f"{p.temperature_se:.4f} | {_fmt(p.t1, 2)} ± {p.t1_se:.2f} | {p.dev_t:+.4f} | "
              f"{dev1} | {s} |")

    print(f"\ne of the recommended γ at 0.25, 1 and 4 × u = {root} (as a run prints it): "
          + ", ".join(f"{restitution_at(best.gamma, f):.4f} at u = {f * u:.4g}"
                      for f in TABLE_FACTORS) + ".")
    print(f"\n{RECOMMENDED}{best.gamma:.3g} (T_steady = {best.temperature:.4f} ± "
          f"{best.temperature_se:.4f}, t₁ = {best.t1:.3f} ± {best.t1_se:.3f}, seeds {seeds})")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="smoke run: 2 seeds, a 50 τ window, 3 scan points")
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6])
    ap.add_argument("--docs", metavar="FILE", help="also write the tables to FILE (Markdown)")
    args = ap.parse_args()
    plan = quick_plan(args.seeds) if args.quick else full_plan(args.seeds)
    t0 = time.perf_counter()
    with Recorder(args.docs):
        calibrate(plan)
    print(f"wall time {time.perf_counter() - t0:.0f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
