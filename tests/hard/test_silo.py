"""Silo extremes: aperture 1 grain diameter (clogs) and 20 (a flood; Lx = 40 since 20 diameters
are 22.4σ). Every frame is checked: no grain outside the box, each re-fed grain at least r_c
from every other at the moment it is placed, the grains seen re-fed in each step equal to the
growth of ``exited`` in that step."""

import pytest

from granmd.engine import Status

from . import cases

FAST, LONG = 20_000, 100_000
CASES = {"clog": (1.0, 20.0), "flood": (20.0, 40.0)}


def _check_bookkeeping(out, budget_tolerance=1e-3):
    d = out.data
    assert d["status"] == Status.END and d["finite"] and d["non_finite"] == 0
    assert d["frames"] == d["steps"] + 1
    assert d["outside"] == 0  # no grain lost
    assert d["overlaps"] == 0 and d["closest_refeed"] >= d["cutoff"]
    assert d["mismatch"] == 0 and d["refed"] == d["exited"]
    assert d["count_is_minus_exited"] and d["exited_monotone"]
    assert out.energy_error < budget_tolerance


@pytest.fixture(scope="module")
def fast():
    return {k: cases.silo(a, FAST, lx) for k, (a, lx) in CASES.items()}


@pytest.mark.parametrize("kind", list(CASES))
@pytest.mark.slow
def test_silo_bookkeeping_2e4_steps(fast, kind):
    """Budget E + U_grav + W_damping − E_refeed to 1e-3 of the energy scale (measured ≤ 4e-4)."""
    _check_bookkeeping(fast[kind])


@pytest.mark.slow
def test_clogging_aperture_passes_far_fewer_grains_than_the_flood(fast):
    """Beverloo: the flow vanishes as the aperture nears a few grain diameters; at one diameter
    the silo arches over and clogs, so it lets through under a tenth of what the flood does."""
    clog, flood = fast["clog"].data, fast["flood"].data
    assert flood["exited"] > 64  # every grain went round at least about once
    assert clog["exited"] < 0.1 * flood["exited"]


@pytest.mark.slow
@pytest.mark.parametrize("kind", list(CASES))
def test_silo_bookkeeping_1e5_steps(kind):
    """The budget drifts linearly in time, even in a pile at rest: a grain on the floor is
    reflected point-wise (y → −y at constant speed lifts it by 2|y|, +2g|y| each bounce) and the
    damping removes what that injects. Measured on the clogged silo: +0.028 ε/τ at dt = 0.001,
    +0.012 at 0.0005, +0.004 at 0.00025 (an integration error, ∝ dt^1.4), 2.1e-3 of the energy
    scale after 10⁵ steps; asserted below 5e-3 (reported as a wall issue in docs/hard_cases.md)."""
    aperture, lx = CASES[kind]
    out = cases.silo(aperture, LONG, lx)
    _check_bookkeeping(out, budget_tolerance=5e-3)
    if kind == "flood":
        assert out.data["exited_second_half"] > 64
