"""Kicks at desired_ke = 10⁴ (1 000 times the default): a kicked grain moves 0.14σ in one
default step and collides with ω·dt far beyond Verlet's stability."""

import pytest

from granmd.engine import Status

from . import cases


@pytest.fixture(scope="module")
def fixed(tmp_path_factory):
    return cases.kicks(str(tmp_path_factory.mktemp("kicks")), adaptive=False, steps=20_000)


@pytest.fixture(scope="module")
def adaptive(tmp_path_factory):
    return cases.kicks(str(tmp_path_factory.mktemp("kicks")), adaptive=True, steps=20_000)


def test_fixed_step_is_refused_with_a_clear_message(fixed):
    """Issue: no fault, or a guard stop with a clear message. At dt = 0.001 the hardest collision
    of a gas kicked to T = 10⁴ (≈ 20·T, granmd.resolution) has ω·dt ≈ 4, beyond Verlet's
    stability (2): the run is refused before it starts (exit 2), naming the cause and a dt that
    would pass; no file is left."""
    d = fixed.data
    assert d["status"] == "refused" and d["exit_code"] == 2 and not d["file_left"]
    assert d["message"].startswith("dynamics.dt = 0.001 does not resolve the hardest collision")
    assert "kicks.desired_ke 10000" in d["message"] and "dynamics.adaptive" in d["message"]


@pytest.mark.slow
def test_adaptive_step_runs_without_fault_and_keeps_the_budget(adaptive):
    """With the adaptive step: 2·10⁴ steps, no fault, every step kicked one grain, the budget
    E + W_damping − E_kicks constant to 1e-3 of E (measured 2e-5) although the kicks injected
    hundreds of times E; the steps were shortened (a kicked grain at |v| ≈ 140 asks ≤ 7e-5)."""
    d = adaptive.data
    assert d["status"] == "complete" and d["exit_code"] == 0 and d["steps"] == 20_000
    assert d["non_finite"] == []
    assert d["counters"]["kicks"] == 20_000
    assert adaptive.energy_error < 1e-3
    assert d["counters"]["slowed_steps"] > 0.9 * 20_000
    assert d["time"] < 20_000 * 0.001 / 10
