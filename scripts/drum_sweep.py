"""The rotating drum at several rotation rates (docs/geometry_drum.md): configs/drum.toml run at
Froude numbers Fr = Ω²R/g, each analysed by `granmd analyze`'s drum section
(granmd/analysis/drum.py), with a table and a figure.

    python scripts/drum_sweep.py run out-drum                # the runs (skips finished ones)
    python scripts/drum_sweep.py table out-drum --docs docs/generated/drum_sweep.md \\
        --images docs/generated

Each point is the scene with ``walls[0].angular_velocity`` = Ω = √(Fr·g/R), run for 60τ of
settling and then a rotation of 3 rad (``run.steps``), a frame every 1/150 of the run, from the
scene's own start (the grains inserted at random in the lower part of the circle, the same for
every point: the same ``run.seed``); `granmd analyze` finds the steady window (MSER-5 on θ(t)).
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import tomli_w

ROOT = Path(__file__).resolve().parent.parent
FROUDE = (0.001, 0.003, 0.01, 0.03)
SETTLE = 60.0
TURN = 3.0


def point_scene(base: dict, froude: float) -> dict:
    """The base scene (a TOML dict) at Froude number ``froude``."""
    scene = {k: (dict(v) if isinstance(v, dict) else v) for k, v in base.items()}
    drum = dict(base["walls"][0])
    g = base["gravity"]["g"]
    omega = math.sqrt(froude * g / drum["radius"])
    drum["angular_velocity"] = round(omega, 6)
    scene["walls"] = [drum, *base["walls"][1:]]
    dt = base["dynamics"]["dt"]
    steps = int(round((SETTLE + TURN / omega) / dt / 1000.0)) * 1000
    scene["run"] = {**base.get("run", {}), "steps": steps, "threads": 1}
    scene["output"] = {**base.get("output", {}), "path": f"fr-{froude:g}.h5",
                       "steps_per_display": steps // 150, "observables_every": 100}
    return scene


def run(directory: Path, base_path: Path) -> None:
    directory.mkdir(parents=True, exist_ok=True)
    base = tomllib.loads(base_path.read_text())
    python = sys.executable
    for fr in FROUDE:
        scene = point_scene(base, fr)
        name = f"fr-{fr:g}"
        (directory / f"{name}.toml").write_text(tomli_w.dumps(scene))
        print(f"{name}: Ω = {scene['walls'][0]['angular_velocity']:g}, "
              f"{scene['run']['steps']} steps", file=sys.stderr, flush=True)
        subprocess.run([python, "-m", "granmd", "run", f"{name}.toml", "--resume"],
                       cwd=directory, check=True)


def main(argv=None) -> int:
    argv = sys.argv if argv is None else [sys.argv[0], *argv]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("what", choices=["run", "table"])
    ap.add_argument("directory", type=Path)
    ap.add_argument("--scene", type=Path, default=ROOT / "configs" / "drum.toml")
    ap.add_argument("--docs", metavar="FILE", help="table: also write the tables to FILE")
    ap.add_argument("--images", type=Path, metavar="DIR", help="table: the figure into DIR")
    args = ap.parse_args(argv[1:])
    if args.what == "run":
        run(args.directory, args.scene)
        return 0
    from drum_table import tables

    return tables(args.directory, args.scene, args.docs, args.images, argv)


if __name__ == "__main__":
    sys.exit(main())
