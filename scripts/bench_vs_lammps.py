"""granmd against LAMMPS on the same 2-D WCA scenes: alternating timings, a markdown table of
medians and ratios granmd/LAMMPS, the performance targets, a cross-check and a plot.

    python scripts/bench_vs_lammps.py                                  # full grid (long)
    python scripts/bench_vs_lammps.py --cross-check --plot bench.png --json bench.json
    python scripts/bench_vs_lammps.py --quick                          # smoke test
    python scripts/bench_vs_lammps.py --cross-check --no-timing        # correctness only
    python scripts/bench_vs_lammps.py --no-grid --no-default           # the bidisperse rows only
    python scripts/bench_vs_lammps.py --docs docs/generated/bench_vs_lammps.md   # for the manual
    python scripts/bench_vs_lammps.py --friction --no-grid --no-default --bidisperse-sizes
                                                                # the frictional rows only
    python scripts/bench_vs_lammps.py --only contact --docs docs/generated/bench_vs_lammps_contact.md
                        # hooke + friction + rolling against pair granular (bench_vs_lammps_contact)

Cases: (a) the default scene, N = 64 in a 20 × 20 box (ρ = 0.16), 68 000 steps, γ = 0 and 100,
granmd as the scene says (neighbour radius 1.3·r_c, the seed's forced rebuild every 10 steps
plus granmd's displacement rule) against LAMMPS with the same skin 0.3·r_c and LAMMPS's safe
rule ``neigh_modify every 1 delay 0 check yes``; (b) every N in --sizes,
ρ in --densities, γ in (0, 100) and skin in --skins, with displacement-only rebuilds in both
engines (see the table notes); (c) grains of two sizes (issue 17): every N in
--bidisperse-sizes at area fraction --bidisperse-area-fraction, 1 : 1.4, 50 : 50, m ∝ d², γ in
(0, 100) and skin in --skins (granmd adds the skin to each pair's contact distance, LAMMPS to
each type pair's cutoff), displacement-only rebuilds as in (b); (d) with --friction, frictional
disks (issue 18): every N in --friction-sizes at area fraction 0.6 (one size d = r_c), γ_n in
--friction-gammas and skin in --skins, LAMMPS ``pair granular`` (Hooke k_n matched to the WCA
contact, ``tangential linear_history`` k_t = k_n/3, γ_t = γ_n/2, μ = 0.5) with
``fix nve/sphere disc`` against granmd's WCA scene with its ``[friction]`` keys
(:func:`friction_keys`) — skipped with a message while granmd does not know them — reported in
a table of their own with the mean contacts per grain at the end. dt = 0.001 throughout. Both
engines start from the same state, ``lammps_reference.wca_scene(N, ρ, seed=1)``
(``default_scene(1)`` for case a, ``bidisperse_scene(N, φ, seed=1)`` for case c, with its sizes
and masses, ``friction_scene(N, seed=1)`` for case d), loaded into granmd as its initial state.

Alternating: per case, after a warm-up, each of --repeats rounds runs every engine once in turn
(granmd 1 thread, granmd 2 threads, LAMMPS serial, [LAMMPS OpenMP]), so slow drifts of the
machine hit all engines alike. Every run starts afresh from the initial state (a new granmd
Simulation, a new LAMMPS instance), runs 200 untimed steps, then the timed steps; each engine
runs the same number of steps, chosen from a short calibration run so that serial LAMMPS
takes about --target seconds (at least 20 steps; case a: always 68 000). Timings exclude
compilation (the warm-up compiles or loads the granmd kernels, cached per process) and setup
(scene building, LAMMPS ``run 0``): only ``Simulation.advance`` and LAMMPS's ``run N`` are
timed. The table reports medians.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shlex
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SCRIPTS = Path(__file__).resolve().parent
sys.path.insert(0, str(SCRIPTS))
import lammps_reference as lref
from docs_output import Recorder

RC = lref.TWO_SIXTH
DT = 0.001
SEED = 1
WARMUP = 200  # untimed steps from the start, both engines
DEFAULT_STEPS = 68000
MIN_STEPS = 20
GAMMAS = (0.0, 100.0)
DISPLACEMENT_ONLY = 1000000  # granmd neighbors.interval: rebuild on displacement alone

#: skin name → (granmd radius_factor, LAMMPS skin, LAMMPS neigh_modify every)
SKINS = {
    "default": (1.3, 0.3 * RC, 1),  # granmd's default radius 1.3·r_c: skin 0.3·r_c = 0.337σ
    "wide": (3.0, 2.0 * RC, 10),  # the radius granmd had before (3·r_c): skin 2·r_c
}

#: Targets (granmd / LAMMPS serial, damping on / off, flatness max/min over N).
TARGET_DEFAULT = 0.5
TARGET_SERIAL = 0.7
TARGET_TWO_THREADS = 0.45
TARGET_DAMPING = 1.3
TARGET_FLAT = 1.3
FLAT_FROM_N = 4096
TARGET_FRICTION = 1.0  # issue 18: friction still below LAMMPS pair granular per particle-step

#: Row name of the LAMMPS engine in the frictional table.
LAMMPS_FRICTION_ROW = "LAMMPS pair granular hooke + linear_history + nve/sphere disc"


class EngineSkipped(Exception):
    """An engine that cannot run a case (the reason is the message); the case goes on without
    it."""


@dataclass
class Case:
    kind: str  # "default", "grid", "bidisperse" or "friction"
    n: int
    density: float  # N/(Lx·Ly); bidisperse: set from the scene's box by initial_state
    gamma: float  # friction: γ_n (and γ_t = γ_n/2)
    skin: str
    area_fraction: float = math.nan  # bidisperse, friction: Σπd_i²/4 over the box area
    steps: int = 0
    walls: dict = field(default_factory=dict)  # engine key → [seconds per run]
    builds: dict = field(default_factory=dict)  # engine key → [neighbour builds per run]
    contacts: dict = field(default_factory=dict)  # friction: engine key → [contacts per grain]
    skipped: dict = field(default_factory=dict)  # engine key → why it did not run
    calibration: float = math.nan  # serial LAMMPS seconds per step (grid cases)

    @property
    def label(self):
        if self.kind == "bidisperse":
            return f"bidisperse φ={self.area_fraction:g}"
        if self.kind == "friction":
            return f"friction φ={self.area_fraction:g}"
        return "default scene" if self.kind == "default" else "WCA"

    def median(self, key):
        return statistics.median(self.walls[key]) if self.walls.get(key) else math.nan

    def ns(self, key):
        return self.median(key) / (self.n * self.steps) * 1e9


# ------------------------------------------------------------------------------------ engines

def bidisperse_keys(box, sizes, masses):
    """granmd keys of a two-size start (sizes and masses then come from the initial state) in
    ``box``: small grains of the base size, the large ones' ratio and number fraction, and the
    mass rule the masses follow."""
    kinds = np.unique(sizes)
    if len(kinds) != 2 or kinds[0] != 1.0:
        raise ValueError(f"not a two-size start with small grains of size 1: sizes {kinds}")
    equal = bool(np.all(np.asarray(masses) == 1.0))
    return [f"system.lx={float(box[0])!r}", f"system.ly={float(box[1])!r}",
            'grains.dispersity="bidisperse"', f"grains.size_ratio={float(kinds[1])!r}",
            f"grains.small_fraction={float(np.mean(np.asarray(sizes) == 1.0))!r}",
            f'grains.mass="{"equal" if equal else "area"}"']


def friction_keys(gamma_n):
    """granmd keys of the frictional row (the ``[friction]`` section of issue 18) at the normal
    damping γ_n (``dynamics.damping``): the LAMMPS row's μ, k_t, γ_t = γ_n/2 and I = ½ m a².
    granmd's normal force stays its WCA repulsion; LAMMPS's Hooke k_n is matched to it."""
    return ["friction.enabled=true", f"friction.mu={lref.FRICTION_MU!r}",
            f"friction.kt={lref.FRICTION_KN * lref.FRICTION_KT_OVER_KN!r}",
            f"friction.gamma_t={float(gamma_n) * lref.FRICTION_GAMMA_T_OVER_GAMMA_N!r}",
            f"friction.inertia_factor={lref.FRICTION_INERTIA_FACTOR!r}"]


def granmd_scene(case: Case, state=None):
    """granmd scene of a case: ``bench.scene_for`` with the case's neighbour settings (and, for a
    bidisperse case, the box and grain keys of its ``state``; for a friction case
    :func:`friction_keys`, raising :class:`EngineSkipped` when granmd refuses them)."""
    from bench import scene_for

    extra = [f"dynamics.dt={DT!r}"]
    if case.kind in ("grid", "bidisperse", "friction"):
        extra += [f"neighbors.radius_factor={SKINS[case.skin][0]!r}",
                  f"neighbors.interval={DISPLACEMENT_ONLY}"]
    if case.kind == "bidisperse":
        _, _, box, sizes, masses = state
        extra += bidisperse_keys(box, sizes, masses)
    if case.kind != "friction":
        return scene_for(case.n, case.density, case.gamma, extra)
    from granmd.errors import ConfigError

    try:
        return scene_for(case.n, case.density, case.gamma, extra + friction_keys(case.gamma))
    except ConfigError as e:
        if "friction" not in str(e):
            raise
        raise EngineSkipped(f"granmd refuses the friction keys ({e}): the engine side of "
                            "issue #18 is not on this commit") from None


def initial_state(case: Case):
    """(x, v, box), or (x, v, box, sizes, masses) for a bidisperse case (whose ``density`` is
    set here from the box)."""
    if case.kind == "default":
        return lref.default_scene(SEED)
    if case.kind == "bidisperse":
        state = lref.bidisperse_scene(case.n, case.area_fraction, SEED)
        box = state[2]
        case.density = case.n / (box[0] * box[1])
        return state
    if case.kind == "friction":
        return lref.friction_scene(case.n, SEED, case.area_fraction)
    return lref.wca_scene(case.n, case.density, SEED)


def run_granmd(scene, x, v, steps, threads, warmup=WARMUP, parallel=None, sizes=None,
               masses=None):
    """A fresh Simulation from (x, v): ``warmup`` untimed steps, then ``steps`` timed ones.
    ``parallel`` None: granmd's own choice (the parallel kernel from PARALLEL_FROM grains).
    ``sizes`` (d_i/r_c) and ``masses``: the grains' own (a scene of several sizes)."""
    from bench import advance_drained
    from granmd.scene import InitialState
    from granmd.simulation import Simulation

    sized = {} if sizes is None else {
        "size": np.asarray(sizes, dtype=float),
        "mass": np.ones(len(x)) if masses is None else np.asarray(masses, dtype=float)}
    sim = Simulation(scene, threads=threads, initial=InitialState(x, v, "file", **sized),
                     parallel=parallel)
    sim.start()  # compiles or loads the kernel
    advance_drained(sim, warmup)
    b0 = sum(sim.neighbor_builds().values())
    t0 = time.perf_counter()
    advance_drained(sim, warmup + steps)
    wall = time.perf_counter() - t0
    return {"wall_seconds": wall, "neighbor_builds": sum(sim.neighbor_builds().values()) - b0,
            "positions": sim.positions(), "velocities": sim.velocities()}


def engines(args):
    """Engine keys in alternation order: ``g1``, ``g2``, …, ``L1``, ``L2``, …"""
    return [f"g{t}" for t in args.threads] + [f"L{t}" for t in args.lammps_threads]


def engine_label(key):
    t = int(key[1:])
    if key[0] == "g":
        return f"granmd {t} thread{'s' if t > 1 else ''}"
    return "LAMMPS" if t == 1 else f"LAMMPS omp {t}"


def make_runner(case: Case, key, state):
    """A callable ``steps → (wall, builds, contacts per grain at the end)`` running ``key`` on
    ``case`` from ``state`` (contacts: friction cases only, else nan). Raises
    :class:`EngineSkipped` for an engine that cannot run the case."""
    x, v, box = state[:3]
    sizes, masses = state[3:] if len(state) == 5 else (None, None)
    threads = int(key[1:])
    friction = case.kind == "friction"
    if key[0] == "g":
        scene = granmd_scene(case, state)
        if (scene.system.lx, scene.system.ly) != tuple(box):
            raise RuntimeError(f"granmd box {scene.system.lx} × {scene.system.ly} ≠ LAMMPS {box}")

        def run(steps):
            r = run_granmd(scene, x, v, steps, threads, sizes=sizes, masses=masses)
            contacts = lref.contacts_per_grain(r["positions"], box) if friction else math.nan
            return r["wall_seconds"], r["neighbor_builds"], contacts
    elif friction:
        if threads > 1:
            raise EngineSkipped("LAMMPS has no pair granular/omp")
        skin, every = SKINS[case.skin][1:]

        def run(steps):
            r = lref.run_lammps_granular(x, v, box, case.gamma, dt=DT, steps=steps, skin=skin,
                                         neigh_every=every, neigh_check=True, warmup=WARMUP)
            return r["wall_seconds"], r["neighbor_builds"], r["contacts_per_grain"]
    else:
        skin, every = SKINS["default" if case.kind == "default" else case.skin][1:]

        def run(steps):
            r = lref.run_lammps(x, v, box, periodic=True, gamma=case.gamma, dt=DT, steps=steps,
                                skin=skin, neigh_every=every, neigh_check=True, threads=threads,
                                seed=SEED, warmup=WARMUP, sizes=sizes, masses=masses)
            return r["wall_seconds"], r["neighbor_builds"], math.nan
    return run


def time_case(case: Case, args):
    """granmd warm-up, a serial-LAMMPS calibration run, then --repeats alternating rounds."""
    state = initial_state(case)
    runners = {}
    for k in engines(args):
        try:
            runners[k] = make_runner(case, k, state)
        except EngineSkipped as e:
            case.skipped[k] = str(e)
            print(f"{case.label} N={case.n} γ={case.gamma:g}: {engine_label(k)} skipped: {e}",
                  file=sys.stderr, flush=True)
    keys = list(runners)
    for k in keys:
        if k[0] == "g":
            runners[k](0)  # compiles or loads the kernel (once per process), runs the warm-up
    if case.kind == "default":
        case.steps = args.default_steps
    else:
        cal = max(10, int(2e6 * args.target / case.n))
        case.calibration = runners["L1"](cal)[0] / cal
        case.steps = max(MIN_STEPS, math.ceil(args.target / case.calibration / 10.0) * 10)
    for _ in range(args.repeats):
        for k in keys:
            wall, builds, contacts = runners[k](case.steps)
            case.walls.setdefault(k, []).append(wall)
            case.builds.setdefault(k, []).append(builds)
            if case.kind == "friction":
                case.contacts.setdefault(k, []).append(contacts)


# ------------------------------------------------------------------------------ report: table

def machine_line():
    model = platform.processor() or platform.machine()
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        model = next(ln.split(":", 1)[1].strip() for ln in out.splitlines()
                     if ln.startswith("Model name")) or model
    except (OSError, subprocess.CalledProcessError, StopIteration):
        pass
    import numba

    try:
        commit = subprocess.run(["git", "-C", str(SCRIPTS), "describe", "--always", "--dirty"],
                                capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = "unknown"
    return (f"machine: {model}, {os.cpu_count()} cores ({len(os.sched_getaffinity(0))} usable), "
            f"Python {platform.python_version()}, numba {numba.__version__} "
            f"(NUMBA_NUM_THREADS {numba.config.NUMBA_NUM_THREADS}), numpy {np.__version__}, "
            f"LAMMPS {lref.lammps_version()}, granmd {commit}")


def _f(x, fmt):
    return "–" if x is None or (isinstance(x, float) and math.isnan(x)) else format(x, fmt)


def ratio_columns(args):
    """(header, numerator key, denominator key) of every ratio column."""
    cols = [(f"{t}t/LAMMPS", f"g{t}", "L1") for t in args.threads]
    cols += [(f"{t}t/LAMMPS omp {t}", f"g{t}", f"L{t}") for t in args.lammps_threads
             if t > 1 and t in args.threads]
    return cols


def skin_label(case):
    if case.kind == "default":
        return "default (granmd every 10)"
    if case.kind == "bidisperse":
        return f"{case.skin} (per pair)"
    return case.skin


def table(cases, args):
    keys = engines(args)
    ratios = ratio_columns(args)
    head = (["case", "N", "ρ", "γ", "skin", "steps"] + [f"{engine_label(k)} s" for k in keys]
            + [f"{engine_label(k)} ns/p-step" for k in keys] + [r[0] for r in ratios]
            + ["builds " + " / ".join(engine_label(k) for k in keys)])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in cases:
        cells = [c.label, str(c.n), f"{c.density:g}", f"{c.gamma:g}", skin_label(c), str(c.steps)]
        cells += [_f(c.median(k), ".3f") for k in keys]
        cells += [_f(c.ns(k), ".1f") for k in keys]
        cells += [_f(c.median(a) / c.median(b), ".2f") for _, a, b in ratios]
        cells += [" / ".join(str(c.builds[k][0]) for k in keys)]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def friction_engine_label(key):
    if key[0] == "L":
        return LAMMPS_FRICTION_ROW + ("" if key == "L1" else f", omp {key[1:]}")
    return f"{engine_label(key)}, WCA + friction"


def friction_table(cases, args):
    """The frictional rows (case d): one row per case and engine, LAMMPS first, with the mean
    contacts per grain at the end of the timed runs; an engine that did not run gets a row
    saying so."""
    keys = ["L1"] + [k for k in engines(args) if k != "L1"]
    head = ["case", "N", "ρ", "γ_n", "skin", "steps", "engine", "s", "ns/p-step",
            "contacts per grain", "/LAMMPS", "builds"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for c in cases:
        for k in keys:
            cells = [c.label, str(c.n), f"{c.density:.4g}", f"{c.gamma:g}", c.skin, str(c.steps),
                     friction_engine_label(k)]
            if k in c.skipped or not c.walls.get(k):
                cells += ["–", "not run: " + c.skipped.get(k, "no timing"), "–", "–", "–"]
            else:
                ratio = c.median(k) / c.median("L1") if k != "L1" and c.walls.get("L1") else None
                cells += [_f(c.median(k), ".3f"), _f(c.ns(k), ".1f"),
                          _f(statistics.mean(c.contacts[k]), ".3f"), _f(ratio, ".2f"),
                          str(c.builds[k][0])]
            lines.append("| " + " | ".join(cells) + " |")
    return lines


def friction_notes(args):
    kn = lref.FRICTION_KN
    r = lref.wca_closest_approach(lref.FRICTION_CONTACT_ENERGY)
    return [
        (f"- friction φ: lammps_reference.friction_scene(N, seed={SEED}), grains of diameter "
         f"d = r_c = 2^(1/6), m = 1, area fraction N·πd²/4 / (Lx·Ly) = "
         f"{lref.FRICTION_AREA_FRACTION:g} (ρ = "
         f"{lref.density_for_area_fraction(lref.FRICTION_AREA_FRACTION):.4f}), KE 10 per grain, "
         "no pair in contact and no spin at the start; timed like the other cases: medians of "
         f"{args.repeats} alternating runs of the same steps (serial LAMMPS ≈ {args.target:g} s "
         f"per run from a calibration run), each after {WARMUP} untimed steps from the start."),
        (f"- {LAMMPS_FRICTION_ROW}: atom_style sphere, dimension 2, `pair_coeff * * hooke "
         f"{kn:.2f} γ_n tangential linear_history {kn * lref.FRICTION_KT_OVER_KN:.2f} "
         f"{lref.FRICTION_GAMMA_T_OVER_GAMMA_N:g} {lref.FRICTION_MU:g} damping velocity`, "
         "fix nve/sphere disc (I = ½ m a²), fix enforce2d; k_n = U''(r*) of WCA at its closest "
         f"approach for KE {lref.FRICTION_CONTACT_ENERGY:g} (U(r*) = 10, r* = {r:.4f}), "
         "k_t = k_n/3, γ_t = γ_n/2, μ = 0.5; the skin is added to the contact distance d, same "
         "rebuild rules as the grid rows of that skin; serial (no pair granular/omp)."),
        ("- granmd, WCA + friction: the same start in granmd's WCA scene of that skin with "
         "`dynamics.damping` = γ_n and the keys of friction_keys(γ_n): " + ", ".join(
             f"`{k}`" for k in friction_keys(0.0) if "gamma_t" not in k)
         + ", `friction.gamma_t` = γ_n/2."),
        ("- contacts per grain: 2·(pairs with r < d)/N at the end of each timed run, mean over "
         "runs."),
    ]


def notes(args):
    g_wide, l_wide, e_wide = SKINS["wide"]
    g_def, l_def, e_def = SKINS["default"]
    lines = [
        (f"- Medians of {args.repeats} alternating runs; s = wall seconds of the timed steps "
         f"(after {WARMUP} untimed steps from the start; compilation and setup excluded); "
         "ns/p-step = median / (N · steps); ratios = granmd median / LAMMPS median; builds = "
         "neighbour-list builds in the first timed run."),
        (f"- steps: serial LAMMPS ≈ {args.target:g} s per run from a calibration run (at least "
         f"{MIN_STEPS}); default scene {args.default_steps}."),
        ("- default scene: granmd as the scene says (neighbors.radius_factor 1.3, interval 10: "
         "forced rebuild every 10 steps plus on displacement); LAMMPS the same skin "
         f"{l_def:.4f} (0.3·r_c), neigh_modify every {e_def} delay 0 check yes."),
        (f"- default: granmd radius_factor {g_def:g}, interval {DISPLACEMENT_ONLY} (rebuild only "
         "when a grain moved more than half the skin, checked every step); LAMMPS skin "
         f"{l_def:.4f}, neigh_modify every {e_def} delay 0 check yes."),
        (f"- wide: granmd radius_factor {g_wide:g} (skin 2·r_c), interval {DISPLACEMENT_ONLY}; "
         f"LAMMPS skin {l_wide:.4f}, neigh_modify every {e_wide} delay 0 check yes."),
        (f"- dt = {DT}; start: lammps_reference.wca_scene(N, ρ, seed={SEED}) (KE 10 per grain, "
         "no pair inside r_c), default_scene(1) for the default scene; LAMMPS serial unless "
         "marked omp (OPENMP styles, -sf omp)."),
        (f"- bidisperse φ: lammps_reference.bidisperse_scene(N, φ, seed={SEED}), grains of "
         "diameter r_c and 1.4·r_c, 50 : 50, m ∝ d² (1 and 1.96), area fraction φ = "
         "Σπd_i²/4 / (Lx·Ly), ρ = N/(Lx·Ly), Σ½m|v|²/N = 10, no pair inside its contact "
         "distance; pair i, j: σ_ij and cutoff s_ij·r_c, s_ij = (d_i + d_j)/(2r_c) (LAMMPS: two "
         "atom types, lj/cut and dpd/ext/tstat per type pair); the skin (per pair) is added to "
         "each pair's cutoff in both engines, same rebuild rules as the grid rows of that skin."),
    ]
    # the skin notes only for the skins that ran
    if not args.bidisperse_sizes:
        lines = [ln for ln in lines if not ln.startswith("- bidisperse")]
    return [ln for ln in lines if not any(ln.startswith(f"- {skin}:") and skin not in args.skins
                                          for skin in SKINS)]


# ---------------------------------------------------------------------------- report: targets

def _status(ok):
    return "met" if ok else "**missed**"


def _where(c):
    return f"N={c.n} ρ={c.density:g} γ={c.gamma:g} {skin_label(c)}"


def _worst_ratio(rows, key, limit, name):
    if not rows or "L1" not in rows[0].walls or key not in rows[0].walls:
        return f"- {name} ≤ {limit}: not measured"
    vals = [(c.median(key) / c.median("L1"), c) for c in rows]
    worst, at = max(vals, key=lambda t: t[0])
    missed = sum(v > limit for v, _ in vals)
    return (f"- {name} ≤ {limit}: worst {worst:.2f} ({_where(at)}), {missed} of {len(vals)} "
            f"rows above — {_status(missed == 0)}")


def targets(cases, args):
    default = [c for c in cases if c.kind == "default"]
    grid = [c for c in cases if c.kind == "grid" and c.n >= FLAT_FROM_N]
    out = [_worst_ratio(default, "g1", TARGET_DEFAULT, "default scene, granmd 1 thread / LAMMPS"),
           _worst_ratio(grid, "g1", TARGET_SERIAL, f"N ≥ {FLAT_FROM_N}, granmd 1 thread / LAMMPS"),
           _worst_ratio(grid, "g2", TARGET_TWO_THREADS,
                        f"N ≥ {FLAT_FROM_N}, granmd 2 threads / LAMMPS")]
    by_group = {}
    for c in cases:
        if c.kind == "friction":
            continue  # its own target below
        by_group.setdefault((c.kind, c.n, c.density, c.skin), {})[c.gamma] = c
    for t in args.threads:
        key = f"g{t}"
        vals = [(g[100.0].ns(key) / g[0.0].ns(key), g[100.0]) for g in by_group.values()
                if 0.0 in g and 100.0 in g]
        name = (f"granmd {t} thread{'s' if t > 1 else ''}, damping on / off "
                "(ns/p-step γ 100 / γ 0)")
        if not vals:
            out.append(f"- {name} ≤ {TARGET_DAMPING}: not measured")
            continue
        worst, at = max(vals, key=lambda v: v[0])
        out.append(f"- {name} ≤ {TARGET_DAMPING}: worst {worst:.2f} (N={at.n} ρ={at.density:g} "
                   f"{skin_label(at)}) over {len(vals)} — {_status(worst <= TARGET_DAMPING)}")
    series = {}
    for c in grid:
        series.setdefault((c.density, c.gamma, c.skin), []).append(c)
    series = {k: v for k, v in series.items() if len(v) >= 2}
    for key in engines(args):
        if not series:
            out.append(f"- {engine_label(key)}, ns/particle-step max/min over N ≥ {FLAT_FROM_N} "
                       f"≤ {TARGET_FLAT}: not measured (needs two sizes)")
            break
        spreads = []
        for (rho, gamma, skin), cs in series.items():
            ns = [c.ns(key) for c in cs]
            spreads.append((max(ns) / min(ns), f"ρ={rho:g} γ={gamma:g} {skin}"))
        worst, at = max(spreads)
        out.append(f"- {engine_label(key)}, ns/particle-step max/min over N = {FLAT_FROM_N}…"
                   f"{max(c.n for c in grid)} ≤ {TARGET_FLAT} (within 30 %): worst {worst:.2f} "
                   f"({at}) over {len(spreads)} series — {_status(worst <= TARGET_FLAT)}")
    friction = [c for c in cases if c.kind == "friction"]
    if friction:
        out.append(friction_target(friction))
    return out


def friction_target(cases):
    """Issue 18: granmd 1 thread with friction below LAMMPS pair granular per particle-step."""
    name = f"friction, granmd 1 thread / {LAMMPS_FRICTION_ROW} (ns/p-step)"
    rows = [c for c in cases if c.walls.get("g1") and c.walls.get("L1")]
    if not rows:
        why = next((c.skipped[k] for c in cases for k in ("g1", "L1") if k in c.skipped),
                   "not timed")
        return f"- {name} < {TARGET_FRICTION:g}: not measured ({why})"
    vals = [(c.ns("g1") / c.ns("L1"), c) for c in rows]
    worst, at = max(vals, key=lambda t: t[0])
    missed = sum(v >= TARGET_FRICTION for v, _ in vals)
    return (f"- {name} < {TARGET_FRICTION:g}: worst {worst:.2f} ({_where(at)}), {missed} of "
            f"{len(vals)} rows at or above — {_status(missed == 0)}")


# --------------------------------------------------------------------------------- cross-check

def granmd_crosscheck_runner(threads):
    """The granmd side of ``lammps_reference.crosscheck`` for ``threads``."""
    from bench import scene_for

    def runner(positions, velocities, box, periodic, cutoff_factor, gamma, dt, steps, skin,
               neigh_every, seed, sizes=None, masses=None, **_):
        n = len(positions)
        grains = [] if sizes is None else bidisperse_keys(box, sizes, masses)
        scene = scene_for(n, n / (box[0] * box[1]), gamma, [
            f"system.lx={box[0]!r}", f"system.ly={box[1]!r}", f"dynamics.dt={dt!r}",
            f"system.cutoff_factor={cutoff_factor!r}", f"neighbors.interval={neigh_every}",
            f"neighbors.radius_factor={(RC * cutoff_factor + skin) / (RC * cutoff_factor)!r}",
            f"run.seed={seed}", *grains])
        assert periodic
        x = np.mod(np.asarray(positions, dtype=float), box)
        return run_granmd(scene, x, np.asarray(velocities, dtype=float), steps, threads, 0,
                          parallel=threads > 1,  # the parallel kernel even at small N
                          sizes=sizes, masses=masses)

    return runner


def cross_check(args):
    """lammps_reference.crosscheck (N = 64 ρ 0.16 and N = 1024 ρ 0.7, γ 0 and 100, 1 000 steps)
    and crosscheck_bidisperse (N = 1024 φ 0.6, γ 0 and 100) for every granmd thread count."""
    lines = ["| granmd threads | case | max abs Δx | max abs Δv | LAMMPS vs itself Δx | ok |",
             "|---|---|---|---|---|---|"]
    rows = []
    for t in args.threads:
        runner = granmd_crosscheck_runner(t)
        for r in (lref.crosscheck(runner, steps=1000, dt=DT, seed=SEED)
                  + lref.crosscheck_bidisperse(runner, steps=1000, dt=DT, seed=SEED)):
            rows.append({"threads": t, **r})
            lines.append(f"| {t} | {r['case']} | {r['max_dx']:.2e} | {r['max_dv']:.2e} | "
                         f"{r['lammps_self']:.2e} | {'yes' if r['ok'] else '**no**'} |")
    lines.append("")
    lines.append("Same start (wca_scene, seed 1; bidisperse: bidisperse_scene, seed 1, 1 : 1.4, "
                 "50 : 50, m ∝ d²), 1 000 steps, dt 0.001, neighbour radius 3·r_c (LAMMPS skin "
                 "2·r_c, every 10 check yes; granmd interval 10; bidisperse: the skin 2·r_c added "
                 "to each pair's contact distance); ok: max |Δx| ≤ 1e-8 and max |Δv| ≤ 1e-6. "
                 "LAMMPS vs itself: skin 0.3, every 1 (summation order).")
    return lines, rows


# ------------------------------------------------------------------------------------- plot

def plot(cases, args, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = [c for c in cases if c.kind == "grid"]
    panels = sorted({(c.skin, c.density) for c in grid})
    if not panels:
        return False
    skins = sorted({p[0] for p in panels})
    rhos = sorted({p[1] for p in panels})
    fig, axes = plt.subplots(len(skins), len(rhos), figsize=(5 * len(rhos), 4 * len(skins)),
                             squeeze=False, sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for (skin, rho), ax in ((p, axes[skins.index(p[0])][rhos.index(p[1])]) for p in panels):
        for i, key in enumerate(engines(args)):
            for gamma, style in zip(GAMMAS, ("-", "--")):
                cs = sorted((c for c in grid if (c.skin, c.density, c.gamma) == (skin, rho, gamma)),
                            key=lambda c: c.n)
                if cs:
                    ax.loglog([c.n for c in cs], [c.ns(key) for c in cs], style, marker="o",
                              color=colors[i % len(colors)],
                              label=f"{engine_label(key)}, γ={gamma:g}")
        ax.set_title(f"ρ = {rho:g}, skin {skin}")
        ax.set_xlabel("N")
        ax.set_ylabel("ns / particle-step")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return True


# -------------------------------------------------------------------------------------- main

def parse_args(argv=None):
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sizes", type=int, nargs="+",
                   help="N of the grid cases (default 4096 16384 65536 262144 1048576)")
    p.add_argument("--densities", type=float, nargs="+", default=[0.16, 0.7])
    p.add_argument("--skins", nargs="+", choices=sorted(SKINS), default=["default", "wide"],
                   help="default: granmd radius 1.3·r_c / LAMMPS skin 0.3·r_c every 1; wide: "
                        "radius 3·r_c / skin 2·r_c every 10 (both engines: rebuild on "
                        "displacement)")
    p.add_argument("--threads", type=int, nargs="+", default=[1, 2], help="granmd threads")
    p.add_argument("--lammps-threads", type=int, nargs="+", default=[],
                   help="add LAMMPS OpenMP runs with these thread counts (serial always runs)")
    p.add_argument("--repeats", type=int, help="alternating rounds per case (default 3)")
    p.add_argument("--target", type=float,
                   help="seconds of serial LAMMPS's timed run, grid cases (default 1.0)")
    p.add_argument("--quick", action="store_true",
                   help="sizes 4096 16384, repeats 1, target 0.3 s (unless given)")
    p.add_argument("--bidisperse-sizes", type=int, nargs="*", default=[16384],
                   help="N of the two-size cases (1 : 1.4, 50 : 50, m ∝ d²; default 16384; none "
                        "given: no such case)")
    p.add_argument("--bidisperse-area-fraction", type=float, default=0.6,
                   help="area fraction of the two-size cases (default 0.6)")
    p.add_argument("--friction", action="store_true",
                   help="add the frictional cases (issue 18): LAMMPS pair granular hooke + "
                        "linear_history + nve/sphere disc against granmd with [friction]")
    p.add_argument("--friction-sizes", type=int, nargs="+",
                   help="N of the frictional cases (default 4096 65536; --quick: 4096)")
    p.add_argument("--friction-gammas", type=float, nargs="+", default=list(GAMMAS),
                   help="normal damping γ_n of the frictional cases (γ_t = γ_n/2; default 0 "
                        "100)")
    p.add_argument("--only", choices=["contact"],
                   help="contact: only the contact-law rows of bench_vs_lammps_contact.py "
                        "(hooke + coeff_restitution + linear_history + rolling sds against "
                        "LAMMPS pair granular)")
    p.add_argument("--contact-sizes", type=int, nargs="+", default=[65536],
                   help="--only contact: N of the packings (default 65536)")
    p.add_argument("--no-grid", action="store_true",
                   help="skip the WCA grid cases (--sizes × --densities)")
    p.add_argument("--no-default", action="store_true", help="skip the default-scene case")
    p.add_argument("--no-timing", action="store_true", help="no timings (with --cross-check)")
    p.add_argument("--cross-check", action="store_true",
                   help="granmd vs LAMMPS from a shared state, 1 000 steps")
    p.add_argument("--plot", metavar="PATH", help="PNG of ns/particle-step against N")
    p.add_argument("--json", metavar="PATH", help="all raw timings")
    p.add_argument("--docs", metavar="FILE",
                   help="also write what is printed on stdout to FILE (Markdown, under a line "
                        "naming the command, date, commit and machine), e.g. "
                        "docs/generated/bench_vs_lammps.md")
    p.add_argument("--default-steps", type=int, default=DEFAULT_STEPS, help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    quick = {"sizes": [4096, 16384], "repeats": 1, "target": 0.3, "friction_sizes": [4096]}
    full = {"sizes": [4096, 16384, 65536, 262144, 1048576], "repeats": 3, "target": 1.0,
            "friction_sizes": [4096, 65536]}
    for name, value in (quick if args.quick else full).items():
        if getattr(args, name) is None:
            setattr(args, name, value)
    args.lammps_threads = [1] + sorted(set(args.lammps_threads) - {1})
    args.threads = list(dict.fromkeys(args.threads))
    import numba

    if max(args.threads) > numba.config.NUMBA_NUM_THREADS:
        p.error(f"--threads: numba has {numba.config.NUMBA_NUM_THREADS} threads")
    return args


def main(argv=None):
    args = parse_args(argv)
    if not lref.lammps_available():
        sys.exit("lammps is not installed: pip install 'lammps[mpi]'")
    with Recorder(args.docs):
        if args.only == "contact":
            import bench_vs_lammps_contact

            print(machine_line() + "\n")
            bench_vs_lammps_contact.report(args)
        else:
            report(args)


def report(args):
    """Cross-check, timings, table, notes and targets, printed as Markdown; plot and JSON."""
    out = [machine_line(), "command: " + shlex.join([sys.executable, *sys.argv]), ""]
    print("\n".join(out), flush=True)
    record = {"machine": out[0], "command": sys.argv, "args": vars(args)}

    if args.cross_check:
        lines, rows = cross_check(args)
        print("\n".join(lines) + "\n", flush=True)
        record["cross_check"] = rows

    if not args.no_timing:
        cases = []
        if not args.no_default:
            cases += [Case("default", 64, 0.16, g, "default") for g in GAMMAS]
        if not args.no_grid:
            cases += [Case("grid", n, rho, g, skin) for skin in args.skins
                      for rho in args.densities for n in args.sizes for g in GAMMAS]
        cases += [Case("bidisperse", n, math.nan, g, skin,
                       area_fraction=args.bidisperse_area_fraction)
                  for skin in args.skins for n in args.bidisperse_sizes for g in GAMMAS]
        if args.friction:
            phi = lref.FRICTION_AREA_FRACTION
            cases += [Case("friction", n, lref.density_for_area_fraction(phi), g, skin,
                           area_fraction=phi)
                      for skin in args.skins for n in args.friction_sizes
                      for g in args.friction_gammas]
        t_all = time.perf_counter()
        for i, c in enumerate(cases, 1):
            time_case(c, args)
            print(f"[{i}/{len(cases)}] {c.label} {_where(c)} steps {c.steps}: "
                  + ", ".join(f"{engine_label(k)} {c.median(k):.3f} s" for k in engines(args)
                              if c.walls.get(k)),
                  file=sys.stderr, flush=True)
        plain = [c for c in cases if c.kind != "friction"]
        friction = [c for c in cases if c.kind == "friction"]
        if plain:
            print("\n".join(table(plain, args)) + "\n")
            print("\n".join(notes(args)) + "\n")
        if friction:
            print("Frictional disks (issue 18):\n")
            print("\n".join(friction_table(friction, args)) + "\n")
            print("\n".join(friction_notes(args)) + "\n")
        print("Targets:\n" + "\n".join(targets(cases, args)))
        print(f"\ntotal benchmark time {time.perf_counter() - t_all:.0f} s", flush=True)
        record["cases"] = [{"kind": c.kind, "n": c.n, "density": c.density, "gamma": c.gamma,
                            "area_fraction": c.area_fraction,
                            "skin": c.skin, "steps": c.steps, "walls": c.walls,
                            "neighbor_builds": c.builds,
                            "contacts_per_grain": c.contacts, "skipped": c.skipped,
                            "lammps_calibration_s_per_step": c.calibration,
                            "median_s": {k: c.median(k) for k in c.walls},
                            "ns_per_particle_step": {k: c.ns(k) for k in c.walls}}
                           for c in cases]
        if args.plot and plot(cases, args, args.plot):
            print(f"plot: {args.plot}")

    if args.json:
        Path(args.json).write_text(json.dumps(record, indent=1, default=float) + "\n")
        print(f"json: {args.json}")


if __name__ == "__main__":
    main()
