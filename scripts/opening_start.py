"""A start file for a scene of walls: the grains on a triangular lattice in a rectangle, at
rest, each at least its radius from every wall (the largest grain's lattice), written as the
one-frame H5MD file ``initial.file`` reads (positions, velocities, box; for grains of several
sizes their diameters, drawn as the scene's own start draws them).

    python scripts/opening_start.py SCENE.toml --region X0 Y0 X1 Y1 --out START.h5
        [--set section.key=value ...] [--spacing 1.05]

The lattice's spacing is ``--spacing`` grain diameters (rows bottom-up, each row offset by half
a spacing); the first N free sites are taken. Too few sites: one line naming how many fit,
exit 2. (A fresh start of a walls scene now inserts its grains around the walls itself,
``initial.region``; the hopper and obstacle sweeps of the manual ran from this script's starts,
which keep them as they were.)
"""

from __future__ import annotations

import argparse
import math
import sys

import h5py
import numpy as np

from granmd.config import load_scene
from granmd.config.openings import distance_to_wall, largest_size
from granmd.errors import GranmdError
from granmd.io import layout


def lattice_sites(region, n: int, spacing: float, radius: float, walls,
                  inside=None) -> np.ndarray:
    """The first ``n`` sites of a triangular lattice in ``region`` (bottom row first) at least
    ``radius`` from every wall, on the grains' side of every circle and, when given,
    ``inside(p)``; ValueError saying how many fit when fewer do."""
    x0, y0, x1, y1 = region
    dy = spacing * math.sqrt(3.0) / 2.0
    sites = []
    row = 0
    y = y0 + radius
    while y <= y1 - radius and len(sites) < n:
        x = x0 + radius + (0.5 * spacing if row % 2 else 0.0)
        while x <= x1 - radius and len(sites) < n:
            if (inside is None or inside((x, y))) and all(clear_of(w, (x, y), radius)
                                                          for w in walls):
                sites.append((x, y))
            x += spacing
        y += dy
        row += 1
    if len(sites) < n:
        raise ValueError(f"{len(sites)} grains fit in the region {list(region)} at spacing "
                         f"{spacing:.4g}σ, not {n}")
    return np.array(sites)


def clear_of(wall, p, radius: float) -> bool:
    """Whether a grain of ``radius`` at ``p`` keeps its radius from the wall and is on the
    grains' side of a circle (inside it, or outside an obstacle)."""
    if distance_to_wall(wall, p) < radius:
        return False
    if wall.kind == "circle":
        return (math.dist(wall.center, p) < wall.radius) == wall.inside
    return True


def write_start(path: str, x: np.ndarray, box, diameter: np.ndarray | None = None) -> None:
    with h5py.File(path, "w") as f:
        f.create_dataset(layout.POSITION + "/value", data=x[None])
        f.create_dataset(layout.VELOCITY + "/value", data=np.zeros_like(x)[None])
        f.create_dataset(layout.BOX + "/edges", data=np.asarray(box, float))
        if diameter is not None:
            f.create_dataset(layout.DIAMETER, data=diameter)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("scene")
    p.add_argument("--region", type=float, nargs=4, required=True)
    p.add_argument("--out", required=True)
    p.add_argument("--set", action="append", default=[])
    p.add_argument("--spacing", type=float, default=1.05)
    a = p.parse_args(argv)
    try:
        scene = load_scene(a.scene, a.set)
    except GranmdError as err:
        print(f"opening_start: {err}", file=sys.stderr)
        return 2
    d = scene.cutoff * largest_size(scene)
    try:
        inside = None
        if scene.hopper.enabled:  # (not below the funnel, outside the container)
            from granmd.config.hopper import inside_hopper

            def inside(p):
                return inside_hopper(scene, p)
        x = lattice_sites(a.region, scene.system.n_particles, a.spacing * d, 0.5 * d,
                          scene.walls, inside)
    except ValueError as err:
        print(f"opening_start: {a.scene}: {err}", file=sys.stderr)
        return 2
    diameter = None
    if scene.sized:  # the sizes the scene's own start would draw (from run.seed)
        from granmd.rng import new_state
        from granmd.scene import draw_sizes

        diameter = scene.cutoff * draw_sizes(scene, new_state(scene.run.seed))
    write_start(a.out, x, (scene.system.lx, scene.system.ly), diameter)
    print(f"{a.out}: {len(x)} grains at rest in {list(a.region)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
