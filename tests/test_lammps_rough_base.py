"""A rough base's bump (granmd/effects/rough_base.py) against LAMMPS's frozen grain: an atom
under ``fix freeze`` with ``pair_style granular`` ``hooke … damping coeff_restitution`` and
``tangential linear_history`` (x_γt = ½), whose pair's m_eff is the moving grain's mass.

A spinning grain of diameter r_c hits a bump of 1.4 r_c obliquely (its centre 0.3σ beside the
bump's, v = (0.4, −1.5), ω = 2: the contact slides, then sticks), e = 0.5, μ_w = 0.3; 1500 steps
of dt = 1e-3, no gravity, a second grain far off at rest. Final x, v, ω: |Δ| ≤ 1e-9 (measured
0, 1.1e-16 and 6.4e-16: one grain and one contact leave round-off alone). A physics difference
is far larger: e or μ_w changed by 1e-6 (relative) in LAMMPS moves the grain by 8e-7 in x and
6e-7 in v.

Skips when the ``lammps`` module cannot be imported (``pip install '.[clients]'``).
"""

import math
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import lammps_granular as lg  # noqa: E402
import lammps_reference as ref  # noqa: E402

needs_lammps = pytest.mark.skipif(not ref.lammps_available(),
                                  reason="lammps not importable: pip install '.[clients]' "
                                         "(lammps[mpi], with its MPI library)")

RC = 2 ** (1 / 6)
KN, E, MU, DT, STEPS = 2000.0, 0.5, 0.3, 1e-3, 1500
BUMP = np.array([10.0, 2.0])
GRAIN_X = [10.3, 2.0 + 0.5 * (1.0 + 1.4) * RC + 0.02]
GRAIN_V, GRAIN_W = [0.4, -1.5], 2.0
FAR = [4.0, 14.0]


def granmd_final():
    from granmd.config import scene_from_toml_text
    from granmd.effects.friction import friction_numbers
    from granmd.scene import InitialState
    from granmd.simulation import Simulation

    sc = scene_from_toml_text(f"""
[system]
n_particles = 2
lx = 20.0
ly = 20.0
initial_ke = 0.0
[contact]
model = "hooke"
kn = {KN}
[dynamics]
dt = {DT}
restitution = {E}
[friction]
enabled = true
mu = 0.5
[output]
steps_per_display = 1000000
observables_every = 1000000
[[walls]]
from = [0.0, 2.0]
to = [20.0, 2.0]
friction = {MU}
rough_base = {{ diameter = 1.4, spacing = 10.0 }}
""", "crosscheck")
    sim = Simulation(sc, initial=InitialState(np.array([GRAIN_X, FAR]),
                                              np.array([GRAIN_V, [0.0, 0.0]]), "file"))
    sim.grains.omega[:] = [GRAIN_W, 0.0]
    sim.start()
    lowest = math.inf
    for k in range(1, 16):
        sim.run_until(100 * k)
        lowest = min(lowest, sim.x[0, 1] - 2.0)
    assert lowest > 0.5 * RC  # (the segment beneath was never touched: the bump alone)
    return sim.x[0].copy(), sim.v[0].copy(), float(sim.grains.omega[0]), friction_numbers(sc)


def lammps_final(kt, meff_half=False, bound_positive=False):
    x = np.array([BUMP, GRAIN_X, FAR])
    v = np.array([[0.0, 0.0], GRAIN_V, [0.0, 0.0]])
    diam = np.array([1.4 * RC, RC, RC])
    mass = np.array([1.0, 1.0, 1.0])
    pair = lg.contact_pair_coeff("hooke", KN, restitution=E,
                                 tangential=("linear_history", kt, 0.5, MU))
    with tempfile.TemporaryDirectory() as tmp:
        lmp = ref._lammps()(cmdargs=["-log", str(Path(tmp) / "log"), "-screen", "none",
                                     "-nocite"])
        try:
            xw, img = ref._wrap_into_box(x, np.array([20.0, 20.0]), True)
            lg._setup(lmp, xw, img, v, np.array([0.0, GRAIN_W, 0.0]), diam, mass,
                      np.array([20.0, 20.0]), pair, 0.3, 1, True, DT, 0)
            lmp.commands_list(["group bump id 1", "fix frozen bump freeze",
                               f"run {STEPS} post no"])
            st = lg._read_state(lmp, 3)
        finally:
            lmp.close()
    return st["x"][1] + st["image"][1] * 20.0, st["v"][1], float(st["omega"][1])


@needs_lammps
@pytest.mark.slow
def test_a_bump_is_lammps_frozen_grain():
    gx, gv, gw, fr = granmd_final()
    lx, lv, lw = lammps_final(fr["kt"])
    assert np.abs(gv - np.array(GRAIN_V)).max() > 0.5  # (it did collide)
    assert np.abs(gx - lx).max() < 1e-9, (gx, lx)
    assert np.abs(gv - lv).max() < 1e-9, (gv, lv)
    assert abs(gw - lw) < 1e-9, (gw, lw)
