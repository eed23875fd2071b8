"""The vibrated bed's sweep over Γ = Aω²/g (docs/geometry_vibrated.md): configs/vibrated-bed.toml
with the floor's amplitude A = Γg/ω² (f kept), every run started from one settled bed.

    python scripts/vibrated_sweep.py bed-sweep

1. ``bed-settled.h5``: the scene's fresh start (grains at random in ``initial.region``, clear of
   the walls) falls and settles for ``--settle`` τ on a floor vibrating at Γ = 0.01 (the same
   kernel; its bed is at rest to a few 1e-4σ);
2. ``bed-G<Γ>.h5`` for each ``--gammas``: ``--periods`` periods of the floor from the settled bed.

Then ``granmd analyze DIR/bed-G*.h5 --vibrated-bed`` tabulates the centre-of-mass height.
"""

from __future__ import annotations

import argparse
import copy
import math
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

from granmd import run_to_file
from granmd.config import validate


def scene_at(base: dict, gamma: float, start: Path, steps: int, out: Path):
    data = copy.deepcopy(base)
    floor = data["walls"][0]["oscillate"]
    omega = 2.0 * math.pi * floor["frequency"]
    floor["amplitude"] = gamma * data["gravity"]["g"] / omega ** 2
    if start is not None:
        data["initial"] = {"file": str(start)}
    data["run"]["steps"] = steps
    data["output"]["path"] = str(out)
    return validate(data, f"vibrated sweep Γ = {gamma:g}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("out", type=Path)
    p.add_argument("--config", type=Path, default=ROOT / "configs" / "vibrated-bed.toml")
    p.add_argument("--gammas", type=float, nargs="+",
                   default=[0.25, 0.5, 0.8, 1.2, 1.5, 2.0, 3.0, 4.0])
    p.add_argument("--periods", type=int, default=100)
    p.add_argument("--settle", type=float, default=40.0)
    a = p.parse_args(argv)
    a.out.mkdir(parents=True, exist_ok=True)
    base = tomllib.loads(a.config.read_text())
    settled = a.out / "bed-settled.h5"
    dt, f = base["dynamics"]["dt"], base["walls"][0]["oscillate"]["frequency"]
    sc = scene_at(base, 0.01, None, int(round(a.settle / dt)), settled)
    if run_to_file(sc, force=True).exit_code:
        return 1
    for gamma in a.gammas:
        out = a.out / f"bed-G{gamma:g}.h5"
        sc = scene_at(base, gamma, settled, int(round(a.periods / f / dt)), out)
        result = run_to_file(sc, force=True)
        print(f"Γ = {gamma:g}: {out} ({result.exit_code and 'failed' or 'complete'})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
