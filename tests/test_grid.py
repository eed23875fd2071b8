"""Cell grids sized from the grains and the box: the cap changes no result but the memory.

Below the cap the grid is the one it always was (⌊L/side⌋ cells a side), so normal scenes are
bit-identical (tests/test_golden.py); above it the cells are larger, which a cell list and the
random insertion allow: the same pairs, the same placements.
"""

import numpy as np
import pytest

from granmd import rng
from granmd.engine.neighbors import MAX_CELLS_PER_GRAIN, MIN_GRID_CELLS, grid_shape
from granmd.insertion import _NO_WALLS, _insert_random
from granmd.simulation import Simulation
from conftest import scene


@pytest.mark.parametrize("lx,ly,side,n", [(20.0, 20.0, 1.46, 64), (80.0, 80.0, 1.46, 2048),
                                          (1000.0, 1000.0, 1.12, 64), (3.0, 2.0, 1.12, 2)])
def test_an_affordable_grid_is_the_box_grid(lx, ly, side, n):
    assert grid_shape(lx, ly, side, n) == (int(lx / side), max(int(ly / side), 1))


@pytest.mark.parametrize("lx,ly,n", [(1e6, 1e6, 64), (1e6, 1e6, 10_000_000), (1e6, 2.0, 64),
                                     (2.0, 1e6, 64), (1e6, 30.0, 100)])
def test_a_grid_beyond_the_cap_has_larger_cells(lx, ly, n):
    side = 1.46
    ncx, ncy = grid_shape(lx, ly, side, n)
    assert ncx * ncy <= max(MAX_CELLS_PER_GRAIN * n, MIN_GRID_CELLS)
    assert ncx >= 1 and ncy >= 1
    assert lx / ncx >= side and ly / ncy >= side  # a cell still holds every pair within side
    assert ncx * ncy > 0.25 * max(MAX_CELLS_PER_GRAIN * n, MIN_GRID_CELLS) or \
        min(ncx, ncy) == 1  # not needlessly coarse


def _pairs(sim):
    sim.evaluate_forces()
    ids = sim.ids
    return {tuple(sorted((int(ids[i]), int(ids[sim.nbr[i, k]]))))
            for i in range(sim.n) for k in range(sim.nnb[i])}


def _brute_pairs(x, lx, ly, r, periodic):
    d = x[:, None, :] - x[None, :, :]
    if periodic:
        d[..., 0] -= lx * np.rint(d[..., 0] / lx)
        d[..., 1] -= ly * np.rint(d[..., 1] / ly)
    close = (d**2).sum(-1) < r * r
    i, j = np.nonzero(np.triu(close, 1))
    return set(zip(i.tolist(), j.tolist()))


@pytest.mark.parametrize("silo", [False, True])
def test_a_capped_grid_lists_every_pair(silo):
    """300 grains in a cluster of a 3000σ box (≈ 4·10⁶ cells of r_list, capped to 2²⁰): the list
    holds exactly the pairs within r_list, across the periodic edge too."""
    n, l = 300, 3000.0
    sc = scene(f"system.n_particles={n}", f"system.lx={l}", f"system.ly={l}",
               f"silo.enabled={'true' if silo else 'false'}", "silo.aperture=5",
               "neighbors.sort_from=0")
    sim = Simulation(sc, threads=1)
    r_list = sc.neighbors.radius_factor * sc.cutoff
    assert int(l / r_list) ** 2 > MIN_GRID_CELLS  # the cap is what this test exercises
    gen = np.random.default_rng(11)
    x = gen.uniform(-12, 12, (n, 2))  # a cluster around the origin: it wraps unless silo
    x = x + (l / 2 if silo else 0.0)
    sim.x[:] = np.mod(x, l)
    want = _brute_pairs(sim.x, l, l, r_list, not silo)
    assert len(want) > n  # the check sees real neighbours
    assert _pairs(sim) == want


def test_insertion_places_the_same_grains_on_a_coarser_grid():
    """Whether a trial position overlaps a grain does not depend on the grid (cells ≥ r_c): a
    grid of 3 × 3 cells places the very grains the box grid places."""
    n, lx, ly, rc = 120, 30.0, 24.0, 2 ** (1 / 6)
    size = np.ones(n)
    box = np.array([0.0, 0.0, lx, ly])
    fine = _insert_random(n, size, lx, ly, False, rc, True, 200 * n, rng.new_state(4),
                          *grid_shape(lx, ly, rc, n), box, *_NO_WALLS)
    coarse = _insert_random(n, size, lx, ly, False, rc, True, 200 * n, rng.new_state(4), 3, 3,
                            box, *_NO_WALLS)
    assert fine[1] == coarse[1] == n
    assert np.array_equal(fine[0], coarse[0])
    d = fine[0][:, None] - fine[0][None]
    d -= [lx, ly] * np.rint(d / [lx, ly])
    r = np.sqrt((d**2).sum(-1)) + np.eye(n) * 1e9
    assert r.min() >= rc


def _rows(nbr, nnb):
    return [nbr[i, :nnb[i]].tolist() for i in range(len(nnb))]


@pytest.mark.parametrize("periodic", [True, False])
@pytest.mark.parametrize("sized", [False, True])
@pytest.mark.slow
def test_a_grid_stored_whole_or_by_sorted_cells_gives_the_same_rows(periodic, sized):
    """The builder stores a grid of few cells a grain whole, a dilute one as its grains' sorted
    cell numbers (engine/neighbors.py, Cost): forced either way, the rows are the same, entry for
    entry and in order, for a dense box and for a cluster in a capped 3000σ box."""
    from granmd.engine.neighbors import make_builder
    from granmd.engine.space import make_space

    displacement, _ = make_space(periodic)
    whole, _ = make_builder(displacement, periodic, False, sized, dense=(10**9, 10**9))
    sorted_cells, _ = make_builder(displacement, periodic, False, sized, dense=(0, 0))
    gen = np.random.default_rng(5)
    rc, r_list = 2 ** (1 / 6), 1.3 * 2 ** (1 / 6)
    for n, lx, spread in ((400, 30.0, 30.0), (300, 3000.0, 24.0)):
        x = np.mod(gen.uniform(0, spread, (n, 2)) - (spread / 2 if periodic else 0.0), lx)
        size = gen.choice([1.0, 1.4], n) if sized else np.ones(n)
        reach = r_list * (1.4 if sized else 1.0)
        got = []
        for build in (whole, sorted_cells):
            nnb = np.zeros(n, np.int32)
            nbr = build(x, size, lx, lx, reach, rc, r_list - rc, np.empty((n, 4), np.int32), nnb)
            got.append(_rows(nbr, nnb))
        assert sum(map(len, got[0])) > n  # real neighbours
        assert got[0] == got[1]
