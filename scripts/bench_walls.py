"""``scripts/bench.py --only walls``: a rotating drum of [[walls]] against the silo's walls.

N = 20 000 grains of a 1 : 1.4 mixture (masses by area) with Hooke contacts (a collision time of
0.05τ, e = 0.5), Coulomb friction μ = 0.5 between grains and against the walls, gravity g = 1,
dt = 0.002, serial kernel, stepping alone. Both start from the same triangular lattice
(scripts/drum_start.py's spacing, area fraction 0.66) at rest and settle under gravity into a
dense pile of the same area fraction:

- the drum: a circle wall of radius R = 152.6σ (the pile half fills it) turning at Fr = Ω²R/g
  = 0.01, in a periodic box of 2R + 4;
- the silo: the seed's closed box (``[silo]``, its frictional soft walls, ``wall_friction`` =
  0.5, an aperture of 5 ⟨d⟩ with re-feeding), 2R wide and as high as the drum's box, the
  lattice filling its bottom.

Each scene is started, settled for 10 000 steps (20τ), then both are timed in alternating rounds
(so a change of the machine's load hits them alike); medians; the target is drum / silo ≤ 1.2.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from drum_start import lattice_in_circle, write_start

N = 20000
RC = 2 ** (1 / 6)
LARGE = 1.4 * RC
SPACING = 1.02 * LARGE
SETTLE = 10000
COMMON = ("system.initial_ke=0.0", 'grains.dispersity="bidisperse"', "grains.size_ratio=1.4",
          'contact.model="hooke"', "contact.collision_time=0.05", "dynamics.restitution=0.5",
          "dynamics.dt=0.002", "friction.enabled=true", "friction.mu=0.5",
          "output.steps_per_display=1000000000", "output.observables_every=1000000000",
          "run.steps=1000000000", "run.threads=1")
HEADER = ("| N = 20 000, settled pile | drum ns/particle-step | silo | grains touching a wall "
          "(drum / silo) | list builds per 1 000 steps (drum / silo) | drum / silo |\n"
          "|---|---|---|---|---|---|")


def radius() -> float:
    """The drum's radius: the settled pile (area fraction 0.80) fills half of it."""
    area = N * math.pi / 4 * RC**2 * (1 + 1.4**2) / 2
    return math.sqrt(2.0 * area / 0.80 / math.pi)


def lattice_in_box(n: int, width: float, margin: float) -> np.ndarray:
    """The n lowest sites of the triangular lattice of :data:`SPACING` in a box ``width``
    wide, ``margin`` from its sides and floor."""
    row = int((width - 2 * margin) / SPACING)
    j, i = np.divmod(np.arange(n), row)
    x = margin + SPACING * (i + 0.5 * (j % 2) * (i < row - 1))
    y = margin + j * SPACING * math.sqrt(3) / 2
    return np.column_stack([x, y])


def scenes(directory):
    """(drum, silo) scenes with their start files in ``directory``."""
    from granmd import config

    r = radius()
    side = 2 * r + 4.0
    d = np.where(np.random.default_rng(1).permutation(N) < N // 2, RC, LARGE)
    drum_start, silo_start = directory / "drum.h5", directory / "silo.h5"
    write_start(str(drum_start), lattice_in_circle(N, (side / 2, side / 2), r, SPACING,
                                                   0.525 * LARGE), d, (side, side))
    write_start(str(silo_start), lattice_in_box(N, 2 * r, 0.525 * LARGE), d, (2 * r, side))
    omega = math.sqrt(0.01 / r)
    walls = directory / "drum.toml"
    walls.write_text(f"[[walls]]\ncenter = [{side / 2!r}, {side / 2!r}]\nradius = {r!r}\n"
                     f"friction = 0.5\nangular_velocity = {omega!r}\n")
    drum = config.load_scene(walls, [*COMMON, f"system.n_particles={N}", f"system.lx={side}",
                                     f"system.ly={side}", "gravity.g=1.0",
                                     f'initial.file="{drum_start}"'])
    silo = config.load_scene(None, [*COMMON, f"system.n_particles={N}", f"system.lx={2 * r}",
                                    f"system.ly={side}", "silo.enabled=true", "silo.gravity=1.0",
                                    "silo.aperture=5.0", "silo.wall_friction=0.5",
                                    f'initial.file="{silo_start}"'])
    return drum, silo


def touching(sim) -> float:
    """The fraction of grains with a wall contact (a non-zero wall history slot)."""
    return float(np.mean(np.any(sim.grains.wxi[:, :4] != 0.0, axis=1)))


def table_walls(args, advance_drained):
    import tempfile
    from pathlib import Path

    from granmd.simulation import Simulation

    steps = 1000 if args.quick else 2000
    with tempfile.TemporaryDirectory() as tmp:
        sims = {}
        for name, sc in zip(("drum", "silo"), scenes(Path(tmp))):
            sim = Simulation(sc, threads=args.threads)
            sim.start()
            advance_drained(sim, SETTLE)
            sims[name] = sim
    times = {name: [] for name in sims}
    builds0 = {k: sum(s.neighbor_builds().values()) for k, s in sims.items()}
    for _ in range(args.repeats):
        for name, sim in sims.items():
            t0 = time.perf_counter()
            advance_drained(sim, sim.step + steps)
            times[name].append(time.perf_counter() - t0)
    ns = {k: 1e9 * statistics.median(v) / (steps * N) for k, v in times.items()}
    builds = {k: 1000 * (sum(s.neighbor_builds().values()) - builds0[k]) / (s.step - SETTLE)
              for k, s in sims.items()}
    touch = {k: touching(s) for k, s in sims.items()}
    print(f"| R = {radius():.1f}σ, Fr = 0.01 / silo 2R wide | {ns['drum']:.1f} | "
          f"{ns['silo']:.1f} | {100 * touch['drum']:.1f} % / {100 * touch['silo']:.1f} % | "
          f"{builds['drum']:.0f} / {builds['silo']:.0f} | {ns['drum'] / ns['silo']:.2f} |",
          flush=True)
    return sims, times
