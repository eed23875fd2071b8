"""``scripts/bench.py --only walls``: [[walls]] against the silo's walls.

N = 20 000 grains of a 1 : 1.4 mixture (masses by area) with Hooke contacts (a collision time of
0.05τ, e = 0.5), Coulomb friction μ = 0.5 between grains and against the walls, gravity g = 1,
dt = 0.002, serial kernel, stepping alone. All start from the same triangular lattice
(scripts/drum_start.py's spacing, area fraction 0.66) at rest and settle under gravity for
20 000 steps (40τ) into a dense pile:

- the silo: the seed's closed box (``[silo]``, its frictional soft walls, ``wall_friction`` =
  0.5, an aperture of 5 ⟨d⟩ with re-feeding below the ceiling), W = 2R wide and 160σ high;
- the same silo drawn with [[walls]]: segments for the sides and the floor with the same
  aperture, friction 0.5, in a box periodic in y (a grain leaving through the aperture falls
  back in from the top, as re-fed), 2σ wider than the silo so the sides are inside it: the same
  grains in the same state, so the ratio is what the walls' machinery and the periodic box cost;
- the drum: a circle wall of radius R = 152.7σ (the settled pile half fills it) turning at
  Fr = Ω²R/g = 0.01, in a periodic box of 2R + 4: the issue's scene, whose state (a flowing
  layer over a rotating bed) is not the silo's.

After settling, the three are timed in alternating rounds (so a change of the machine's load
hits them alike); medians; the target is walls / silo ≤ 1.2.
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
SETTLE = 20000
SILO_HEIGHT = 160.0
COMMON = ("system.initial_ke=0.0", 'grains.dispersity="bidisperse"', "grains.size_ratio=1.4",
          'contact.model="hooke"', "contact.collision_time=0.05", "dynamics.restitution=0.5",
          "dynamics.dt=0.002", "friction.enabled=true", "friction.mu=0.5",
          "output.steps_per_display=1000000000", "output.observables_every=1000000000",
          "run.steps=1000000000", "run.threads=1")
HEADER = ("| N = 20 000, settled 40τ | ns/particle-step | silo | contacts per grain (this / "
          "silo) | list builds per 1 000 steps (this / silo) | this / silo |\n"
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
    """{name: scene} of the silo, the silo of [[walls]] and the drum, their starts written
    into ``directory``."""
    from granmd import config

    r = radius()
    side = 2 * r + 4.0
    d = np.where(np.random.default_rng(1).permutation(N) < N // 2, RC, LARGE)
    margin = 0.525 * LARGE
    starts = {name: directory / f"{name}.h5" for name in ("drum", "silo", "walls")}
    write_start(str(starts["drum"]), lattice_in_circle(N, (side / 2, side / 2), r, SPACING,
                                                       margin), d, (side, side))
    box = lattice_in_box(N, 2 * r, margin)
    write_start(str(starts["silo"]), box, d, (2 * r, SILO_HEIGHT))
    write_start(str(starts["walls"]), box + [1.0, 1.0], d, (2 * r + 2.0, SILO_HEIGHT + 1.0))
    common = [*COMMON, f"system.n_particles={N}"]
    silo = config.load_scene(None, [*common, f"system.lx={2 * r}", f"system.ly={SILO_HEIGHT}",
                                    "silo.enabled=true", "silo.gravity=1.0", "silo.aperture=5.0",
                                    "silo.wall_friction=0.5", f'initial.file="{starts["silo"]}"'])
    half = 0.5 * 5.0 * silo.mean_size * silo.cutoff  # the aperture's half width (σ)
    mid, top = 1.0 + r, 1.0 + SILO_HEIGHT
    walls = directory / "walls.toml"
    walls.write_text("".join(
        f"[[walls]]\nfrom = [{p[0]!r}, {p[1]!r}]\nto = [{q[0]!r}, {q[1]!r}]\nfriction = 0.5\n"
        for p, q in (((1.0, top), (1.0, 1.0)), ((1.0, 1.0), (mid - half, 1.0)),
                     ((mid + half, 1.0), (1.0 + 2 * r, 1.0)),
                     ((1.0 + 2 * r, 1.0), (1.0 + 2 * r, top)))))
    segments = config.load_scene(walls, [*common, f"system.lx={2 * r + 2.0}",
                                          f"system.ly={SILO_HEIGHT + 1.0}", "gravity.g=1.0",
                                          f'initial.file="{starts["walls"]}"'])
    omega = math.sqrt(0.01 / r)
    circle = directory / "drum.toml"
    circle.write_text(f"[[walls]]\ncenter = [{side / 2!r}, {side / 2!r}]\nradius = {r!r}\n"
                      f"friction = 0.5\nangular_velocity = {omega!r}\n")
    drum = config.load_scene(circle, [*common, f"system.lx={side}", f"system.ly={side}",
                                      "gravity.g=1.0", f'initial.file="{starts["drum"]}"'])
    return {"silo": silo, "silo of [[walls]]": segments, "drum": drum}


def contacts(sim) -> float:
    """Contacts with a tangential history per grain."""
    return 2 * int(np.count_nonzero(sim.lists.xi[:sim.counter("pairs")])) / sim.n


def table_walls(args, advance_drained):
    import tempfile
    from pathlib import Path

    from granmd.simulation import Simulation

    steps = 1000 if args.quick else 2000
    with tempfile.TemporaryDirectory() as tmp:
        sims = {}
        for name, sc in scenes(Path(tmp)).items():
            sim = Simulation(sc, threads=args.threads)
            sim.start()
            advance_drained(sim, SETTLE)
            sims[name] = sim
    times = {name: [] for name in sims}
    builds0 = {k: sum(s.neighbor_builds().values()) for k, s in sims.items()}
    touching = {k: [] for k in sims}
    for _ in range(args.repeats):
        for name, sim in sims.items():
            t0 = time.perf_counter()
            advance_drained(sim, sim.step + steps)
            times[name].append(time.perf_counter() - t0)
            touching[name].append(contacts(sim))
    ns = {k: 1e9 * statistics.median(v) / (steps * N) for k, v in times.items()}
    builds = {k: 1000 * (sum(s.neighbor_builds().values()) - builds0[k]) / (s.step - SETTLE)
              for k, s in sims.items()}
    z = {k: statistics.mean(v) for k, v in touching.items()}
    for name, label in (("silo of [[walls]]", "the silo of [[walls]] segments"),
                        ("drum", f"the drum, R = {radius():.1f}σ, Fr = 0.01")):
        print(f"| {label} | {ns[name]:.1f} | {ns['silo']:.1f} | {z[name]:.2f} / {z['silo']:.2f} "
              f"| {builds[name]:.0f} / {builds['silo']:.0f} | {ns[name] / ns['silo']:.2f} |",
              flush=True)
    return sims, times
