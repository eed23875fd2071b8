"""The contact-model cross-check between granmd and LAMMPS ``pair_style granular``: the cases
(each one LAMMPS contact model and the granmd scene keys that mean the same), and
:func:`crosscheck_contacts`, which runs a granmd runner and LAMMPS from the same start
(:func:`contact_scene.contact_packing_scene`) and compares the final states.

Numbers: base diameter d = 2^(1/6), small–small pairs m_eff = ½. Hooke k_n = 2000: collision time
π√(m_eff/k_n)/√(1 − ζ²) = 0.050 (small–small) … 0.070 (large–large), 50–70 steps of dt = 1e-3.
Hertz k_n = 10 000 (F = k_n √R_eff δ^(3/2)): 2.87 (m_eff²/(k_n² R_eff u))^(1/5) = 0.050 for two
small grains approaching at u = 11.3 (4× the approach speed 2√2 of grains with KE 1), more
at lower speeds — ≥ 44 steps. Tangential: linear_history k_t = k_n/3 (for disks, I = ½ m a²,
the tangential and normal contact periods match), mindlin k_t = k_n/2 (k_t·a = ⅓ of the Hertz
normal stiffness 3/2·k_n·a); x_γt = 0.5 (granmd ``gamma_t = "auto"``), μ = 0.5. Rolling sds
k_r = 500, γ_r = 2, μ_r = 0.1.

LAMMPS runs with a skin (3.0) that needs no neighbour rebuild in the 1000 steps (largest
displacement 0.87, under skin/2; asserted from LAMMPS's build count): this build negates the
rolling history when a rebuild hands a contact to its other grain (``rolling sds`` keeps the
default history transfer factor −1, right for the tangential history and wrong for the rolling
one, whose v_roll = R_eff (ω_i − ω_j) ẑ × n̂ is symmetric in i ↔ j) — tests/
test_lammps_crosscheck.py shows it on a translating pair. The rolling case would otherwise
depend on LAMMPS's neighbour setup at O(1) (0.65 in ω after 1000 steps, skin 0.3 against 3.0).
"""

from __future__ import annotations

import numpy as np

import lammps_granular as lg
from contact_scene import contact_packing_scene

KN_HOOKE = 2000.0
KN_HERTZ = 10000.0
RESTITUTION = 0.9
MU = 0.5
ROLLING = (500.0, 2.0, 0.1)  # k_r, γ_r, μ_r
LAMMPS_SKIN = 3.0
STEPS = 1000
DT = 1e-3
#: granmd's Tsuji prefactor is √2·α(e)·√(m_eff F_ne/δ) (the later LAMMPS sources: the head-on
#: e is the target, tests/test_lammps_granular.py); this LAMMPS build has α(e)·√(m_eff F_ne/δ),
#: so it is given the e′ of :func:`lammps_granular.lammps_tsuji_restitution`, the same γ_n.
TSUJI_SQRT2 = True
TSUJI_E = lg.lammps_tsuji_restitution(RESTITUTION) if TSUJI_SQRT2 else RESTITUTION
#: Largest differences after STEPS steps (see tests/test_lammps_contacts.py).
TOLERANCE = {"dx": 1e-8, "dv": 1e-8, "dw": 1e-8}

#: name → (LAMMPS model keywords of :func:`lammps_granular.run_lammps_contact`, granmd overrides).
CASES = {
    "hooke_friction_rolling": (
        dict(normal="hooke", kn=KN_HOOKE, restitution=RESTITUTION, limit_damping=True,
             tangential=("linear_history", KN_HOOKE / 3.0, 0.5, MU),
             rolling=("sds", *ROLLING)),
        ['contact.model="hooke"', f"contact.kn={KN_HOOKE!r}", "contact.limit_damping=true",
         f"dynamics.restitution={RESTITUTION!r}", "friction.enabled=true",
         'friction.model="linear_history"', f"friction.mu={MU!r}",
         f"friction.kt={KN_HOOKE / 3.0!r}", 'friction.gamma_t="auto"',
         f"friction.rolling_kr={ROLLING[0]!r}", f"friction.rolling_gamma={ROLLING[1]!r}",
         f"friction.rolling_mu={ROLLING[2]!r}", "friction.inertia_factor=0.5"]),
    "hertz_mindlin": (
        dict(normal="hertz", kn=KN_HERTZ, restitution=TSUJI_E,
             tangential=("mindlin", KN_HERTZ / 2.0, 0.5, MU)),
        ['contact.model="hertz"', f"contact.kn={KN_HERTZ!r}", "contact.limit_damping=false",
         f"dynamics.restitution={RESTITUTION!r}", "friction.enabled=true",
         'friction.model="mindlin"', f"friction.mu={MU!r}", f"friction.kt={KN_HERTZ / 2.0!r}",
         'friction.gamma_t="auto"', "friction.inertia_factor=0.5"]),
    "hooke_frictionless": (
        dict(normal="hooke", kn=KN_HOOKE, restitution=RESTITUTION),
        ['contact.model="hooke"', f"contact.kn={KN_HOOKE!r}", "contact.limit_damping=false",
         f"dynamics.restitution={RESTITUTION!r}"]),
    "hertz_frictionless": (
        dict(normal="hertz", kn=KN_HERTZ, restitution=TSUJI_E),
        ['contact.model="hertz"', f"contact.kn={KN_HERTZ!r}", "contact.limit_damping=false",
         f"dynamics.restitution={RESTITUTION!r}"]),
}


def lammps_side(name, seed=1, steps=STEPS, dt=DT, skin=LAMMPS_SKIN, start=None):
    """LAMMPS's final state of case ``name`` from the packing of ``seed`` (or ``start`` =
    (x, v, ω, box, size, mass)); raises if LAMMPS rebuilt its neighbour list."""
    x, v, w, box, size, mass = contact_packing_scene(seed=seed) if start is None else start
    r = lg.run_lammps_contact(x, v, w, box, size * 2.0 ** (1.0 / 6.0), mass, steps=steps, dt=dt,
                              skin=skin, neigh_every=1, **CASES[name][0])
    if r["neighbor_builds"] != 0:
        raise RuntimeError(f"LAMMPS rebuilt its neighbour list {r['neighbor_builds']} times")
    return r


def crosscheck_contacts(granmd_runner, name, seed=1, steps=STEPS, dt=DT):
    """Run case ``name`` in LAMMPS and in ``granmd_runner(start, overrides, steps, dt)`` (which
    returns a dict with ``positions``, ``velocities``, ``omega`` in input order); return the
    largest differences ``dx``, ``dv``, ``dw`` and the LAMMPS result."""
    start = contact_packing_scene(seed=seed)
    ref = lammps_side(name, steps=steps, dt=dt, start=start)
    got = granmd_runner(start, CASES[name][1], steps, dt)
    box = np.array(start[3])
    dx = got["positions"] - ref["positions"]
    dx -= box * np.round(dx / box)  # granmd may report wrapped positions
    return {"dx": float(np.abs(dx).max()),
            "dv": float(np.abs(got["velocities"] - ref["velocities"]).max()),
            "dw": float(np.abs(got["omega"] - ref["omega"]).max()),
            "lammps": ref}


def write_start(path, start):
    """The packing ``start`` = (x, v, ω, box, d/r_c, m) as a one-frame H5MD file in granmd's
    layout (granmd.io.layout) — positions, velocities, angular velocities and angles (0) as
    frame 0, the box edges, each grain's diameter and mass — what ``initial.file`` reads (the
    config's own fit check of a fresh start, a lattice of the largest diameter, refuses φ = 0.8
    with two sizes: a file start is the way in)."""
    import h5py

    from granmd.io import layout

    x, v, w, box, size, mass = start
    with h5py.File(path, "w") as f:
        for where, value in ((layout.POSITION, x), (layout.VELOCITY, v),
                             (layout.ANGULAR_VELOCITY, w), (layout.ANGLE, np.zeros(len(x)))):
            f[where + "/value"] = np.asarray(value, dtype=float)[None]
            f[where + "/step"] = np.zeros(1, dtype=np.int64)
            f[where + "/time"] = np.zeros(1)
        f[layout.BOX + "/edges"] = np.asarray(box, dtype=float)
        f[layout.DIAMETER] = np.asarray(size, dtype=float) * 2.0 ** (1.0 / 6.0)
        f[layout.MASS] = np.asarray(mass, dtype=float)
