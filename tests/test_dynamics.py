"""Integration: energy and momentum conservation, the damping budget, restitution, and the
neighbour list's safety rule."""

import math

import h5py
import numpy as np
import pytest

from granmd.io import layout
from granmd.restitution import restitution, restitution_reference
from granmd.simulation import Simulation
from conftest import scene, wide


def _run(sim, steps):
    sim.start()
    rows = [sim.take_observables()]
    assert not sim.run_until(steps, lambda batch: rows.append(batch.rows)).is_fault
    return wide(sim, np.concatenate(rows))


def test_energy_conserved_without_damping():
    """N = 64, KE 10, dt = 0.001, γ = 0: relative energy drift below 1e-4 over 10 000 steps.

    Velocity Verlet's energy error is bounded and oscillates within each collision (ω·dt ≈ 0.1
    for the WCA core at this KE, so a colliding pair's energy is off by ≈ 1 % of its ≈ 20 ε
    while it collides: ≈ 2e-4 of E). The drift, the change of the mean energy between the first
    and last tenth of the run, is what must stay below 1e-4; the instantaneous excursion is
    bounded by 1e-3.
    """
    sim = Simulation(scene("dynamics.damping=0", "output.steps_per_display=1000"), threads=1)
    obs = _run(sim, 10_000)
    e = obs[:, 5]
    assert len(e) == 10_001
    drift = abs(e[-1000:].mean() - e[:1000].mean()) / abs(e[0])
    assert drift < 1e-4
    assert np.abs(e - e[0]).max() / abs(e[0]) < 1e-3
    assert obs[-1, 4] >= 0.0 and obs[:, 4].max() > 0.0  # collisions happened


@pytest.mark.parametrize("gamma", [0.0, 100.0])
@pytest.mark.slow
def test_momentum_conserved(gamma):
    sim = Simulation(scene(f"dynamics.damping={gamma}", "output.steps_per_display=1000"), threads=1)
    _run(sim, 3000)
    p = sim.v.sum(0)
    scale = np.abs(sim.v).sum() + 1e-300
    # sums of antisymmetric pair forces: zero to rounding, 1e-12 of the momentum scale
    assert np.abs(p).max() < 1e-12 * max(scale, 1.0) * 10 or np.abs(p).max() < 1e-12


def _budget_error(dt):
    steps = int(round(2.0 / dt))
    sim = Simulation(scene("dynamics.damping=5", f"dynamics.dt={dt}", "output.steps_per_display=100000"),
                     threads=1)
    obs = _run(sim, steps)
    budget = obs[:, 5] + obs[:, 7]  # E + dissipated work
    assert obs[-1, 7] > 0.05 * obs[0, 5]  # damping removed a real share of the energy
    return np.abs(budget - budget[0]).max() / obs[0, 5]


def test_damping_energy_budget_to_integration_accuracy():
    """E + W_dissipated is constant to the scheme's accuracy: small, and shrinking as dt²
    (halving dt cuts it by about 4; asserted > 2.5 to leave room for noise in the estimate)."""
    e1 = _budget_error(0.001)
    e2 = _budget_error(0.0005)
    assert e1 < 1e-3
    assert e1 / e2 > 2.5


@pytest.mark.parametrize("gamma", [1.0, 10.0])
def test_head_on_restitution_against_ode_reference(gamma):
    """The kernel's scheme at dt = 1e-5 against DOP853 (rtol 1e-11): |Δe| < 1e-3."""
    rc = 2 ** (1 / 6)
    e, t = restitution(rc, gamma, 10.0, 1e-5)
    ref = restitution_reference(rc, gamma, 10.0)
    assert t > 0
    assert abs(e - ref) < 1e-3
    if gamma == 1.0:
        assert abs(e - 0.894) < 2e-3  # the value measured for the seed's scene


def test_default_damping_is_overdamped():
    e, t = restitution(2 ** (1 / 6), 100.0, 10.0, 1e-4)
    assert t < 0 and e == 0.0


def test_head_on_pair_in_the_engine_matches_restitution():
    """Two grains in a large box collide head on in the full kernel with the same e."""
    sc = scene("system.n_particles=2", "system.lx=30", "system.ly=30", "dynamics.damping=1",
               "dynamics.dt=0.0001", "neighbors.radius_factor=3", "output.steps_per_display=100000")
    sim = Simulation(sc, threads=1)
    v0 = math.sqrt(2 * 10.0)
    sim.x[:] = [[15 - 1.5, 15], [15 + 1.5, 15]]
    sim.v[:] = [[v0, 0], [-v0, 0]]
    _run(sim, 4000)
    e_kernel = (sim.v[1, 0] - sim.v[0, 0]) / (2 * v0)
    e_ref = restitution_reference(sc.cutoff, 1.0, 10.0)
    assert abs(e_kernel - e_ref) < 2e-3  # dt = 1e-4: first-order damping error ≈ 1e-3


def test_stale_list_never_misses_a_pair():
    """interval = 1000 (list rarely scheduled) gives the same trajectory as interval = 1: the
    displacement rule rebuilds in time. Same pairs, same order-independent sums per grain are
    not guaranteed, so compare to rounding amplified over 2000 steps (1e-8)."""
    common = ("dynamics.damping=0", "system.n_particles=200", "output.steps_per_display=100000")
    a = Simulation(scene(*common, "neighbors.interval=1"), threads=1)
    b = Simulation(scene(*common, "neighbors.interval=1000", "neighbors.radius_factor=1.2"), threads=1)
    _run(a, 2000)
    _run(b, 2000)
    assert b.counter("builds_displacement") > 0
    d = a.x - b.x
    d -= 20 * np.rint(d / 20)
    assert np.abs(d).max() < 1e-8


def _exact(value):
    """Bytes of a numeric value; the items of a string or object value."""
    a = np.asarray(value)
    return repr(a.tolist()) if a.dtype.kind in "OSU" else a.dtype.str.encode() + a.tobytes()


@pytest.mark.slow
def test_same_seed_gives_bit_identical_files(tmp_path, run):
    out = tmp_path / "out.h5"
    paths = [tmp_path / "first.h5", tmp_path / "second.h5"]
    for p in paths:  # the same scene, output path included; each file moved aside after
        run(scene("run.steps=500", "kicks.enabled=true", f"output.path='{out}'"))
        out.rename(p)
    contents = []
    for p in paths:
        items = {}
        with h5py.File(p, "r") as f:
            def visit(name, obj):
                items[name + "@attrs"] = {k: _exact(v) for k, v in obj.attrs.items()}
                if isinstance(obj, h5py.Dataset):
                    items[name] = _exact(obj[()])
            f.visititems(visit)
        contents.append(items)
    assert contents[0].keys() == contents[1].keys()
    for k in contents[0]:
        assert contents[0][k] == contents[1][k], k
    other = tmp_path / "c.h5"
    run(scene("run.steps=500", "kicks.enabled=true", "run.seed=2", f"output.path='{other}'"))
    with h5py.File(other, "r") as f, h5py.File(paths[0], "r") as g:
        assert not np.array_equal(f[layout.POSITION + "/value"][-1], g[layout.POSITION + "/value"][-1])


@pytest.mark.parametrize("extra", [(), ("silo.enabled=true", "safeguards.close_cutoff=true"),
                                   ("neighbors.sort_from=1", "kicks.enabled=true",
                                    "safeguards.temperature_reduction=true"),
                                   ("safeguards.slow_time_down=true", "dynamics.adaptive=true",
                                    "system.initial_ke=40")])
@pytest.mark.slow
def test_results_do_not_depend_on_the_thread_count(extra):
    """The serial kernel (one loop over the pair array, Newton's third law) and the parallel one
    (each pair's term once, then each grain's sum in the serial loop's order) add the same
    terms in the same order: bit-identical trajectories, with the pair filter (close cutoff)
    and the pair and grain dt limits (slow time down, adaptive step) too."""
    common = ("system.n_particles=300", "system.lx=30", "system.ly=30", "dynamics.damping=20",
              "output.steps_per_display=100000") + extra
    runs = []
    for threads in (1, 2):
        sim = Simulation(scene(*common), threads=threads, parallel=threads > 1)
        assert sim.kernel.structure.parallel == (threads > 1)  # the parallel kernel really runs
        obs = _run(sim, 1500)
        runs.append((sim.x.copy(), sim.v.copy(), obs))
    np.testing.assert_array_equal(runs[0][0], runs[1][0])
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    np.testing.assert_array_equal(runs[0][2], runs[1][2])


@pytest.mark.slow
def test_reordering_grains_in_memory_changes_nothing_but_round_off(tmp_path, run):
    """neighbors.sort_from = 1 reorders the grains by cell at every list build. The file lists
    them in the original order (its /particles/all/id is 0…N−1), so a sorted and an unsorted run
    agree frame by frame — to round-off only, since the force sums run in another order
    (1e-9σ after 300 steps of a damped gas: the differences start at 1e-16 and grow by at most
    a few decades over this horizon)."""
    files = []
    for sort_from in (0, 1):
        out = tmp_path / f"sort{sort_from}.h5"
        run(scene("system.n_particles=400", "system.lx=30", "system.ly=30", "run.steps=300",
                  f"neighbors.sort_from={sort_from}", "output.steps_per_display=50",
                  f"output.path='{out}'"))
        files.append(out)
    with h5py.File(files[0], "r") as a, h5py.File(files[1], "r") as b:
        np.testing.assert_array_equal(b[layout.ID][()], np.arange(400))
        xa, xb = a[layout.POSITION + "/value"][()], b[layout.POSITION + "/value"][()]
        va, vb = a[layout.VELOCITY + "/value"][()], b[layout.VELOCITY + "/value"][()]
        np.testing.assert_array_equal(xa[0], xb[0])  # the start, before any step
        assert np.abs(xa - xb).max() < 1e-9 and np.abs(va - vb).max() < 1e-7
        ea = a["observables/total_energy/value"][()]
        eb = b["observables/total_energy/value"][()]
        np.testing.assert_allclose(ea, eb, rtol=1e-10)


@pytest.mark.slow
def test_sorted_memory_order_is_really_different_and_ids_undo_it():
    """The reordering happens (a random start is far from cell order) and positions() returns
    the grains by their original index."""
    sc = scene("system.n_particles=400", "system.lx=30", "system.ly=30",
               "neighbors.sort_from=1", "output.steps_per_display=100000")
    sim = Simulation(sc, threads=1)
    start = sim.x.copy()
    sim.start()
    assert not np.array_equal(sim.ids, np.arange(400))
    np.testing.assert_array_equal(np.sort(sim.ids), np.arange(400))
    np.testing.assert_array_equal(sim.positions(), start)  # step 0: sorted, not moved
