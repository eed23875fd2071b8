"""Stepping speed of this checkout against another one (a worktree of an older commit: 90de96c,
the layout before the engine became a package of factories; 7ec8bab, the last commit before the
contact laws, for the WCA kernel they must leave as it was), the same scenes timed alternately
so that the machine's drift hits both alike.

Each timing is one fresh process per checkout (``PYTHONPATH`` selects the code) that builds the
scene, starts it (compiling or loading the kernel), warms up, then times ``Simulation.advance``
over a fixed number of steps with the buffers drained — the stepping alone, no output. Reported:
the median ns per particle-step of each checkout over ``--rounds``, their ratio, and the median
of each round's ratio (the two timings of a round are back to back, so the load's drift between
rounds, large on a shared machine, cancels in it).

    git worktree add --detach /tmp/granmd-base 7ec8bab
    python scripts/bench_ab.py --base /tmp/granmd-base --docs docs/generated/bench_ab.md
    python scripts/bench_ab.py --base /tmp/granmd-base --asm --docs docs/generated/bench_ab_asm.md
    python scripts/bench_ab.py --base /tmp/granmd-base --asm --scene configs/drum.toml

``--asm`` compares the compiled code instead of timing it: each checkout compiles the WCA
scenes of the first two sizes afresh (an empty numba cache of its own) and hands back the
machine code of the step loop (``Kernel.run_chunk``) and of the force pass
(``Kernel.compute_forces``), with symbol names, stack offsets, registers, labels and assembler
directives left out, so that code moved between modules compares equal; the table says whether
each is the same instruction for instruction, the instruction counts, and which instructions
the difference is made of.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

from docs_output import ROOT, Recorder, commit

#: (grains, number density, γ, steps timed): the three sizes the stepping must keep its speed at.
CASES = [(64, 0.16, 100.0, 200_000), (4096, 0.7, 100.0, 4_000), (262_144, 0.7, 100.0, 60)]

TIMER = r"""
import json, math, sys, time
from granmd import config
from granmd.simulation import Simulation
n, rho, gamma, steps = json.loads(sys.argv[1])
side = math.sqrt(n / rho)
sc = config.load_scene(None, [f"system.n_particles={n}", f"system.lx={side}",
    f"system.ly={side}", f"dynamics.damping={gamma}", "output.steps_per_display=1000000000",
    "output.observables_every=1000000000", "run.steps=1000000000", "run.threads=1"])
sim = Simulation(sc, threads=1)
sim.start()
def to(end):
    while sim.step < end:
        status = int(sim.advance(end))
        assert status < 10, status
        sim.take_observables(); sim.take_frames(); sim.take_events()
to(max(steps // 10, 10))
t0 = time.perf_counter(); start = sim.step
to(start + steps)
print(json.dumps(1e9 * (time.perf_counter() - t0) / (steps * n)))
"""


ASM = r"""
import json, math, re, sys
from granmd import config
from granmd.simulation import Simulation
case = json.loads(sys.argv[1])
if isinstance(case[0], str):  # a scene file and its overrides
    sc = config.load_scene(case[0], case[1] + ["run.threads=1"])
else:
    n, rho, gamma = case
    side = math.sqrt(n / rho)
    sc = config.load_scene(None, [f"system.n_particles={n}", f"system.lx={side}",
        f"system.ly={side}", f"dynamics.damping={gamma}", "output.steps_per_display=1000000000",
        "output.observables_every=1000000000", "run.steps=1000000000", "run.threads=1"])
sim = Simulation(sc, threads=1)
sim.start()
out = {}
for name in ("run_chunk", "compute_forces"):
    lines = []
    for asm in getattr(sim.kernel, name).inspect_asm().values():
        for ln in asm.splitlines():
            s = ln.split("#")[0].strip()
            if not s or s.startswith(".") or s.endswith(":"):
                continue
            s = re.sub(r'"[^"]*"|_ZN[0-9A-Za-z_$]+', "SYM", s)
            s = re.sub(r"-?\d*\(%rsp\)", "STACK", s)
            s = re.sub(r"%[a-z0-9]+", "REG", s)
            s = re.sub(r"\.L[A-Za-z_]*[0-9_]+", "LABEL", s)
            lines.append(s)
    out[name] = lines
print(json.dumps(out))
"""


def machine_code(tree: Path, case) -> dict:
    """{function: normalised instructions} of ``case``'s WCA kernel compiled afresh in ``tree``."""
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_CACHE_DIR=cache, PYTHONHASHSEED="0")
        out = subprocess.run([sys.executable, "-c", ASM, json.dumps(case[:3])], env=env,
                             check=True, capture_output=True, text=True, cwd=tree)
    return json.loads(out.stdout.strip().splitlines()[-1])


def compare_code(trees, scenes=()) -> None:
    """Print the ``--asm`` table: each function of each of the first two cases (or of the
    ``--scene`` files), base against this."""
    from collections import Counter

    what = ("the kernels of " + ", ".join(scenes) if scenes
            else "Compiled WCA kernel")
    print(f"{what}, {base_commit(trees['base'])} (base) against {commit()} (this), "
          "serial" + ("" if scenes else ", γ = 100") + "; instructions with symbols, stack "
          "offsets, registers and labels left out:\n")
    print(f"| {'scene' if scenes else 'N'} | function | base instructions | this instructions | "
          "same code | this − base by instruction |")
    print("|---|---|---|---|---|---|")
    cases = ([(str((ROOT / s).resolve()), ['initial.file=""']) for s in scenes] if scenes
             else CASES[:2])
    for label, case in zip(scenes or [c[0] for c in cases], cases):
        code = {name: machine_code(tree, case) for name, tree in trees.items()}
        print(f"{label}: compiled in both checkouts", file=sys.stderr)
        for fn in ("run_chunk", "compute_forces"):
            a, b = code["base"][fn], code["this"][fn]
            ca = Counter(x.split()[0] for x in a)
            cb = Counter(x.split()[0] for x in b)
            delta = {k: cb[k] - ca[k] for k in sorted(set(ca) | set(cb)) if cb[k] != ca[k]}
            shown = ", ".join(f"{k} {v:+d}" for k, v in sorted(delta.items(),
                                                              key=lambda t: -abs(t[1])))
            print(f"| {label} | {fn} | {len(a)} | {len(b)} | {'yes' if a == b else 'no'} | "
                  f"{shown or '–'} |")


def timing(tree: Path, case) -> float:
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-c", TIMER, json.dumps(case)], env=env, check=True,
                         capture_output=True, text=True, cwd=tree)
    return json.loads(out.stdout.strip().splitlines()[-1])


def base_commit(tree: Path) -> str:
    return subprocess.run(["git", "-C", str(tree), "describe", "--always", "--abbrev=7"],
                          capture_output=True, text=True).stdout.strip() or str(tree)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--base", type=Path, default=Path("/tmp/granmd-base"))
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--asm", action="store_true",
                    help="compare the compiled machine code instead of timing (see above)")
    ap.add_argument("--scene", action="append", default=[], metavar="FILE",
                    help="--asm: compare the kernels of these scene files (relative to the "
                         "checkout, started without initial.file) instead of the WCA ones")
    ap.add_argument("--docs", metavar="FILE", help="also write the table as Markdown to FILE")
    args = ap.parse_args()
    trees = {"base": args.base.resolve(), "this": ROOT}
    if args.asm:
        with Recorder(args.docs):
            compare_code(trees, tuple(args.scene))
        return
    times = {(name, c[0]): [] for name in trees for c in CASES}
    for r in range(args.rounds):
        for case in CASES:
            for name in (("base", "this") if r % 2 == 0 else ("this", "base")):
                times[(name, case[0])].append(timing(trees[name], case))
                print(f"round {r + 1} N={case[0]} {name}: {times[(name, case[0])][-1]:.2f} "
                      f"ns/particle-step", file=sys.stderr)
    with Recorder(args.docs):
        print(f"Stepping speed, {base_commit(args.base)} (base) against {commit()} (this), "
              f"medians of {args.rounds} alternating rounds, serial kernel, γ = 100:\n")
        print("| N | density | base ns/particle-step | this ns/particle-step | this / base | "
              "spread of this (min–max) | median of the rounds' this / base (min–max) |")
        print("|---|---|---|---|---|---|---|")
        for n, rho, _, _ in CASES:
            b = statistics.median(times[("base", n)])
            t = statistics.median(times[("this", n)])
            lo, hi = min(times[("this", n)]), max(times[("this", n)])
            # each round times both checkouts back to back: its ratio is what a drift of the
            # machine's load between rounds does not reach
            per = [x / y for x, y in zip(times[("this", n)], times[("base", n)])]
            print(f"| {n} | {rho} | {b:.2f} | {t:.2f} | {t / b:.3f} | {lo:.2f}–{hi:.2f} | "
                  f"{statistics.median(per):.3f} ({min(per):.3f}–{max(per):.3f}) |")


if __name__ == "__main__":
    main()
