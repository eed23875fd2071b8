"""``scripts/bench_vs_lammps.py --only contact``: granmd's hooke contacts with friction and
rolling against LAMMPS ``pair granular`` with the same model, from the same start, one thread
each, ns per particle-step.

The model is the LAMMPS cross-check's case (a) (scripts/contact_crosscheck.py,
``hooke_friction_rolling``): ``hooke`` k_n = 2000 with ``damping coeff_restitution`` e = 0.9,
``tangential linear_history`` k_t = k_n/3, x_γt = 0.5, μ = 0.5, ``rolling sds`` k_r = 500,
γ_r = 2, μ_r = 0.1, ``limit_damping``; granmd the keys that mean the same. The start is the
cross-check's packing at N grains (:func:`contact_scene.contact_packing_scene`: bidisperse
1 : 1.4, 50 : 50, m ∝ d², compressed by LAMMPS to area fraction 0.8, KE 1 and |ω| ~ 1 per
grain), kept in a cache file under the temporary directory (it takes a minute to build at
N = 65 536).

Neighbour lists: each engine's normal skin, 0.3·r_c added to each pair's contact distance
(granmd ``neighbors.radius_factor = 1.3``, rebuilt when a grain moved more than half the skin;
LAMMPS ``neighbor 0.3·r_c bin``, ``neigh_modify every 1 delay 0 check yes``) — not the
cross-check's skin 3.0, which it needs only because this LAMMPS build negates the rolling
history at a rebuild that hands a contact to the other grain (fact (g) of
scripts/lammps_granular.py): that changes LAMMPS's trajectory, not its cost per step.

Timing as the other rows of bench_vs_lammps.py: a serial-LAMMPS calibration run sets the steps
(≈ --target seconds), then --repeats alternating rounds, each engine starting afresh from the
packing, 200 untimed steps, then the timed steps; medians.
"""

from __future__ import annotations

import math
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import contact_crosscheck as cc
import lammps_granular as lg
import lammps_reference as lref
from contact_scene import contact_packing_scene

CASE = "hooke_friction_rolling"
AREA_FRACTION = 0.8
SEED = 1
DT = 1e-3
WARMUP = 200
MIN_STEPS = 20
SKIN = 0.3 * lref.TWO_SIXTH  # both engines: 0.3·r_c on each pair's contact distance
TARGET = 1.0  # issue: granmd 1 thread below LAMMPS pair granular per particle-step
LAMMPS_ROW = ("LAMMPS pair granular hooke + coeff_restitution + linear_history + rolling sds "
              "+ limit_damping, nve/sphere disc")
GRANMD_ROW = "granmd 1 thread, contact.model = hooke + friction + rolling"


def packing(n):
    """The packing of ``n`` grains (x, v, ω, box, size, mass), from the cache file when there."""
    path = Path(tempfile.gettempdir()) / f"granmd_contact_packing_{n}_{AREA_FRACTION}_{SEED}.npz"
    if path.exists():
        z = np.load(path)
        box = tuple(float(b) for b in z["box"])
        return z["x"], z["v"], z["w"], box, z["size"], z["mass"]
    t0 = time.perf_counter()
    x, v, w, box, size, mass = contact_packing_scene(n=n, area_fraction=AREA_FRACTION, seed=SEED)
    print(f"packing of {n} grains built in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    tmp = path.with_suffix(".tmp.npz")
    np.savez(tmp, x=x, v=v, w=w, box=np.asarray(box), size=size, mass=mass)
    os.replace(tmp, path)
    return x, v, w, box, size, mass


def granmd_scene(start, path):
    from granmd import config

    x, box = start[0], start[3]
    rc = lref.TWO_SIXTH
    return config.load_scene(None, [
        f"system.n_particles={len(x)}", f"system.lx={box[0]!r}", f"system.ly={box[1]!r}",
        "system.initial_ke=1.0", f"dynamics.dt={DT!r}", f"initial.file='{path}'",
        'grains.dispersity="bidisperse"', "grains.size_ratio=1.4", "grains.small_fraction=0.5",
        'grains.mass="area"', "neighbors.interval=1000000",
        f"neighbors.radius_factor={(rc + SKIN) / rc!r}", "silo.enabled=false",
        "output.steps_per_display=1000000000", "output.observables_every=1000000000",
        "run.steps=1000000000", *cc.CASES[CASE][1]])


def contacts_per_grain(x, box, size):
    """2·(pairs with r < (d_i + d_j)/2)/N in the periodic box."""
    from scipy.spatial import cKDTree

    box = np.asarray(box, float)
    d = np.asarray(size, float) * lref.TWO_SIXTH
    pts = np.mod(np.asarray(x, float), box)
    pts[pts >= box] -= box[np.nonzero(pts >= box)[1]]
    pairs = cKDTree(pts, boxsize=box).query_pairs(float(d.max()), output_type="ndarray")
    if not len(pairs):
        return 0.0
    dx = pts[pairs[:, 0]] - pts[pairs[:, 1]]
    dx -= box * np.round(dx / box)
    touching = np.hypot(dx[:, 0], dx[:, 1]) < 0.5 * (d[pairs[:, 0]] + d[pairs[:, 1]])
    return 2.0 * int(np.count_nonzero(touching)) / len(pts)


def runners(start, scene):
    """engine → callable(steps) → (wall seconds, neighbour builds, contacts per grain)."""
    from bench import advance_drained
    from granmd.simulation import Simulation

    x, v, w, box, size, mass = start

    def granmd(steps):
        sim = Simulation(scene, threads=1)
        sim.start()
        advance_drained(sim, WARMUP)
        b0 = sum(sim.neighbor_builds().values())
        t0 = time.perf_counter()
        advance_drained(sim, WARMUP + steps)
        wall = time.perf_counter() - t0
        return (wall, sum(sim.neighbor_builds().values()) - b0,
                contacts_per_grain(sim.positions(), box, size))

    def lammps(steps):
        r = lg.run_lammps_contact(x, v, w, box, size * lref.TWO_SIXTH, mass, steps=steps, dt=DT,
                                  skin=SKIN, neigh_every=1, neigh_check=True, warmup=WARMUP,
                                  **cc.CASES[CASE][0])
        return r["wall_seconds"], r["neighbor_builds"], contacts_per_grain(r["positions"], box,
                                                                           size)

    return {"L1": lammps, "g1": granmd}


def time_size(n, args):
    """(steps, engine → [(wall, builds, contacts)]) of N = ``n``."""
    start = packing(n)
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "start.h5"
        cc.write_start(path, start)
        scene = granmd_scene(start, path)
        run = runners(start, scene)
        run["g1"](0)  # compiles or loads the kernel
        cal = max(10, int(2e6 * args.target / n))
        per_step = run["L1"](cal)[0] / cal
        steps = max(MIN_STEPS, math.ceil(args.target / per_step / 10.0) * 10)
        out = {k: [] for k in run}
        for r in range(args.repeats):
            for k in run:
                out[k].append(run[k](steps))
                print(f"contact N={n} round {r + 1} {k}: {out[k][-1][0]:.3f} s", file=sys.stderr,
                      flush=True)
    return steps, out


def report(args):
    """Time every N of --contact-sizes and print the table, its notes and the target line."""
    head = ["N", "φ", "steps", "engine", "s", "ns/p-step", "contacts per grain", "/LAMMPS",
            "builds"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    worst = None
    for n in args.contact_sizes:
        steps, out = time_size(n, args)
        med = {k: statistics.median(t[0] for t in v) for k, v in out.items()}
        for k, label in (("L1", LAMMPS_ROW), ("g1", GRANMD_ROW)):
            ratio = "–" if k == "L1" else f"{med[k] / med['L1']:.2f}"
            contacts = statistics.mean(t[2] for t in out[k])
            lines.append(f"| {n} | {AREA_FRACTION:g} | {steps} | {label} | {med[k]:.3f} | "
                         f"{1e9 * med[k] / (n * steps):.1f} | {contacts:.2f} | {ratio} | "
                         f"{out[k][0][1]} |")
        r = med["g1"] / med["L1"]
        worst = r if worst is None else max(worst, r)
    print("Contact laws: hooke + friction + rolling against LAMMPS pair granular:\n")
    print("\n".join(lines) + "\n")
    model, keys = cc.CASES[CASE]
    print(f"- Start: contact_scene.contact_packing_scene(N, area_fraction={AREA_FRACTION:g}, "
          f"seed={SEED}) (bidisperse 1 : 1.4, 50 : 50, m ∝ d², KE 1 and |ω| ~ 1 per grain), both "
          f"engines; dt = {DT:g}; medians of {args.repeats} alternating rounds, each a fresh run "
          f"with {WARMUP} untimed steps, then the timed ones (serial LAMMPS ≈ {args.target:g} s "
          "from a calibration run); builds: neighbour-list builds in the first timed run; "
          "contacts per grain: 2·(pairs with r < (d_i + d_j)/2)/N at the end, mean over runs.")
    print(f"- LAMMPS: `pair_style granular`, `{lg.contact_pair_coeff(**model)}`, atom_style "
          f"sphere, fix nve/sphere disc, fix enforce2d, serial; `neighbor {SKIN:.4f} bin`, "
          "`neigh_modify every 1 delay 0 check yes` (its normal skin, 0.3·r_c; the cross-check "
          "uses 3.0 to avoid rebuilds for the rolling history's sign, which does not change the "
          "cost of a step).")
    print("- granmd: the same start read by `initial.file`, " + ", ".join(
        f"`{k}`" for k in keys) + f", `neighbors.radius_factor` = 1.3 (skin {SKIN:.4f} on each "
          "pair's contact distance), rebuilt on displacement only; serial kernel.\n")
    verdict = "met" if worst < TARGET else "**missed**"
    print(f"Target: granmd 1 thread / LAMMPS < {TARGET:g} per particle-step: worst "
          f"{worst:.2f} — {verdict}")
