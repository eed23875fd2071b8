"""Time to first result (issue 16): cold and warm starts on a fresh numba cache, and references.

Every command runs in a subprocess on one fresh ``NUMBA_CACHE_DIR`` per repeat: the default
scene cold, then kicks and silo (each a new kind of scene) on the same cache, then the same three
warm; ``granmd --help``; ``granmd analyze`` of a 100-step file; and two references measured in
the same run: the first-call compile of a brute-force WCA + damping velocity-Verlet numba loop,
and ``python -c "import numpy, h5py, numba"``. Medians of ``--repeats``; ratios to the references.

    python scripts/startup.py --docs docs/generated/startup.md
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from docs_output import Recorder  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
GRANMD = [sys.executable, "-m", "granmd"]
SCENES = ("default", "kicks", "silo")

REFERENCE = r'''
import time, numpy as np
from numba import njit
@njit(cache=False)
def loop(x, v, f, steps, dt, lx, gamma):
    n = x.shape[0]
    rc2 = 2.0 ** (1.0 / 3.0)
    for s in range(steps):
        for i in range(n):
            for k in range(2):
                v[i, k] += 0.5 * dt * f[i, k]
                x[i, k] += dt * v[i, k]
                x[i, k] -= lx * np.floor(x[i, k] / lx)
                f[i, k] = 0.0
        for i in range(n):
            for j in range(i + 1, n):
                dx = x[i, 0] - x[j, 0]
                dy = x[i, 1] - x[j, 1]
                dx -= lx * np.rint(dx / lx)
                dy -= lx * np.rint(dy / lx)
                r2 = dx * dx + dy * dy
                if r2 < rc2:
                    ir6 = 1.0 / (r2 * r2 * r2)
                    fr = 24.0 * ir6 * (2.0 * ir6 - 1.0) / r2
                    fd = -gamma * ((v[i, 0] - v[j, 0]) * dx + (v[i, 1] - v[j, 1]) * dy) / r2
                    f[i, 0] += (fr + fd) * dx
                    f[i, 1] += (fr + fd) * dy
                    f[j, 0] -= (fr + fd) * dx
                    f[j, 1] -= (fr + fd) * dy
        for i in range(n):
            for k in range(2):
                v[i, k] += 0.5 * dt * f[i, k]
n = 64
x = np.random.default_rng(1).random((n, 2)) * 20.0
t0 = time.perf_counter()
loop(x, np.zeros((n, 2)), np.zeros((n, 2)), 1, 1e-3, 20.0, 100.0)
print(time.perf_counter() - t0)
'''


def wall(cmd, env, cwd) -> float:
    t0 = time.perf_counter()
    out = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    seconds = time.perf_counter() - t0
    if out.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed:\n{out.stderr}")
    return seconds


def one_round(work: Path) -> dict:
    """One repeat on a fresh numba cache: wall seconds of each row."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(work / "numba"))
    got = {}
    for temp in ("cold", "warm"):
        for name in SCENES:
            out = work / f"{name}.h5"
            got[f"{name} {temp}"] = wall(GRANMD + ["run", str(ROOT / "configs" / f"{name}.toml"),
                                                   "--set", "run.steps=100", "-o", str(out),
                                                   "--force", "-q"], env, work)
    got["help"] = wall(GRANMD + ["--help"], env, work)
    got["analyze"] = wall(GRANMD + ["analyze", str(work / "default.h5")], env, work)
    ref = subprocess.run([sys.executable, "-c", REFERENCE], env=env, capture_output=True,
                         text=True, check=True)
    got["reference compile"] = float(ref.stdout.split()[-1])
    got["reference import"] = wall([sys.executable, "-c", "import numpy, h5py, numba"], env, work)
    return got


ROWS = [("default cold", "`granmd run configs/default.toml --set run.steps=100` (cold)", "compile"),
        ("kicks cold", "then `configs/kicks.toml` (new kind of scene)", "compile"),
        ("silo cold", "then `configs/silo.toml`", "compile"),
        ("default warm", "default again (warm, 100 steps)", "import"),
        ("kicks warm", "kicks again (warm)", "import"),
        ("silo warm", "silo again (warm)", "import"),
        ("help", "`granmd --help`", "import"),
        ("analyze", "`granmd analyze` of a 100-step file", "import"),
        ("reference compile", "reference: brute-force WCA + damping velocity-Verlet numba loop, "
                              "first call (compile)", "compile"),
        ("reference import", 'reference: `python -c "import numpy, h5py, numba"`', "import")]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--docs", metavar="FILE", help="also write the table to FILE (Markdown)")
    args = ap.parse_args()
    rounds = []
    for k in range(args.repeats):
        with tempfile.TemporaryDirectory() as tmp:
            rounds.append(one_round(Path(tmp)))
        print(f"round {k + 1}/{args.repeats} done", file=sys.stderr)
    med = {key: statistics.median(r[key] for r in rounds) for key in rounds[0]}
    with Recorder(args.docs):
        print(f"Wall seconds, median of {args.repeats} rounds, each on a fresh `NUMBA_CACHE_DIR`"
              f" (the cold rows compile; the warm rows load from that cache). The ratio is to the "
              f"reference of the same kind measured in the same run.\n")
        print("| command | wall (s) | ratio to reference |")
        print("|---|---|---|")
        for key, text, ref in ROWS:
            ratio = med[key] / med[f"reference {ref}"]
            shown = "—" if key.startswith("reference") else f"{ratio:.1f}× {ref}"
            print(f"| {text} | {med[key]:.2f} | {shown} |")


if __name__ == "__main__":
    main()
