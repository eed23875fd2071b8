"""Long runs: the default scene for 10⁶ steps and N = 4 096 at area fraction 0.7 for 10⁵ steps —
bounded energy, nothing non-finite, and no pair inside r_c ever missing from the neighbour list
(checked against a k-d tree at sampled steps, forces against a list-free evaluation). Short
versions run by default; the full lengths are marked slow."""

import pytest

from granmd.engine import Status

from . import cases


def _check_default(out, steps):
    """Damping only removes energy: E stays below E(0) up to Verlet's collision excursion and the
    budget E + W_damping is constant to 1e-3 of E (measured ≈ 2e-5); the kernel's forces equal
    the list-free ones to rounding (1e-12 of the largest force)."""
    d = out.data
    assert d["status"] == Status.END and d["steps"] == steps
    assert d["finite"] and d["non_finite_state"] == 0 and d["rows"] == steps + 1
    assert d["e_max"] <= d["e0"] * (1 + 1e-3)
    assert out.energy_error < 1e-3
    assert d["checks"] >= steps // 997 and d["missed"] == 0
    assert d["force_dev"] < 1e-12


def test_default_scene_5e4_steps():
    out = cases.default_long(50_000)
    _check_default(out, 50_000)


@pytest.mark.slow
def test_default_scene_1e6_steps():
    out = cases.default_long(1_000_000)
    _check_default(out, 1_000_000)


@pytest.mark.slow
def test_stale_list_under_hot_kicks_never_misses_a_pair():
    """A list that can fail: skin 0.05 r_c (radius_factor 1.05), scheduled rebuilds never
    (interval 10⁶), kicks at desired_ke = 100 so grains cross the skin in a few steps. Only the
    displacement rule keeps the list complete; checked at every one of 3 000 steps. γ = 0, so
    the forces depend on positions only and the kicked grain's replaced velocity does not enter
    the list-free comparison."""
    out = cases.default_long(3_000, every=1, overrides=(
        "kicks.enabled=true", "kicks.desired_ke=100", "dynamics.damping=0", "neighbors.radius_factor=1.05",
        "neighbors.interval=1000000",
        "guards.collision_resolution=0"))
    d = out.data
    assert d["status"] == Status.END and d["checks"] == 3_001
    assert d["missed"] == 0
    assert d["force_dev"] < 1e-12


def _check_dense(out, steps):
    """No fault, nothing non-finite, E never above E(0) by more than 1e-3 of it, the budget to
    1e-3 (measured 2e-5), the list complete at every check."""
    d = out.data
    assert d["status"] == Status.END and d["steps"] == steps and d["finite"]
    assert d["placement"] == "lattice" and abs(d["area_fraction"] - 0.7) < 1e-3
    assert d["e_max"] <= d["e0"] * (1 + 1e-3)
    assert out.energy_error < 1e-3
    assert d["checks"] >= 2 and d["missed"] == 0


@pytest.mark.slow
def test_4096_grains_at_area_fraction_0_7_2e3_steps():
    _check_dense(cases.big_dense(2_000, every=1_000), 2_000)


@pytest.mark.slow
def test_4096_grains_at_area_fraction_0_7_1e5_steps():
    _check_dense(cases.big_dense(100_000, every=10_000), 100_000)
