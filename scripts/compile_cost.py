"""What each jitted function costs to compile, on a fresh numba cache: the seconds numba spends
in each dispatcher's compilation, exclusive of the functions it compiles on the way (numba's
``numba:compile`` events), for the scenes given (default: the three seed scenes).

    python scripts/compile_cost.py [SCENE.toml ...] [--docs docs/generated/compile_cost.md]

Each scene runs in its own process with its own empty ``NUMBA_CACHE_DIR``, so every row is a
cold compile; the kernel is started and stepped 100 steps, as a first ``granmd run`` does.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

from docs_output import ROOT, Recorder

ONE = r"""
import json, sys, time
from numba.core import event as ev
from granmd import config
from granmd.simulation import Simulation
scene = config.load_scene(sys.argv[1], ["run.steps=100"])
rec = ev.RecordingListener()
with ev.install_listener("numba:compile", rec):
    t0 = time.perf_counter()
    sim = Simulation(scene)
    sim.start()
    sim.run_until(100)
    total = time.perf_counter() - t0
stack, excl = [], {}
for ts, e in rec.buffer:
    name = e.data["dispatcher"].py_func.__qualname__
    if e.is_start:
        stack.append([name, ts, 0.0])
    else:
        n, t_start, child = stack.pop()
        excl[n] = excl.get(n, 0.0) + (ts - t_start) - child
        if stack:
            stack[-1][2] += ts - t_start
print(json.dumps({"total": total, "functions": excl}))
"""


def short(name: str) -> str:
    """``make_loop.<locals>.run_chunk_c07175afbc70`` → ``loop: run_chunk``."""
    parts = name.split(".<locals>.")
    leaf = parts[-1].rsplit("_", 1)[0] if len(parts[-1].rsplit("_", 1)[-1]) == 12 else parts[-1]
    return f"{parts[0].removeprefix('make_').removeprefix('_make_')}: {leaf}" if len(parts) > 1 \
        else leaf


def measure(scene: str) -> dict:
    with tempfile.TemporaryDirectory() as cache:
        out = subprocess.run([sys.executable, "-c", ONE, scene], check=True, capture_output=True,
                             text=True, env=dict(os.environ, NUMBA_CACHE_DIR=cache), cwd=ROOT)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenes", nargs="*", default=["configs/default.toml", "configs/kicks.toml",
                                                  "configs/silo.toml"])
    ap.add_argument("--top", type=int, default=12)
    ap.add_argument("--docs", metavar="FILE", help="also write the tables as Markdown to FILE")
    args = ap.parse_args()
    results = {s: measure(s) for s in args.scenes}
    with Recorder(args.docs):
        for scene, r in results.items():
            fns = sorted(r["functions"].items(), key=lambda kv: -kv[1])
            print(f"`{scene}`, cold: {r['total']:.2f} s from Simulation() to step 100, "
                  f"{sum(r['functions'].values()):.2f} s of it compiling "
                  f"({len(fns)} functions):\n")
            print("| function | compile s (exclusive) |")
            print("|---|---|")
            for name, t in fns[:args.top]:
                print(f"| {short(name)} | {t:.2f} |")
            rest = sum(t for _, t in fns[args.top:])
            print(f"| the other {max(len(fns) - args.top, 0)} | {rest:.2f} |\n")


if __name__ == "__main__":
    main()
