"""Write the start of a scene with walls (its ``initial.file``): the scene's grains on a loose
triangular lattice inside a rectangle clear of the walls, with their sizes drawn as the scene
says, and an optional velocity profile along x (a chute's flow, to reach steady flow sooner).

    python scripts/wall_start.py configs/chute.toml chute-start.h5 --region 0 3.5 40 58 \\
        --speed 8 --depth 36

Sites are one largest diameter (× 1.02) apart, rows alternately shifted by half a site; each
grain gets a random velocity of ``--jitter`` σ/τ (breaking the lattice's symmetry) plus
u_x = U(1 − (1 − (y − y₀)/H)^{3/2}) for y₀ ≤ y ≤ y₀ + H (U = ``--speed``, H = ``--depth``, y₀
the region's bottom; Bagnold's profile, Silbert et al., Phys. Rev. E 64, 051302 (2001)). The
file holds the H5MD datasets ``initial.file`` reads (one frame of positions and velocities, the
diameters and masses). Refuses, naming how many fit, when the region cannot hold the grains.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import h5py
import numpy as np

from granmd.config import load_scene
from granmd.errors import GranmdError
from granmd.io import layout
from granmd.scene import masses_for


def sizes(scene, rng) -> np.ndarray:
    """d_i/r_c as ``[grains]`` says (bidisperse: round(f·N) small ones, shuffled)."""
    g, n = scene.grains, scene.system.n_particles
    if g.dispersity == "mono":
        return np.ones(n)
    if g.dispersity == "bidisperse":
        small = int(round(g.small_fraction * n))
        return rng.permutation(np.r_[np.ones(small), np.full(n - small, g.size_ratio)])
    if g.dispersity == "uniform":
        return rng.uniform(g.min, g.max, n)
    s = math.sqrt(math.log(1.0 + g.spread ** 2))
    return np.exp(-0.5 * s * s + s * rng.standard_normal(n))


def lattice(n, x0, y0, x1, y1, step):
    """Up to n sites of the shifted-row lattice of spacing ``step`` in the rectangle."""
    per_row = int(math.floor((x1 - x0) / step))
    rows = int(math.floor((y1 - y0 - step) / (step * math.sqrt(0.75)))) + 1
    if per_row * rows < n:
        return None, per_row * rows
    iy, ix = np.divmod(np.arange(n), per_row)
    x = x0 + (ix + 0.25 + 0.5 * (iy % 2)) * step
    y = y0 + 0.5 * step + iy * step * math.sqrt(0.75)
    return np.c_[x, y], n


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("scene")
    p.add_argument("out")
    p.add_argument("--region", nargs=4, type=float, metavar=("X0", "Y0", "X1", "Y1"),
                   required=True)
    p.add_argument("--speed", type=float, default=0.0)
    p.add_argument("--depth", type=float, default=1.0)
    p.add_argument("--jitter", type=float, default=0.1)
    a = p.parse_args(argv)
    try:
        scene = load_scene(a.scene, ['initial.file=""'])
    except GranmdError as err:
        print(f"wall_start.py: {err}", file=sys.stderr)
        return 2
    rng = np.random.default_rng(scene.run.seed)
    size = sizes(scene, rng)
    n = scene.system.n_particles
    x, fit = lattice(n, *a.region, 1.02 * size.max() * scene.cutoff)
    if x is None:
        print(f"wall_start.py: the region {a.region} holds {fit} grains on the lattice, not "
              f"system.n_particles = {n}", file=sys.stderr)
        return 2
    v = a.jitter * rng.standard_normal((n, 2))
    z = np.clip((x[:, 1] - a.region[1]) / a.depth, 0.0, 1.0)
    v[:, 0] += a.speed * (1.0 - (1.0 - z) ** 1.5)
    out = Path(a.out)
    with h5py.File(out, "w") as h5:
        h5md = h5.create_group("h5md")
        h5md.attrs["version"] = np.array([1, 1])
        h5md.create_group("author").attrs["name"] = "scripts/wall_start.py"
        h5md.create_group("creator").attrs.update({"name": "granmd", "version": "0.1.0"})
        box = h5.create_group(layout.BOX)
        box.attrs["dimension"] = 2
        box.attrs["boundary"] = ["periodic", "periodic"]
        box.create_dataset("edges", data=np.array([scene.system.lx, scene.system.ly]))
        for path, value in ((layout.POSITION, x), (layout.VELOCITY, v)):
            g = h5.create_group(path)
            g.create_dataset("step", data=np.zeros(1, np.int64))
            g.create_dataset("time", data=np.zeros(1))
            g.create_dataset("value", data=value[None])
        if scene.sized:
            h5.create_dataset(layout.DIAMETER, data=size * scene.cutoff)
            h5.create_dataset(layout.MASS, data=masses_for(scene, size))
    print(f"wrote {out}: {n} grains in {a.region}, u_x up to {a.speed:g} σ/τ")
    return 0


if __name__ == "__main__":
    sys.exit(main())
