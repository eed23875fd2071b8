"""granmd's speed: ns per particle-step over N, density and damping; the default scene's wall
time; the cost of each effect; the assembled kernel against a hand-written one.

Timings exclude compilation (each kernel is compiled or loaded, then warmed up) and output
(the stepping alone, via Simulation.advance); each number is the median of --repeats runs.

    python scripts/bench.py                 # the full table (a few minutes)
    python scripts/bench.py --quick         # N ≤ 65 536, fewer repeats
    python scripts/bench.py --threads 2     # the parallel kernel
    python scripts/bench.py --only output   # what writing the file costs
    python scripts/bench.py --only sizes    # a mixture of two sizes against one size
    python scripts/bench.py --only friction # friction and rotation on against off
    python scripts/bench.py --only fields   # granmd analyze --fields against the run's stepping
    python scripts/bench.py --only contact  # hooke against WCA, with friction and rolling
    python scripts/bench.py --only shear    # a Lees–Edwards box against the periodic one
    python scripts/bench.py --only contacts # writing the contact tables; analyze --contacts
    python scripts/bench.py --only images   # what the image counts of a periodic box cost
    python scripts/bench.py --only walls    # a rotating drum of [[walls]] against the silo
    python scripts/bench.py --docs docs/generated/bench.md   # also as the manual's page part
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import time

import numba
import numpy as np
from docs_output import Recorder

from granmd import config
from granmd.simulation import Simulation


def scene_for(n: int, density: float, gamma: float, extra=()):
    side = math.sqrt(n / density)
    return config.load_scene(None, [
        f"system.n_particles={n}", f"system.lx={side}", f"system.ly={side}",
        f"dynamics.damping={gamma}", "output.steps_per_display=1000000000",
        "output.observables_every=1000000000", "run.steps=1000000000", *extra])


def advance_drained(sim, end: int) -> None:
    """Advance ``sim`` to step ``end``, emptying its buffers after each chunk (nothing is
    written); a fault raises."""
    status = sim.run_until(end)
    if status.is_fault:
        raise RuntimeError(f"granmd fault at step {sim.step}: {status.description}")


def time_stepping(sc, steps: int, repeats: int, threads: int, warmup: int = 200) -> list[float]:
    """Seconds for ``steps`` steps, ``repeats`` times, from one started state (after warm-up)."""
    sim = Simulation(sc, threads=threads)
    sim.start()
    advance_drained(sim, warmup)
    out = []
    for _ in range(repeats):
        end = sim.step + steps
        t0 = time.perf_counter()
        advance_drained(sim, end)
        out.append(time.perf_counter() - t0)
    return out


def ns_per_particle_step(sc, steps, repeats, threads) -> float:
    t = statistics.median(time_stepping(sc, steps, repeats, threads))
    return 1e9 * t / (steps * sc.system.n_particles)


def steps_for(n: int, quick: bool) -> int:
    budget = 2e8 if not quick else 6e7  # particle-steps per timing
    return int(min(20000, max(20, budget / n)))


def table_scaling(args):
    sizes = [64, 4096, 65536] + ([] if args.quick else [262144])
    rows = []
    for density in (0.16, 0.7):
        for n in sizes:
            cells = []
            for gamma in (0.0, 100.0):
                sc = scene_for(n, density, gamma)
                cells.append(ns_per_particle_step(sc, steps_for(n, args.quick), args.repeats,
                                                  args.threads))
            rows.append((n, density, cells[0], cells[1], cells[1] / cells[0]))
            print(f"| {n} | {density} | {cells[0]:.1f} | {cells[1]:.1f} | {cells[1] / cells[0]:.2f} |",
                  flush=True)
    return rows


def default_scene(args):
    """The default scene's 68 000 steps: stepping alone, and the whole `granmd run` wall time."""
    import os
    import tempfile

    from granmd.run.runner import Run

    sc = config.load_scene(None)
    res = {}
    for gamma in (0.0, 100.0):
        s = config.load_scene(None, [f"dynamics.damping={gamma}", "output.steps_per_display=1000000",
                                     "output.observables_every=1000000"])
        res[gamma] = statistics.median(time_stepping(s, 68000, args.repeats, args.threads, 0))
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "out.h5")
        full = []
        for _ in range(args.repeats):
            s = sc.model_copy(update={"output": sc.output.model_copy(update={"path": out})})
            r = Run(s, force=True, quiet=True).execute()
            full.append((r.stepping_seconds, r.wall_seconds))
    step_full = statistics.median(f[0] for f in full)
    wall_full = statistics.median(f[1] for f in full)
    print(f"| default scene, γ = 0, stepping only | {res[0.0]:.3f} s |")
    print(f"| default scene, γ = 100, stepping only | {res[100.0]:.3f} s |")
    print(f"| `granmd run configs/default.toml` (γ = 100, every step written): stepping | "
          f"{step_full:.3f} s |")
    print(f"| same, whole run incl. output and start-up (kernel cached) | {wall_full:.3f} s |")


EFFECTS = {
    "repulsion only (γ = 0)": ("dynamics.damping=0",),
    "repulsion + damping (default)": (),
    "+ kicks": ("kicks.enabled=true",),
    "+ close cutoff": ("safeguards.close_cutoff=true",),
    "+ temperature reduction": ("safeguards.temperature_reduction=true",),
    "+ slow time down": ("safeguards.slow_time_down=true",),
    "+ adaptive step": ("dynamics.adaptive=true",),
    "silo (walls, gravity, re-feed)": ("silo.enabled=true",),
    "default scene, every effect off explicitly": (
        "kicks.enabled=false", "silo.enabled=false", "safeguards.close_cutoff=false",
        "safeguards.temperature_reduction=false", "safeguards.slow_time_down=false",
        "dynamics.adaptive=false"),
}


def table_effects(args):
    n, density = 4096, 0.7
    steps = steps_for(n, args.quick)
    base = None
    for name, extra in EFFECTS.items():
        sc = scene_for(n, density, 100.0, extra)
        ns = ns_per_particle_step(sc, steps, args.repeats, args.threads)
        if name.startswith("repulsion + damping"):
            base = ns
        ratio = f"{ns / base:.2f}" if base else ""
        print(f"| {name} | {ns:.1f} | {ratio} |", flush=True)
    from bench_hand import hand_written

    ns_hand = hand_written(scene_for(n, density, 100.0), steps, args.repeats)
    print(f"| hand-written LJ + damping kernel (same list, same scheme) | {ns_hand:.1f} | "
          f"{ns_hand / base:.2f} |")


def sized_scene(n: int, area_fraction: float, gamma: float, grains=()):
    """A periodic scene of N grains at ``area_fraction`` (π⟨d²⟩/4 per grain), one size or the
    ``[grains]`` keys given."""
    probe = config.load_scene(None, list(grains))
    per_grain = math.pi * (probe.cutoff / 2) ** 2 * probe.mean_square_size
    return scene_for(n, area_fraction / per_grain, gamma, list(grains))


def alternating(scenes: dict, steps: int, args) -> tuple[dict, dict]:
    """The Simulations of ``scenes`` (name → scene), each started and warmed up, then timed in
    turns (so a change of machine load hits all alike): (name → median ns/particle-step,
    name → Simulation)."""
    sims = {}
    for name, sc in scenes.items():
        sim = Simulation(sc, threads=args.threads)
        sim.start()
        advance_drained(sim, 200)
        sims[name] = sim
    times = {name: [] for name in sims}
    for _ in range(args.repeats):
        for name, sim in sims.items():
            t0 = time.perf_counter()
            advance_drained(sim, sim.step + steps)
            times[name].append(time.perf_counter() - t0)
    return ({k: 1e9 * statistics.median(v) / (steps * sims[k].n) for k, v in times.items()},
            sims)


def table_sizes(args):
    """One size against a 1 : 1.4 mixture at the same area fraction, N = 65 536: medians of
    alternating runs (the two kernels take turns, so a change of machine load hits both)."""
    n, phi = 65536, 0.6
    steps = steps_for(n, args.quick)
    mixture = ('grains.dispersity="bidisperse"', "grains.size_ratio=1.4")
    for gamma in (0.0, 100.0):
        ns, sims = alternating({"one size": sized_scene(n, phi, gamma),
                                "1 : 1.4 mixture": sized_scene(n, phi, gamma, mixture)},
                               steps, args)
        pairs = {k: sim.counter("pairs") / n for k, sim in sims.items()}
        print(f"| {gamma:g} | {ns['one size']:.1f} | {pairs['one size']:.2f} | "
              f"{ns['1 : 1.4 mixture']:.1f} | {pairs['1 : 1.4 mixture']:.2f} | "
              f"{ns['1 : 1.4 mixture'] / ns['one size']:.2f} |", flush=True)


def table_friction(args):
    """Friction off against on (μ = 0.5, k_t and γ_t at their defaults, rotating grains), one
    size at area fraction 0.6, N = 65 536: medians of alternating runs, as table_sizes."""
    n, phi = 65536, 0.6
    steps = steps_for(n, args.quick)
    friction = ("friction.enabled=true", "friction.mu=0.5")
    for gamma in (0.0, 100.0):
        ns, sims = alternating({"off": sized_scene(n, phi, gamma),
                                "on": sized_scene(n, phi, gamma, friction)}, steps, args)
        on = sims["on"]
        contacts = 2 * int(np.count_nonzero(on.lists.xi[:on.counter("pairs")])) / n
        print(f"| {gamma:g} | {ns['off']:.1f} | {ns['on']:.1f} | {contacts:.2f} | "
              f"{ns['on'] / ns['off']:.2f} |", flush=True)


def table_output(args):
    """What writing the file costs: `granmd run`'s step loop (stepping, draining the buffers,
    HDF5 writes in the background appender, flushes, progress; start-up and the final
    checkpoint excluded) at the seed's strides (positions, velocities and observables every
    step) and sparser ones, against the same run writing nothing but the last frame, N ≥ 4096,
    density 0.7, γ = 100. Cost = loop(with output) / loop(without) − 1, medians; "kernel share"
    is 1 − stepping/loop of the run with output (time the main thread spends outside the
    kernel)."""
    import os
    import tempfile

    from granmd.run.runner import Run

    strides = [(1, 1), (10, 1), (100, 10)]

    def loop(sc):
        r = Run(sc, force=True, quiet=True).execute()
        return r.extra["loop_seconds"], r.stepping_seconds

    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "out.h5")
        for n in ([4096, 65536] if args.quick else [4096, 65536, 262144]):
            steps = int(max(50, min(2000, 4e7 / n)))
            common = [f"run.steps={steps}", f"output.path='{out}'"]
            quiet = scene_for(n, 0.7, 100.0, [f"output.steps_per_display={steps}",
                                              f"output.observables_every={steps}", *common])
            for frames, obs in strides:
                sc = scene_for(n, 0.7, 100.0, [f"output.steps_per_display={frames}",
                                               f"output.observables_every={obs}", *common])
                with_out, without, outside = [], [], []
                for _ in range(args.repeats):  # alternating, so drifts of the machine hit both
                    lp, st = loop(sc)
                    with_out.append(lp)
                    outside.append(1.0 - st / lp)
                    mb = os.path.getsize(out) / 1e6
                    without.append(loop(quiet)[0])
                a, b = statistics.median(with_out), statistics.median(without)
                print(f"| {n} | {frames} | {obs} | {steps} | {mb:.0f} | {a:.3f} s | {b:.3f} s | "
                      f"{100 * (a / b - 1):+.1f} % | {100 * statistics.median(outside):.1f} % |",
                      flush=True)


def table_fields(args):
    """``granmd analyze --fields`` (CoarseGrainedFields.compute: reading the frames, the grains'
    and the contacts' passes, the fields) on a run of N = 65 536 grains, density 0.7, γ = 100,
    with 100 frames (20 with --quick) every ``--frame-every`` steps, against the time that run
    spent stepping those frames (its ``stepping_seconds``, output excluded); both on one thread.
    The fields cost the same per frame whatever the stride, the stepping grows with it: the
    ratio is 2 at a stride of half the "steps a frame costs" column. Kernels compiled and the
    first frame's coarse-graining done before timing; medians of --repeats."""
    import os
    import tempfile

    from granmd.analysis.fields import CoarseGrainedFields
    from granmd.io.reader import RunFile
    from granmd.run.runner import Run

    n = 65536
    frames = 20 if args.quick else 100
    every = args.frame_every
    steps = frames * every
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "fields.h5")
        sc = scene_for(n, 0.7, 100.0, [f"run.steps={steps}", f"output.path='{out}'",
                                       f"output.steps_per_display={every}",
                                       f"output.observables_every={every}"])
        stepping = []
        for _ in range(max(1, args.repeats // 2)):
            stepping.append(Run(sc, force=True, quiet=True).execute().stepping_seconds)
        with RunFile(out) as run:
            CoarseGrainedFields(t_to=0.0).compute(run)  # compile (or load) and warm up
            times, cgf = [], None
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                cgf = CoarseGrainedFields(t_from=every * sc.dynamics.dt * 0.5).compute(run)
                times.append(time.perf_counter() - t0)
    step_s = statistics.median(stepping)  # the steps after frame 0 make the timed frames
    field_s = statistics.median(times)
    per_frame = field_s / cgf.frames
    per_step = step_s / steps
    print(f"| {n} | {cgf.frames} | {every} | {len(cgf.x)} × {len(cgf.y)} | {cgf.line_nodes} | "
          f"{cgf.contacts_per_frame / n:.2f} | {step_s:.2f} s | {field_s:.2f} s | "
          f"{field_s / step_s:.2f} | {1e3 * per_frame:.0f} ms | {per_frame / per_step:.0f} |",
          flush=True)


def tables(args):
    """Print the tables ``--only`` selects (all by default) as Markdown."""
    print(f"machine: {platform.processor() or platform.machine()}, {numba.config.NUMBA_NUM_THREADS} "
          f"cores; numba {numba.__version__}; threads {args.threads}; medians of {args.repeats}\n")
    if args.only in (None, "default"):
        print("| default scene (N = 64, 68 000 steps) | time |\n|---|---|")
        default_scene(args)
        print()
    if args.only in (None, "scaling"):
        print("| N | density | γ = 0 ns/particle-step | γ = 100 | ratio |\n|---|---|---|---|---|")
        table_scaling(args)
        print()
    if args.only in (None, "effects"):
        print("| N = 4096, density 0.7, γ = 100 | ns/particle-step | vs default |\n|---|---|---|")
        table_effects(args)
        print()
    if args.only in (None, "sizes"):
        print("| N = 65 536, area fraction 0.6: γ | one size ns/particle-step | listed pairs "
              "per grain | 1 : 1.4 mixture | listed pairs per grain | mixture / one size |\n"
              "|---|---|---|---|---|---|")
        table_sizes(args)
        print()
    if args.only in (None, "friction"):
        print("| N = 65 536, area fraction 0.6: γ | friction off ns/particle-step | on | "
              "contacts with history per grain | on / off |\n|---|---|---|---|---|")
        table_friction(args)
        print()
    if args.only in (None, "contact"):
        from bench_contact import HEADER, table_contact

        print(HEADER)
        table_contact(args, sized_scene, alternating, steps_for)
        print()
    if args.only in (None, "shear"):
        from bench_shear import HEADER as SHEAR_HEADER, table_shear

        print(SHEAR_HEADER)
        table_shear(args, sized_scene, alternating, steps_for)
        print()
    if args.only in (None, "fields"):
        print("| N | frames | frames every (steps) | grid | line nodes | contacts per grain | "
              "run: stepping those frames | `--fields` | fields / stepping | a frame's fields | "
              "steps a frame costs |\n|---|---|---|---|---|---|---|---|---|---|---|")
        table_fields(args)
        print()
    if args.only in (None, "contacts"):
        from bench_contacts import HEADER, table_contacts

        print(HEADER)
        table_contacts(args, scene_for)
        print()
    if args.only in (None, "images"):
        from bench_images import HEADER as IMAGES, table_images

        print(IMAGES)
        table_images(args, scene_for, advance_drained)
        print()
    if args.only in (None, "walls"):
        from bench_walls import HEADER as WALLS, table_walls

        print(WALLS)
        table_walls(args, advance_drained)
        print()
    if args.only in (None, "output"):
        print("| N | frames every | observables every | steps | file MB | step loop | without "
              "output | output cost | outside the kernel |\n|---|---|---|---|---|---|---|---|---|")
        table_output(args)


def main():
    ap = argparse.ArgumentParser(description="granmd benchmarks")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--repeats", type=int, default=None,
                    help="timed runs per number (default 5, --quick 3)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--only", choices=["scaling", "default", "effects", "sizes", "friction",
                                       "contact", "shear", "fields", "images", "output",
                                       "contacts", "walls"], default=None)
    ap.add_argument("--contact-steps", type=int, default=0,
                    help="--only contact: steps per timed run (default: as the other tables)")
    ap.add_argument("--frame-every", type=int, default=100,
                    help="--only fields: the run's frame stride in steps (default 100)")
    ap.add_argument("--docs", metavar="FILE",
                    help="also write the tables to FILE (Markdown, under a line naming the "
                         "command, date, commit and machine), e.g. docs/generated/bench.md")
    args = ap.parse_args()
    if args.repeats is None:
        args.repeats = 3 if args.quick else 5
    with Recorder(args.docs):
        tables(args)


if __name__ == "__main__":
    main()
