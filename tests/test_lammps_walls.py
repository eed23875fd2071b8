"""granmd's ``[[walls]]`` against LAMMPS ``fix wall/gran`` (a flat frictional floor) and ``fix
wall/gran/region`` (a turning drum): 80 bidisperse frictional grains inserted by granmd around
the walls (spins drawn from N(0, 1)) fall under gravity g = 1 for 4000 steps of dt = 1e-3 in
both codes (scripts/lammps_walls.py: the scenes and the coefficient mapping k_L = 2k_n,
γ_L = 2γ, x_γt = ¼, Tsuji's e′ for hertz); final positions, velocities and spins compared.
granmd runs with LAMMPS's torque lever arm a (``GeometryWalls.lever_arm = "radius"``) and both
with ``limit_damping`` (the Coulomb bounds μ·max(F_n, 0) and μ|F_n| then agree): the two
definitions that differ, measured apart in docs/geometry_lammps.md.

Tolerances, from LAMMPS against itself (the same physics, other round-off), which the grains'
collisions amplify:
- floor (hooke and hertz): |Δx|, |Δv|, |Δω| ≤ 1e-7. LAMMPS with skin 1.0 against skin 0.3
  differs by 2e-9 / 1e-8 / 2e-8 (x / v / ω, hooke), granmd against LAMMPS by 1e-9 / 6e-9 /
  1e-8.
- drum (hooke): ≤ 1e-4. LAMMPS finds a region's contact in the region's frame (a rotation there
  and back) and its normal from del·(1 − R/r), round-off that grows with the coordinates:
  LAMMPS translated by (0.37, 0.61) differs from itself by 5e-8 / 6e-7 / 2e-6, translated by
  (−10, −10) by 2e-6 / 3e-5 / 8e-5; granmd against LAMMPS 9e-8 / 1.3e-6 / 3.3e-6.
A physics change moves the grains far more: LAMMPS's k_L off by 1e-6 (relative) by 0.02 … 0.04
in x and 0.4 … 0.5 in v; the drum not turning by 3 in x (checked below, so each test can fail).
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import lammps_reference as ref  # noqa: E402
import lammps_walls as lw  # noqa: E402

needs_lammps = pytest.mark.skipif(not ref.lammps_available(),
                                  reason="lammps not importable: pip install '.[clients]' "
                                         "(lammps[mpi], with its MPI library)")

FLOOR_TOLERANCE = 1e-7
DRUM_TOLERANCE = 1e-4
#: A physics change must move some grain by more than this (σ): 200× the drum's tolerance.
MOVED = 0.02


def _touching(state, start, name):
    """How many grains touch their wall at the end (their centre within their radius)."""
    a = 0.5 * start["d"]
    if lw.CASES[name][0] == "floor":
        h = state["x"][:, 1] - lw.FLOOR["floor_y"]
    else:
        c = np.asarray(lw.DRUM["center"])
        h = lw.DRUM["radius"] - np.hypot(*(state["x"] - c).T)
    return int(np.count_nonzero(h < a))


def _agree(name, tol):
    case = lw.crosscheck(name)
    got = {k: case[k] for k in ("dx", "dv", "dw")}
    assert max(got.values()) <= tol, (name, got)
    assert _touching(case["lammps"], case["start"], name) >= 10  # a bed on the wall
    return case


def _moved(a, b, box):
    return lw.differences(a, b, box)["dx"]


@pytest.mark.slow
@needs_lammps
def test_a_frictional_hooke_floor_agrees_with_lammps_fix_wall_gran():
    """hooke k_n = 2000, γ = 5 (``damping velocity``) + linear_history (k_t = k_n/3, μ = 0.5,
    walls μ_w = 0.4) against ``fix wall/gran granular hooke 4000 10 … yplane 2 NULL``; LAMMPS
    with k_L·(1 + 1e-6) is far off."""
    case = _agree("hooke_floor", FLOOR_TOLERANCE)
    off = lw.run_lammps("hooke_floor", case["start"], kn_scale=1.0 + 1e-6)
    assert _moved(off, case["lammps"], case["start"]["box"]) > MOVED


@pytest.mark.slow
@needs_lammps
def test_a_frictional_hertz_floor_agrees_with_lammps_fix_wall_gran():
    """hertz k_n = 10 000 + Tsuji e = 0.8 + linear_history (k_t = k_n/3) against LAMMPS's hertz
    wall k_L = 2k_n with the pairs' e′ (a flat wall's R_eff = a)."""
    case = _agree("hertz_floor", FLOOR_TOLERANCE)
    off = lw.run_lammps("hertz_floor", case["start"], kn_scale=1.0 + 1e-6)
    assert _moved(off, case["lammps"], case["start"]["box"]) > MOVED


@pytest.mark.slow
@needs_lammps
def test_a_turning_drum_agrees_with_lammps_fix_wall_gran_region():
    """A circle of radius 10 turning at Ω = 0.244 about its centre against a ``region cylinder
    … side in rotate v_theta`` with ``fix wall/gran/region granular hooke …``; LAMMPS's drum not
    turning (the wall's velocity left out of the slip and the dashpot) is far off."""
    case = _agree("hooke_drum", DRUM_TOLERANCE)
    still = lw.run_lammps("hooke_drum", case["start"], wall_velocity=False)
    assert _moved(still, case["lammps"], case["start"]["box"]) > MOVED
