"""Large damping: γ·dt beyond the explicit scheme's stability is refused by validation
(config.MAX_GAMMA_DT = 1/6 from a Gershgorin bound: λ_max ≤ 2γz, z = 6, stable while dt·λ ≤ 2)."""

import pytest

from granmd import config
from granmd.engine import Status

from . import cases


@pytest.fixture(scope="module")
def gamma_1000():
    return cases.large_damping(steps=5_000)


@pytest.mark.slow
def test_gamma_1000_at_default_dt_is_refused_naming_keys_and_a_dt(gamma_1000):
    msg = gamma_1000.data["refusal"]
    assert "dynamics.damping·dynamics.dt = 1 " in msg
    assert "stability" in msg and "use dynamics.dt ≤" in msg
    assert gamma_1000.data["named_dt"] == pytest.approx(config.MAX_GAMMA_DT / 1000, rel=1e-2)


@pytest.mark.slow
def test_the_dt_the_refusal_names_is_accepted(gamma_1000):
    assert gamma_1000.data["named_accepted"] is True


@pytest.mark.slow
def test_largest_accepted_dt_is_stable_on_a_dense_packing(gamma_1000):
    """γ = 1000 at dt = 1/(6γ) on the area-fraction-0.8 lattice (most grains with six
    contacts, the bound's worst case), 5 000 steps: no fault, energy never rises from one step
    to the next by more than rounding (a pure dashpot only removes energy; 1e-9 of E), the
    budget constant to 1e-6 of E (measured 4e-7) and most of the energy gone."""
    d = gamma_1000.data
    assert d["status"] == Status.END and d["steps"] == 5_000 and d["finite"]
    assert d["largest_rise"] <= 1e-9 * d["e0"]
    assert gamma_1000.energy_error < 1e-6
    assert d["e_final"] < 0.01 * d["e0"]


@pytest.mark.slow
def test_the_refused_scene_really_is_unstable(gamma_1000):
    """The refusal is needed: γ = 1000 forced into the kernel at dt = 0.001 (γ·dt = 1, six times
    the bound) blows up on the same packing within a few hundred steps and the KE-jump guard
    stops it."""
    d = gamma_1000.data
    assert d["forced_status"] == Status.FAULT_KE_JUMP
    assert d["forced_step"] < 1000
    assert d["forced_e_max"] > 100 * d["e0"]
