"""A lattice start for a drum: grains of a 1 : 1.4 mixture on a triangular lattice in the lower part
of the drum's circle, at rest, written as an H5MD file for ``initial.file`` (the walls'
benchmark, scripts/bench_walls.py, and tests/test_drum_resume.py start from it; configs/drum.toml
inserts its grains itself):

    python scripts/drum_start.py configs/drum.toml drum-start.h5

The scene's first [[walls]] table is the drum (a circle, grains inside): its lattice sites are
the largest diameter (×1.02) apart, at least a large grain's radius (×1.05) inside the circle,
filled from the bottom up until there are ``system.n_particles``; each site holds a small or a
large grain, drawn with ``run.seed`` at ``grains.small_fraction``. Gravity then settles the
loose lattice (area fraction ≈ 0.66) into the half-full drum within the first few τ.
"""

from __future__ import annotations

import argparse
import math
import sys

import h5py
import numpy as np

from granmd.config import load_scene
from granmd.io import layout


def lattice_in_circle(n: int, center, radius: float, spacing: float, margin: float):
    """The n lowest sites of a triangular lattice of the given spacing within radius − margin
    of center (ties broken by x); raises ValueError when fewer fit."""
    cx, cy = center
    rows = int(2 * radius / (spacing * math.sqrt(3) / 2)) + 2
    cols = int(2 * radius / spacing) + 2
    j, i = np.mgrid[0:rows, 0:cols]
    x = cx - radius + spacing * (i + 0.5 * (j % 2))
    y = cy - radius + margin + j * spacing * math.sqrt(3) / 2
    x, y = x.ravel(), y.ravel()
    inside = np.hypot(x - cx, y - cy) <= radius - margin
    x, y = x[inside], y[inside]
    if x.size < n:
        raise ValueError(f"only {x.size} lattice sites fit in the circle, {n} asked")
    order = np.lexsort((x, y))[:n]
    return np.column_stack([x[order], y[order]])


def write_start(path: str, x: np.ndarray, d: np.ndarray, edges) -> None:
    """A one-frame H5MD file: positions, zero velocities, diameters, the box."""
    with h5py.File(path, "w") as f:
        h5md = f.create_group("h5md")
        h5md.attrs["version"] = np.array([1, 1])
        h5md.create_group("author").attrs["name"] = "scripts/drum_start.py"
        h5md.create_group("creator").attrs.update({"name": "granmd", "version": "0.1.0"})
        box = f.create_group(layout.BOX)
        box.attrs["dimension"] = 2
        box.attrs["boundary"] = ["periodic", "periodic"]
        box.create_dataset("edges", data=np.array(edges, float))
        for group, value in ((layout.POSITION, x), (layout.VELOCITY, np.zeros_like(x))):
            g = f.create_group(group)
            g.create_dataset("step", data=np.zeros(1, np.int64))
            g.create_dataset("time", data=np.zeros(1))
            g.create_dataset("value", data=value[None])
        f.create_dataset(layout.DIAMETER, data=d)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scene")
    ap.add_argument("out")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    scene = load_scene(args.scene, args.set)
    drum = scene.walls[0]
    g = scene.grains
    rc = scene.cutoff
    n = scene.system.n_particles
    large = g.size_ratio * rc
    x = lattice_in_circle(n, drum.center, drum.radius, 1.02 * large, 0.525 * large)
    rng = np.random.default_rng(scene.run.seed)
    small = rng.permutation(n) < round(g.small_fraction * n)
    d = np.where(small, rc, large)
    write_start(args.out, x, d, (scene.system.lx, scene.system.ly))
    print(f"{args.out}: {n} grains in the circle of radius {drum.radius:g} about "
          f"{list(drum.center)}, top at y = {x[:, 1].max():.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
