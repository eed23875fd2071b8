"""The project's own random generator: xoshiro256** on a uint64[4] state, usable inside kernels.

The state is an array owned by the run (injected, never global), so it is checkpointed with the
rest of the state and a resumed run draws the same numbers. Seeded from numpy's SeedSequence.
The functions are cached on disk: Python code (``scene.random_velocities``) calls them
directly, which would otherwise compile them again in every process.
Reference: D. Blackman, S. Vigna, "Scrambled linear pseudorandom number generators",
ACM TOMS 47 (2021); Box–Muller: G. E. P. Box, M. E. Muller, Ann. Math. Stat. 29 (1958) 610.
"""

import numpy as np
from numba import njit, uint64

from granmd.jit import locked_cache

_TWO53 = 1.0 / 9007199254740992.0  # 2**-53


def new_state(seed: int) -> np.ndarray:
    """A fresh generator state for ``seed`` (never all zero)."""
    return np.random.SeedSequence(seed).generate_state(4, dtype=np.uint64)


@njit(inline="always")
def _rotl(x, k):
    return (x << uint64(k)) | (x >> uint64(64 - k))


@locked_cache
@njit(cache=True)
def next_u64(s):
    """Advance the state ``s`` (uint64[4]) and return the next 64-bit output."""
    result = _rotl(s[1] * uint64(5), 7) * uint64(9)
    t = s[1] << uint64(17)
    s[2] ^= s[0]
    s[3] ^= s[1]
    s[1] ^= s[2]
    s[0] ^= s[3]
    s[2] ^= t
    s[3] = _rotl(s[3], 45)
    return result


@locked_cache
@njit(cache=True)
def uniform(s):
    """A double uniform in [0, 1) from the top 53 bits."""
    return (next_u64(s) >> uint64(11)) * _TWO53


@locked_cache
@njit(cache=True)
def below(s, n):
    """An integer uniform in [0, n): floor(u·n) with a 53-bit uniform u (bias < n/2^53)."""
    return int((next_u64(s) >> uint64(11)) * _TWO53 * n)


@locked_cache
@njit(cache=True)
def normal_pair(s):
    """Two independent standard normals by the Box–Muller transform."""
    u1 = 1.0 - uniform(s)  # (0, 1]: log is finite
    u2 = uniform(s)
    r = np.sqrt(-2.0 * np.log(u1))
    return r * np.cos(2.0 * np.pi * u2), r * np.sin(2.0 * np.pi * u2)
