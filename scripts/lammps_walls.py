"""granmd's ``[[walls]]`` against LAMMPS ``fix wall/gran`` and ``fix wall/gran/region``: the same
start (granmd's own insertion around the walls, random spins added), the same steps, final
positions, velocities and spins compared (docs/geometry_lammps.md).

The mapping (granmd/effects/geometry_walls.py): granmd's wall is the scene's pair law against the
grain's mirror image — overlap 2δ (δ = a − h), normal velocity 2v_n, R_eff = a/2, m_eff = m/2 —
and LAMMPS's a body of infinite radius and mass (δ, v_n, R_eff = a, m_eff = m). So

* hooke: granmd F = k_n·2δ − γ_n·2v_n, LAMMPS F = k_L δ − γ_L v_n: k_L = 2k_n, and with
  ``dynamics.damping`` γ (``damping velocity``) γ_L = 2γ; with a restitution e
  (``coeff_restitution``, γ = β(e)√(m_eff k)) granmd's 2β√(m/2·k_n) is LAMMPS's β√(m·2k_n): the
  same e;
* hertz (flat walls): granmd k_n√(a/2·2δ)·2δ = 2k_n√(aδ)δ, LAMMPS k_L√(aδ)δ: k_L = 2k_n; Tsuji's
  dashpot √2α(e)√(m_eff·F_ne/δ) on 2v_n is 2α(e)√(m k_n√(aδ)) v_n, this LAMMPS build's
  α(e′)√(m·2k_n√(aδ)) v_n: α(e′) = √2α(e), the e′ of the pairs
  (lammps_granular.lammps_tsuji_restitution);
* tangential (linear_history): the same k_t and μ_w on the real slip (v − u)·t̂ − aω; granmd's
  γ_t is ``friction.gamma_t`` or half the mirror pair's normal dashpot, γ_L/4, so LAMMPS's
  x_γt = γ_t/γ_L = ¼ (the pairs' ½).

Three definitions differ, each found in LAMMPS's sources (src/GRANULAR/granular_model.cpp,
fix_wall_gran.cpp, fix_wall_gran_region.cpp, src/region.cpp) and measured here:

1. the torque's lever arm: LAMMPS scales a wall's torque by the radius a (``scale3(radi,
   torquesi)``), granmd by h = a − δ (the mirror pair's a − δ_m/2, the contact point on the
   wall). :data:`LEVER` "radius" gives granmd LAMMPS's (``GeometryWalls.lever_arm``) to show
   that the rest is the same; the "lever h" rows measure what h changes;
2. the Coulomb bound: LAMMPS μ|F_n|, granmd μ·max(F_n, 0); they differ only while the dashpot
   pulls (the end of a fast rebound), so the cases run with ``limit_damping`` (F_n ≥ 0 in both);
   the "no limit_damping" rows measure the default;
3. a region's velocity: ``Region::set_velocity`` differences the region's angle between steps
   and gives 0 at step 0 (``if (update->ntimestep > 0)``), so the setup's force would miss the
   drum's motion; LAMMPS starts at step 1 (``reset_timestep 1``) with θ = Ω·step·dt (a circle
   turned about its centre is the same circle: granmd's θ = Ω·t is Ω·dt behind, which no force
   sees).

hertz against a curved region wall is not the same law: LAMMPS takes R_eff = a·r_w/(a + r_w)
with the region's contact radius r_w (−2R inside a cylinder of radius R, region_cylinder.cpp:
R_eff = a/(1 − a/2R), 3 … 4 % above a at R = 10), granmd the flat mirror's. The ``hertz_drum`` row
measures it.

``python scripts/lammps_walls.py --docs docs/generated/lammps_walls.md`` runs every case
(about 10 min on one core) and writes the table of docs/geometry_lammps.md.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import docs_output  # noqa: E402
import lammps_reference as ref  # noqa: E402
from granmd.lammps.commands import (granular_pair_coeff, granular_run_commands,  # noqa: E402
                                    lammps_tsuji_restitution)

RC = 2.0 ** (1.0 / 6.0)
KN_HOOKE = 2000.0
KN_HERTZ = 10000.0
GAMMA = 5.0  # hooke's fixed dashpot γ (dynamics.damping): e ≈ 0.78 for two small grains
RESTITUTION = 0.8  # hertz's Tsuji e
MU = 0.5
MU_WALL = 0.4
KT_HOOKE = KN_HOOKE / 3.0
KT_HERTZ = KN_HERTZ / 3.0
DT = 1e-3
STEPS = 4000
#: The drum's Ω (rim speed 2.4, Froude number Ω²R/g = 0.6): Ω·dt = 2⁻¹², so the angle
#: θ = step·2⁻¹² LAMMPS differences for the drum's velocity is exact (with Ω = 0.2 its
#: round-off, 1e-13 in Ω, moved the grains by 3e-6 after 4000 steps, 1e4 times LAMMPS's own).
OMEGA = 0.244140625
OMEGA_DT = 2.0 ** -12
LAMMPS_SKIN = 0.3
#: granmd's lever arm while the cases run (GeometryWalls.lever_arm): LAMMPS's.
LEVER = "radius"
#: Translations of the whole LAMMPS scene: the same physics with other round-off (the drum's
#: contact point is found in the region's frame, through a rotation and back, and its normal
#: from del·(1 − R/r), so its round-off grows with the coordinates).
SHIFTS = ((0.37, 0.61), (-10.0, -10.0))

#: The scenes: grains inserted at random (area fraction ≈ 0.35, far from the densest lattice,
#: whose exact touches would make the contacts' onset a coin toss of round-off).
FLOOR = dict(n=80, lx=20.0, ly=30.0, region=[0.0, 2.0, 20.0, 20.0], floor_y=2.0)
DRUM = dict(n=80, lx=40.0, ly=40.0, region=[], center=(20.0, 20.0), radius=10.0)

#: name → (scene, contact model, limit_damping)
CASES = {
    "hooke_floor": ("floor", "hooke", True),
    "hooke_drum": ("drum", "hooke", True),
    "hertz_floor": ("floor", "hertz", True),
}


def scene_text(scene, model, limit_damping, seed=1):
    """The granmd scene of a case: bidisperse frictional grains (1 : 1.4, m ∝ d²) inserted
    between the walls under gravity g = 1: ``floor`` a segment longer than the periodic box's
    width at y = 2, ``drum`` a circle of radius 10 turning at Ω about its centre, the grains in
    its lower half."""
    geo = FLOOR if scene == "floor" else DRUM
    if model == "hooke":
        contact = (f'model = "hooke"\nkn = {KN_HOOKE!r}\nlimit_damping = '
                   f'{str(limit_damping).lower()}\n')
        dyn, kt = f"damping = {GAMMA!r}\nrestitution = 0.0\n", KT_HOOKE
    else:
        contact = (f'model = "hertz"\nkn = {KN_HERTZ!r}\nlimit_damping = '
                   f'{str(limit_damping).lower()}\n')
        dyn, kt = f"restitution = {RESTITUTION!r}\n", KT_HERTZ
    if scene == "floor":
        y = geo["floor_y"]
        walls = (f"[[walls]]\nfrom = [-1.0, {y!r}]\nto = [{geo['lx'] + 1.0!r}, {y!r}]\n"
                 f"friction = {MU_WALL!r}\n")
    else:
        c = geo["center"]
        walls = (f"[[walls]]\ncenter = [{c[0]!r}, {c[1]!r}]\nradius = {geo['radius']!r}\n"
                 f"friction = {MU_WALL!r}\nangular_velocity = {OMEGA!r}\n")
    return f"""[system]
n_particles = {geo['n']}
lx = {geo['lx']!r}
ly = {geo['ly']!r}
initial_ke = 1.0
[grains]
dispersity = "bidisperse"
size_ratio = 1.4
small_fraction = 0.5
mass = "area"
[contact]
{contact}[friction]
enabled = true
model = "linear_history"
mu = {MU!r}
kt = {kt!r}
gamma_t = "auto"
[dynamics]
dt = {DT!r}
{dyn}[neighbors]
interval = 1
[gravity]
g = 1.0
[initial]
region = {geo['region']!r}
[run]
seed = {seed}
[output]
steps_per_display = 1000000
observables_every = 1000000
{walls}"""


@contextlib.contextmanager
def lever_arm(kind):
    """granmd's wall torque lever arm (GeometryWalls.lever_arm) set to ``kind`` meanwhile."""
    from granmd.effects.geometry_walls import GeometryWalls

    old = GeometryWalls.lever_arm
    GeometryWalls.lever_arm = kind
    try:
        yield
    finally:
        GeometryWalls.lever_arm = old


def _state(sim):
    w = np.empty(sim.n)
    w[sim.ids] = sim.grains.omega
    return {"x": sim.positions(), "v": sim.velocities(), "w": w}


def run_granmd(name, steps=STEPS, seed=1, lever=LEVER, limit_damping=None):
    """granmd's start and final state of case ``name``: the start is the scene's insertion
    around the walls with spins drawn from N(0, 1) (seed ``seed``), in the grains' original
    order, with their diameters, masses and the box."""
    from granmd.config import scene_from_toml_text
    from granmd.simulation import Simulation

    scene, model, limit = CASES[name]
    limit = limit if limit_damping is None else limit_damping
    sc = scene_from_toml_text(scene_text(scene, model, limit, seed), name)
    with lever_arm(lever):
        sim = Simulation(sc)
        spins = np.random.default_rng(seed).normal(0.0, 1.0, sim.n)
        sim.grains.omega[:] = spins[sim.ids]
        start = {**_state(sim), "d": sim.diameters(), "m": sim.masses(),
                 "box": (sc.system.lx, sc.system.ly)}
        sim.start()
        sim.run_until(steps)
        return start, _state(sim)


def wall_words(model, *, kn_scale=1.0, xgt=0.25, limit_damping=True):
    """The granular model words of LAMMPS's wall (after ``wall/gran granular``): k_L = 2k_n,
    γ_L = 2γ (hooke) or Tsuji's e′ (hertz), linear_history k_t x_γt μ_w."""
    if model == "hooke":
        line = granular_pair_coeff("hooke", 2.0 * KN_HOOKE * kn_scale, damping=2.0 * GAMMA,
                                   tangential=("linear_history", KT_HOOKE, xgt, MU_WALL),
                                   limit_damping=limit_damping)
    else:
        line = granular_pair_coeff("hertz", 2.0 * KN_HERTZ * kn_scale,
                                   restitution=lammps_tsuji_restitution(RESTITUTION),
                                   tangential=("linear_history", KT_HERTZ, xgt, MU_WALL),
                                   limit_damping=limit_damping)
    return line.removeprefix("pair_coeff * * ")


def pair_line(model, limit_damping=True):
    """The grains' ``pair_coeff * *``: the granmd scene's pair law (x_γt = ½)."""
    if model == "hooke":
        return granular_pair_coeff("hooke", KN_HOOKE, damping=GAMMA,
                                   tangential=("linear_history", KT_HOOKE, 0.5, MU),
                                   limit_damping=limit_damping)
    return granular_pair_coeff("hertz", KN_HERTZ, restitution=lammps_tsuji_restitution(RESTITUTION),
                               tangential=("linear_history", KT_HERTZ, 0.5, MU),
                               limit_damping=limit_damping)


def wall_commands(scene, words, wall_velocity=True, shift=(0.0, 0.0)):
    """The wall of ``scene`` in LAMMPS: ``fix wall/gran … yplane`` for the floor; the drum a
    ``region cylinder z … side in`` turned by ``rotate v_theta`` (θ = step·Ω·dt, Ω·dt a power
    of 2, the run starting at step 1: see the module docstring) and ``fix wall/gran/region``.
    ``wall_velocity`` False: the drum does not turn (a physics change the test must see)."""
    if scene == "floor":
        return [f"fix wall all wall/gran granular {words} yplane "
                f"{FLOOR['floor_y'] + shift[1]!r} NULL"]
    c, r = (DRUM["center"][0] + shift[0], DRUM["center"][1] + shift[1]), DRUM["radius"]
    if abs(OMEGA * DT - OMEGA_DT) > 1e-15 * OMEGA_DT:
        raise ValueError("OMEGA·DT must be OMEGA_DT, a power of 2")
    om_dt = OMEGA_DT if wall_velocity else 0.0
    return [f"variable theta equal {om_dt!r}*step",
            f"region drum cylinder z {c[0]!r} {c[1]!r} {r!r} INF INF side in units box "
            f"rotate v_theta {c[0]!r} {c[1]!r} 0.0 0.0 0.0 1.0",
            f"fix wall all wall/gran/region granular {words} region drum"]


def run_lammps(name, start, steps=STEPS, *, skin=LAMMPS_SKIN, kn_scale=1.0, xgt=0.25,
               wall_velocity=True, limit_damping=None, shift=(0.0, 0.0)):
    """LAMMPS's final state of case ``name`` from granmd's ``start`` (grain i = atom i + 1):
    units lj, 2D, ``atom_style sphere``, ``fix nve/sphere disc``, ``pair_style granular``,
    ``fix gravity 1.0 vector 0 -1 0`` and the case's wall; the floor's box is ``p f p``
    (LAMMPS's planar walls need a non-periodic y). ``shift``: the whole scene (box, grains,
    wall) translated by it in LAMMPS (the same physics, other round-off), the result translated
    back."""
    scene, model, limit = CASES[name]
    limit = limit if limit_damping is None else limit_damping
    x0, v0, w0, d, m = (np.asarray(start[k], float) for k in ("x", "v", "w", "d", "m"))
    n = len(x0)
    edges = np.asarray(start["box"], float)
    shift = tuple(float(c) for c in shift)
    lo, hi = shift, (shift[0] + float(edges[0]), shift[1] + float(edges[1]))
    periodic_y = scene != "floor"
    xw, img = ref._wrap_into_box(x0, edges, True)
    if not periodic_y:
        img[:, 1] = 0
        xw[:, 1] = x0[:, 1]
    tmp = tempfile.TemporaryDirectory(prefix="granmd_walls_")
    log = os.path.join(tmp.name, "log.lammps")
    lmp = ref._lammps()(cmdargs=["-log", log, "-screen", "none", "-nocite"])
    try:
        lmp.commands_list([
            "units lj", "dimension 2", "atom_style sphere", "atom_modify map array",
            f"boundary p {'p' if periodic_y else 'f'} p",
            f"region box block {lo[0]!r} {hi[0]!r} {lo[1]!r} {hi[1]!r} -0.5 0.5",
            "create_box 1 box"])
        x3 = np.zeros((n, 3))
        x3[:, :2] = xw + np.asarray(shift, float)
        v3 = np.zeros((n, 3))
        v3[:, :2] = v0
        made = lmp.create_atoms(n, list(range(1, n + 1)), [1] * n, x3.ravel().tolist(),
                                v3.ravel().tolist(), ref._encode_images(lmp, img).tolist())
        if made != n:
            raise RuntimeError(f"LAMMPS created {made} of {n} atoms")
        _, order = ref._local_order(lmp, n)
        lmp.numpy.extract_atom("radius")[order] = 0.5 * d
        lmp.numpy.extract_atom("rmass")[order] = m
        lmp.numpy.extract_atom("omega")[order, 2] = w0
        lmp.commands_list(
            ["pair_style granular", pair_line(model, limit), "comm_modify vel yes"]
            + granular_run_commands(skin, 1, True, DT, 0)
            + ["fix gravity all gravity 1.0 vector 0.0 -1.0 0.0", "reset_timestep 1"]
            + wall_commands(scene, wall_words(model, kn_scale=kn_scale, xgt=xgt,
                                              limit_damping=limit), wall_velocity, shift)
            + [f"run {int(steps)} post yes"])
        _, order = ref._local_order(lmp, n)
        ex = lmp.numpy.extract_atom
        image = ref._decode_images(lmp, ex("image")[order])
        out = {"x": ex("x")[order, :2] - np.asarray(shift, float) + image * edges,
               "v": ex("v")[order, :2].copy(),
               "w": ex("omega")[order, 2].copy()}
    finally:
        lmp.close()
    info = ref._parse_log(Path(log).read_text())
    tmp.cleanup()
    out["neighbor_builds"] = info["neighbor_builds"]
    return out


def differences(a, b, box):
    """The largest |Δx| (nearest image), |Δv|, |Δω| between two final states."""
    box = np.asarray(box, float)
    dx = a["x"] - b["x"]
    dx -= box * np.round(dx / box)
    return {"dx": float(np.abs(dx).max()), "dv": float(np.abs(a["v"] - b["v"]).max()),
            "dw": float(np.abs(a["w"] - b["w"]).max())}


def crosscheck(name, steps=STEPS, seed=1):
    """granmd (lever arm :data:`LEVER`) against LAMMPS for case ``name``: the differences, and
    LAMMPS's neighbour builds."""
    start, got = run_granmd(name, steps, seed)
    lam = run_lammps(name, start, steps)
    return {**differences(got, lam, start["box"]), "builds": lam["neighbor_builds"],
            "start": start, "granmd": got, "lammps": lam}


def measure(name, steps=STEPS, seed=1):
    """Every row of the table for case ``name``: granmd − LAMMPS; LAMMPS against itself with
    skin 1.0 (round-off: the summation order) and translated (:data:`SHIFTS`); LAMMPS with
    k_L·(1 + 1e-6); x_γt ½ instead of ¼; the drum not turning; granmd with its own lever arm h;
    the default Coulomb bound (no limit_damping)."""
    scene, model, _ = CASES[name]
    out = {}
    t0 = time.perf_counter()
    case = crosscheck(name, steps, seed)
    start, got, lam = case["start"], case["granmd"], case["lammps"]
    box = start["box"]
    out["granmd − LAMMPS"] = differences(got, lam, box)
    out["LAMMPS skin 1.0 − skin 0.3"] = differences(run_lammps(name, start, steps, skin=1.0),
                                                   lam, box)
    for sh in SHIFTS:
        out[f"LAMMPS translated by {sh}"] = differences(run_lammps(name, start, steps, shift=sh),
                                                       lam, box)
    out["LAMMPS k_L × (1 + 1e-6)"] = differences(
        run_lammps(name, start, steps, kn_scale=1.0 + 1e-6), lam, box)
    out["LAMMPS x_γt = ½"] = differences(run_lammps(name, start, steps, xgt=0.5), lam, box)
    if scene == "drum":
        out["LAMMPS drum not turning"] = differences(
            run_lammps(name, start, steps, wall_velocity=False), lam, box)
    _, own = run_granmd(name, steps, seed, lever="contact")
    out["granmd lever h − LAMMPS (lever a)"] = differences(own, lam, box)
    start_c, got_c = run_granmd(name, steps, seed, limit_damping=False)
    out["no limit_damping: granmd − LAMMPS"] = differences(
        got_c, run_lammps(name, start_c, steps, limit_damping=False), box)
    out["_seconds"] = time.perf_counter() - t0
    return out


def hertz_drum(steps=STEPS, seed=1):
    """hertz against the drum (a curved region wall): granmd − LAMMPS, where LAMMPS's R_eff
    holds the drum's curvature."""
    name = "hertz_drum"
    CASES[name] = ("drum", "hertz", True)
    try:
        case = crosscheck(name, steps, seed)
        return differences(case["granmd"], case["lammps"], case["start"]["box"])
    finally:
        del CASES[name]


def _table(results, extra):
    rows = ["| case | comparison | max \\|Δx\\| | max \\|Δv\\| | max \\|Δω\\| |",
            "|---|---|---|---|---|"]
    for name, res in results.items():
        for what, d in res.items():
            if what.startswith("_"):
                continue
            rows.append(f"| {name} | {what} | {d['dx']:.1e} | {d['dv']:.1e} | {d['dw']:.1e} |")
    rows.append(f"| hertz_drum | granmd − LAMMPS (R_eff of a curved wall) | {extra['dx']:.1e} | "
                f"{extra['dv']:.1e} | {extra['dw']:.1e} |")
    return "\n".join(rows)


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=STEPS)
    p.add_argument("--docs", type=Path, default=None,
                   help="also write the table there (docs/generated/lammps_walls.md)")
    args = p.parse_args(argv)
    results = {}
    for name in CASES:
        print(f"{name} …", file=sys.stderr, flush=True)
        results[name] = measure(name, args.steps)
    extra = hertz_drum(args.steps)
    with docs_output.Recorder(args.docs):
        print(f"LAMMPS {ref.lammps_version()}; {args.steps} steps of dt = {DT}; "
              f"largest differences of the final x, v, ω over the grains.\n")
        print(_table(results, extra))
    return 0


if __name__ == "__main__":
    sys.exit(main())
