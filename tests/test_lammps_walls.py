"""granmd's ``[[walls]]`` against LAMMPS ``fix wall/gran`` (a flat frictional floor) and ``fix
wall/gran/region`` (a turning drum): 80 bidisperse frictional grains inserted by granmd around
the walls (spins drawn from N(0, 1)) fall under gravity g = 1 for 4000 steps of dt = 1e-3 in
both codes (scripts/lammps_walls.py: the scenes and the coefficient mapping k_L = 2k_n,
γ_L = 2γ, x_γt = ¼, Tsuji's e′ for hertz); final positions, velocities and spins compared.
granmd runs with LAMMPS's torque lever arm a (``GeometryWalls.lever_arm = "radius"``) and both
with ``limit_damping`` (the Coulomb bounds μ·max(F_n, 0) and μ|F_n| then agree): the two
definitions that differ, measured apart in docs/geometry_lammps.md.

Tolerances, from LAMMPS against itself with the same physics and other round-off, which the
grains' collisions amplify (about 10⁶ over the 4000 steps; docs/generated/lammps_walls.md):
LAMMPS translated by (0.37, 0.61) or (−10, −10) differs from itself by up to 1.7e-7 / 3.0e-6 /
7.5e-6 (x / v / ω) on the floors and 7.5e-6 / 9.5e-5 / 3.1e-4 in the drum (there LAMMPS finds
the contact in the region's frame, a rotation there and back, and its normal from
del·(1 − R/r): round-off that grows with the coordinates); another neighbour skin by ≤ 2e-8.
So |Δx|, |Δv|, |Δω| ≤ 1e-5 on the floors and ≤ 1e-3 in the drum; granmd against LAMMPS
measured 1.1e-9 / 6.4e-9 / 1.1e-8 (hooke floor), 5e-10 / 6e-9 / 1.8e-8 (hertz floor), 8.9e-8 /
1.3e-6 / 3.3e-6 (drum). A physics change moves the grains far more — LAMMPS's k_L off by 1e-6
(relative) by 0.67 (hooke) and 0.025 (hertz) in ω, the drum not turning by 4 in x — and each
test checks its change exceeds 100× its tolerance, so it can fail.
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

FLOOR_TOLERANCE = 1e-5
DRUM_TOLERANCE = 1e-3
#: A physics change must move the grains (largest of |Δx|, |Δv|, |Δω|) by more than this many
#: tolerances.
MOVED = 100.0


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
    assert _touching(case["lammps"], case["start"], name) >= 5  # on the wall at the end (6 … 8)
    return case


def _moved(a, b, box):
    return max(lw.differences(a, b, box).values())


@pytest.mark.slow
@needs_lammps
def test_a_frictional_hooke_floor_agrees_with_lammps_fix_wall_gran():
    """hooke k_n = 2000, γ = 5 (``damping velocity``) + linear_history (k_t = k_n/3, μ = 0.5,
    walls μ_w = 0.4) against ``fix wall/gran granular hooke 4000 10 … yplane 2 NULL``; LAMMPS
    with k_L·(1 + 1e-6) is far off."""
    case = _agree("hooke_floor", FLOOR_TOLERANCE)
    off = lw.run_lammps("hooke_floor", case["start"], kn_scale=1.0 + 1e-6)
    assert _moved(off, case["lammps"], case["start"]["box"]) > MOVED * FLOOR_TOLERANCE


@pytest.mark.slow
@needs_lammps
def test_a_frictional_hertz_floor_agrees_with_lammps_fix_wall_gran():
    """hertz k_n = 10 000 + Tsuji e = 0.8 + linear_history (k_t = k_n/3) against LAMMPS's hertz
    wall k_L = 2k_n with the pairs' e′ (a flat wall's R_eff = a)."""
    case = _agree("hertz_floor", FLOOR_TOLERANCE)
    off = lw.run_lammps("hertz_floor", case["start"], kn_scale=1.0 + 1e-6)
    assert _moved(off, case["lammps"], case["start"]["box"]) > MOVED * FLOOR_TOLERANCE


@pytest.mark.slow
@needs_lammps
def test_a_turning_drum_agrees_with_lammps_fix_wall_gran_region():
    """A circle of radius 10 turning at Ω = 0.244 about its centre against a ``region cylinder
    … side in rotate v_theta`` with ``fix wall/gran/region granular hooke …``; LAMMPS's drum not
    turning (the wall's velocity left out of the slip and the dashpot) is far off."""
    case = _agree("hooke_drum", DRUM_TOLERANCE)
    still = lw.run_lammps("hooke_drum", case["start"], wall_velocity=False)
    assert _moved(still, case["lammps"], case["start"]["box"]) > MOVED * DRUM_TOLERANCE
