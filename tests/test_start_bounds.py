"""Work before the first step is bounded whatever the scene's numbers."""

import time

import numpy as np

from granmd import resolution
from granmd.restitution import MAX_STEPS, restitution
from conftest import scene

RC = 2 ** (1 / 6)


def test_restitution_at_a_vanishing_step_uses_its_floor():
    """dt = 1e-300 would be 1e302 steps; the report integrates with t_max/MAX_STEPS instead,
    in well under a second (the floor is that step, so the results are equal)."""
    t0 = time.perf_counter()
    for gamma in (0.0, 1.0, 100.0):  # elastic, underdamped, overdamped (all t_max/dt steps)
        assert restitution(RC, gamma, 10.0, 1e-300) == restitution(RC, gamma, 10.0,
                                                                   50.0 / MAX_STEPS)
    assert time.perf_counter() - t0 < 3.0  # three reports of ≤ 0.2 s each, with room


def test_closest_approach_of_energies_below_rounding_and_beyond_the_core():
    """brentq needs a sign change: an energy beyond the bracket's inner end (which raised
    ValueError) turns there; one U_sf cannot tell from rounding turns at contact."""
    lo, hi = resolution.BRACKET[0], RC * resolution.BRACKET[1]
    assert resolution.closest_approach(1e300, RC) == lo
    r = resolution.closest_approach(1e-300, RC)
    assert lo <= r <= hi and hi - r < 1e-6
    r = resolution.closest_approach(10.0, RC)
    assert lo < r < 1.0  # U_sf(1σ) ≈ 1ε < 10ε: the pair gets inside σ


def test_resolution_check_of_a_nearly_frozen_start_passes():
    sc = scene("system.initial_ke=1e-300")
    v = np.full((sc.system.n_particles, 2), 1e-150)
    resolution.check_resolution(sc, v)  # no exception: a cold gas is resolved by any dt
