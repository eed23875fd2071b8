"""Grains of several sizes (``[grains]``): drawing, placement, the pair force at σ_ij, masses in
the dynamics and the energy, sorting, serial = parallel, checkpoints, output and starts from a
file. One size runs the single-size kernel: tests/test_golden.py (bit-identical files)."""

from __future__ import annotations

import math
import subprocess
import sys

from pathlib import Path

import h5py
import numpy as np
import pytest
from scipy.spatial import cKDTree

from granmd import rng
from granmd.config import load_scene
from granmd.effects.lj import shifted_force_force
from granmd.errors import ConfigError, InputFileError
from granmd.io import layout
from granmd.io.reader import RunFile
from granmd.scene import draw_sizes, initial_state
from granmd.simulation import Simulation

BIDISPERSE = ['grains.dispersity="bidisperse"', "grains.size_ratio=1.4"]
DEFAULT = str(Path(__file__).resolve().parents[1] / "configs" / "default.toml")


def sized(*overrides, n=256, side=26.0):
    return load_scene(None, [f"system.n_particles={n}", f"system.lx={side}", f"system.ly={side}",
                             "output.steps_per_display=1000000",
                             "output.observables_every=1000000", *overrides])


def contact_overlaps(x, size, rc, box, periodic=True) -> int:
    """Pairs closer than their contact distance (d_i + d_j)/2 (minimum image)."""
    tree = cKDTree(np.mod(x, box) if periodic else x, boxsize=box if periodic else None)
    pairs = tree.query_pairs(rc * size.max(), output_type="ndarray")
    d = x[pairs[:, 0]] - x[pairs[:, 1]]
    if periodic:
        d -= box * np.rint(d / box)
    r = np.hypot(d[:, 0], d[:, 1])
    return int(np.sum(r < 0.5 * (size[pairs[:, 0]] + size[pairs[:, 1]]) * rc * (1 - 1e-12)))


# --- drawing and placing -----------------------------------------------------------------------

def test_bidisperse_draw_has_exact_counts_in_random_order():
    sc = sized(*BIDISPERSE, "grains.small_fraction=0.3", n=1000, side=60)
    s = draw_sizes(sc, rng.new_state(5))
    assert np.sum(s == 1.0) == 300 and np.sum(s == 1.4) == 700
    # random order: the small grains are not the first 300 (P of that by chance ~ 1e-260)
    assert not np.all(s[:300] == 1.0)


def test_uniform_and_lognormal_draws_have_the_stated_moments():
    n = 20000
    u = draw_sizes(sized('grains.dispersity="uniform"', "grains.min=0.7", "grains.max=1.3",
                         n=n, side=400), rng.new_state(1))
    assert u.min() >= 0.7 and u.max() <= 1.3
    # mean of U(0.7, 1.3) is 1 with standard error 0.6/√12/√n = 1.2e-3: 5 s.e.
    assert abs(u.mean() - 1.0) < 5 * 0.6 / math.sqrt(12 * n)
    ln = draw_sizes(sized('grains.dispersity="lognormal"', "grains.spread=0.2", n=n, side=400),
                    rng.new_state(2))
    # mean 1 (s.e. 0.2/√n = 1.4e-3) and coefficient of variation 0.2 (s.e. ≈ 0.2/√(2n) ≈ 1e-3)
    assert abs(ln.mean() - 1.0) < 5 * 0.2 / math.sqrt(n)
    assert abs(ln.std() / ln.mean() - 0.2) < 5 * 0.2 / math.sqrt(2 * n)


@pytest.mark.parametrize("overrides, side, placement", [
    (BIDISPERSE, 60.0, "random"),      # area fraction 0.10: random insertion
    (BIDISPERSE, 26.0, "lattice"),     # 0.55: beyond insertion, on the lattice
    (['grains.dispersity="lognormal"', "grains.spread=0.3"], 60.0, "random"),
])
def test_no_pair_starts_closer_than_its_contact_distance(overrides, side, placement):
    sc = sized(*overrides, side=side)
    init = initial_state(sc, rng.new_state(3))
    assert init.placement == placement
    assert contact_overlaps(init.x, init.size, sc.cutoff, np.array([side, side])) == 0
    m = init.mass
    np.testing.assert_array_equal(m, init.size**2)  # grains.mass = "area" by default
    ke = 0.5 * np.sum(m[:, None] * init.v**2) / sc.system.n_particles
    assert ke == pytest.approx(sc.system.initial_ke, rel=1e-12)
    np.testing.assert_allclose((m[:, None] * init.v).sum(axis=0), 0.0, atol=1e-9)


def test_silo_start_keeps_each_grain_its_own_radius_from_the_walls():
    sc = sized(*BIDISPERSE, "silo.enabled=true", n=200, side=40)
    init = initial_state(sc, rng.new_state(4))
    r = 0.5 * init.size * sc.cutoff
    assert np.all(init.x[:, 0] >= r) and np.all(init.x[:, 0] <= 40 - r)
    assert np.all(init.x[:, 1] >= r) and np.all(init.x[:, 1] <= 40 - r)


# --- forces and dynamics -----------------------------------------------------------------------

@pytest.mark.parametrize("cutoff_factor", [1.0, 1.5])
@pytest.mark.slow
def test_pair_force_is_shifted_force_lj_at_sigma_ij(cutoff_factor):
    """F on each grain = Σ_j F_sf(r/s_ij)/s_ij·r̂ (U_ij(r) = U_sf(r/s_ij)), against numpy."""
    sc = sized(*BIDISPERSE, "dynamics.damping=0", f"system.cutoff_factor={cutoff_factor}",
               n=120, side=18 * cutoff_factor)
    sim = Simulation(sc, threads=1)
    rc = sc.cutoff
    box = np.array([sc.system.lx, sc.system.ly])
    rs = np.random.default_rng(0)
    sim.x[:] = rs.uniform(0, box, size=sim.x.shape)  # overlaps allowed: a force test
    f, u, _ = sim.evaluate_forces()
    x, s = sim.x, sim.grains.size
    d = x[:, None, :] - x[None, :, :]
    d -= box * np.rint(d / box)
    r = np.hypot(d[..., 0], d[..., 1])
    sij = 0.5 * (s[:, None] + s[None, :])
    np.fill_diagonal(r, np.inf)
    mag = shifted_force_force(r / sij, rc) / sij
    want = np.sum((mag / r)[..., None] * d, axis=1)
    assert np.sum((r < sij * rc) & np.isfinite(r)) > 50  # the test has contacts of all kinds
    np.testing.assert_allclose(f, want, rtol=1e-9, atol=1e-9 * np.abs(want).max())


def _energy_error(dt: float) -> float:
    sc = sized(*BIDISPERSE, "dynamics.damping=0", f"dynamics.dt={dt!r}", "system.initial_ke=2",
               n=256, side=26)
    sim = Simulation(sc, threads=1)
    sim.start()
    e0 = sim.energies()["total_energy"]
    worst = 0.0
    for k in range(1, 11):
        sim.run_until(int(round(k * 0.2 / dt)))
        worst = max(worst, abs(sim.energies()["total_energy"] - e0))
    return worst / abs(e0)


@pytest.mark.slow
def test_elastic_mixture_conserves_energy_to_second_order_in_dt():
    """Velocity Verlet's energy error is O(dt²): halving dt divides it by ≈ 4 (3–5.5 allowed:
    the error fluctuates with collisions), and at dt = 1e-3 it is below 1e-4 of E over 2 τ."""
    coarse, fine = _energy_error(2e-3), _energy_error(1e-3)
    assert fine < 1e-4
    assert 3.0 < coarse / fine < 5.5


@pytest.mark.slow
def test_momentum_with_masses_is_conserved_to_round_off():
    sc = sized(*BIDISPERSE, "dynamics.damping=50", n=256, side=26)
    sim = Simulation(sc, threads=1)
    sim.start()
    p0 = (sim.grains.mass[:, None] * sim.v).sum(axis=0)
    sim.run_until(2000)
    p1 = (sim.grains.mass[:, None] * sim.v).sum(axis=0)
    scale = np.sum(sim.grains.mass[:, None] * np.abs(sim.v))
    assert np.all(np.abs(p1 - p0) < 1e-11 * scale)


@pytest.mark.slow
def test_dissipated_work_closes_the_budget_with_masses():
    sc = sized(*BIDISPERSE, "dynamics.damping=30", n=256, side=26)
    sim = Simulation(sc, threads=1)
    sim.start()
    e0 = sim.energies()["total_energy"]
    sim.run_until(3000)
    e1 = sim.energies()["total_energy"]
    w = sim.accumulator("dissipated_work")
    assert e0 - e1 > 0.3 * e0  # the damping did something
    # E + W_diss constant to the integrator's error (dt = 1e-3: ~1e-5 of E, see above)
    assert abs(e1 + w - e0) < 1e-4 * e0


@pytest.mark.parametrize("boundary", [[], ["silo.enabled=true", "silo.aperture=4",
                                             "system.ly=40"]])
@pytest.mark.slow
def test_sorted_parallel_and_serial_runs_are_bit_identical(boundary):
    """Periodic, and a silo (gravity on the masses, walls with the grains' accelerations,
    re-feeds into spots free for each grain's size)."""
    common = [*BIDISPERSE, "dynamics.damping=20", "neighbors.sort_from=64", *boundary]
    out = []
    for parallel in (False, True):
        sim = Simulation(sized(*common, n=300, side=28), threads=2, parallel=parallel)
        sim.start()
        sim.run_until(6000 if boundary else 600)
        out.append((sim.positions(), sim.velocities(), sim.diameters(), sim.masses()))
        if boundary:
            assert sim.counter("exited") > 10  # the re-feed was exercised
    for a, b in zip(*out):
        np.testing.assert_array_equal(a, b)
    # sorting moved the sizes with the grains: each original grain kept its diameter
    fresh = Simulation(sized(*common, n=300, side=28), threads=1)
    np.testing.assert_array_equal(out[0][2], fresh.diameters())


@pytest.mark.slow
def test_checkpoint_restore_continues_bit_for_bit():
    sc = sized(*BIDISPERSE, "dynamics.damping=20", "neighbors.sort_from=64", n=300, side=28)
    a = Simulation(sc, threads=1)
    a.start()
    a.run_until(400)
    a.drain()
    state = {k: np.array(v) for k, v in a.state().items()}
    assert "size" in state and "mass" in state
    b = Simulation(sc, threads=1)
    b.restore(state)
    a.run_until(900)
    b.run_until(900)
    np.testing.assert_array_equal(a.positions(), b.positions())
    np.testing.assert_array_equal(a.velocities(), b.velocities())


@pytest.mark.slow
def test_kicked_grains_get_the_desired_kinetic_energy_whatever_their_mass():
    """v ~ N(0, desired_ke/m) per axis: ⟨½m|v|²⟩ of the kicked grain is desired_ke for small and
    large grains alike (its KE is exponential: s.e. desired_ke/√k over k kicks; 5 s.e.)."""
    sc = sized(*BIDISPERSE, "kicks.enabled=true", "kicks.desired_ke=3", "dynamics.damping=0",
               "system.initial_ke=0", n=64, side=2000)  # grains never meet in 3000 steps
    sim = Simulation(sc, threads=1)
    sim.start()
    ke = {1.0: [], 1.96: []}
    for step in range(1, 3001):
        before = sim.v.copy()
        sim.run_until(step)
        changed = np.flatnonzero(np.any(sim.v != before, axis=1))
        if len(changed):  # (a kick that redraws the same velocity is not seen: measure zero)
            (i,) = changed
            m = float(sim.grains.mass[i])
            ke[round(m, 2)].append(0.5 * m * float(sim.v[i] @ sim.v[i]))
    for m, values in ke.items():
        k = len(values)
        assert k > 1000, m
        assert abs(np.mean(values) - 3.0) < 5 * 3.0 / math.sqrt(k), m


# --- output, starts from a file, bad input ----------------------------------------------------

@pytest.mark.slow
def test_output_holds_diameters_and_masses_and_a_run_restarts_from_them(tmp_path):
    out = tmp_path / "mix.h5"
    base = [*BIDISPERSE, "system.n_particles=200", "system.lx=30", "system.ly=30",
            "run.steps=300", "output.steps_per_display=100"]
    done = subprocess.run([sys.executable, "-m", "granmd", "run", DEFAULT, "-q", "--set",
                           f"output.path={out}", *sum((["--set", o] for o in base), [])],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    with RunFile(out) as run:
        d, m = run.diameters(), run.masses()
        assert run.polydisperse
    assert sorted(np.unique(d / (2 ** (1 / 6)))) == pytest.approx([1.0, 1.4])
    np.testing.assert_array_equal(m, (d / 2 ** (1 / 6)) ** 2)
    sc = load_scene(None, [*base, f"initial.file={out}"])
    init = initial_state(sc, rng.new_state(9))
    np.testing.assert_allclose(init.size * sc.cutoff, d, rtol=1e-15)
    np.testing.assert_array_equal(init.mass, m)
    # a scene of one size refuses the mixture, naming the key
    mono = load_scene(None, ["system.n_particles=200", "system.lx=30", "system.ly=30",
                             f"initial.file={out}"])
    with pytest.raises(InputFileError, match="grains.dispersity"):
        initial_state(mono, rng.new_state(9))


@pytest.mark.slow
def test_start_file_without_or_with_wrong_diameters_is_refused(tmp_path):
    out = tmp_path / "mono.h5"
    done = subprocess.run([sys.executable, "-m", "granmd", "run", DEFAULT, "-q", "--set",
                           f"output.path={out}", "--set", "run.steps=10"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    sc = load_scene(None, [*BIDISPERSE, f"initial.file={out}"])
    with pytest.raises(InputFileError, match="no /particles/all/diameter"):
        initial_state(sc, rng.new_state(1))
    with h5py.File(out, "a") as f:
        f[layout.DIAMETER] = np.ones(63)
    with pytest.raises(InputFileError, match=r"diameter has shape \(63,\).*\(64,\)"):
        initial_state(sc, rng.new_state(1))
    # the CLI: one line, exit 2, no output file
    target = tmp_path / "never.h5"
    done = subprocess.run([sys.executable, "-m", "granmd", "run", DEFAULT, "--set",
                           'grains.dispersity="bidisperse"', "--set", f"initial.file={out}",
                           "--set", f"output.path={target}"], capture_output=True, text=True)
    assert done.returncode == 2 and not target.exists()
    assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr


@pytest.mark.parametrize("override, key", [
    ('grains.dispersity="trimodal"', "grains.dispersity"),
    ("grains.size_ratio=0", "grains.size_ratio"),
    ("grains.size_ratio=10.5", "grains.size_ratio"),
    ("grains.small_fraction=1.2", "grains.small_fraction"),
    ("grains.small_fraction=-0.1", "grains.small_fraction"),
    ('grains.mass="volume"', "grains.mass"),
])
def test_bad_size_keys_are_refused_naming_the_key(override, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_scene(None, [override])


def test_uniform_min_above_max_and_a_mixture_that_cannot_fit_are_refused():
    with pytest.raises(ConfigError, match="grains.min = 1.3 exceeds grains.max = 1.1"):
        load_scene(None, ['grains.dispersity="uniform"', "grains.min=1.3", "grains.max=1.1"])
    with pytest.raises(ConfigError, match="largest diameter"):
        sized(*BIDISPERSE, "grains.size_ratio=3", n=256, side=26)


@pytest.mark.slow
def test_relax_separates_an_overlapping_mixture_to_its_contact_distances():
    """FIRE on the mixture's own pair forces (initial.relax): from uniformly random, overlapping
    positions at area fraction 0.5 (below jamming, ≈ 0.84 in 2D) to a state where no grain feels
    1e-3 ε/σ: a WCA pair then overlaps by < 1e-4 of its contact distance (F ≈ 144·δ/σ² near
    contact)."""
    from granmd.relax import relax

    n, side = 200, 24.2
    sc = sized(*BIDISPERSE, f"system.n_particles={n}", n=n, side=side)
    s = draw_sizes(sc, rng.new_state(1))
    x = np.random.default_rng(2).uniform(0, side, size=(n, 2))
    assert contact_overlaps(x, s, sc.cutoff, np.array([side, side])) > 20
    relaxed, record = relax(sc, x, size=s)
    tree = cKDTree(np.mod(relaxed, side), boxsize=[side, side])
    pairs = tree.query_pairs(sc.cutoff * s.max(), output_type="ndarray")
    d = relaxed[pairs[:, 0]] - relaxed[pairs[:, 1]]
    d -= side * np.rint(d / side)
    ratio = np.hypot(d[:, 0], d[:, 1]) / (0.5 * (s[pairs[:, 0]] + s[pairs[:, 1]]) * sc.cutoff)
    assert ratio.min() > 1 - 1e-4


@pytest.mark.slow
def test_a_refed_grain_lands_where_its_own_size_fits():
    """A large grain leaves through the aperture: it is put back with no centre closer than its
    pair's contact distance (d_i + d_j)/2 (a spot free for a small grain may not be free for
    it), at least its radius from the walls."""
    sc = sized(*BIDISPERSE, "silo.enabled=true", "silo.aperture=3", "dynamics.damping=0",
               "system.initial_ke=0", "silo.gravity=0", n=40, side=30)
    sim = Simulation(sc, threads=1)
    rc = sc.cutoff
    # the top band holds a square lattice of spacing 1.7: its holes are free for a small grain
    # (contact 1.12–1.35 from the sites) but not for a large one (1.35–1.57)
    sites = [(0.85 + 1.7 * k, y) for y in (29.15, 27.45) for k in range(17)]
    sim.x[:len(sites)] = sites
    rest = len(sim.x) - len(sites)
    sim.x[len(sites):] = np.stack([3.0 + 4.0 * np.arange(rest), np.full(rest, 5.0)], axis=1)
    large = len(sites) + int(np.flatnonzero(sim.grains.size[len(sites):] == 1.4)[0])
    sim.x[large] = [15.0, 0.002]  # below the floor after one step
    sim.v[large] = [0.0, -5.0]
    sim.start()
    sim.run_until(1)
    assert sim.counter("exited") == 1
    x, s = sim.positions(), sim.diameters() / rc
    i = large  # (40 grains: not sorted, memory order is the original order)
    others = np.arange(len(x)) != i
    r = np.hypot(*(x[others] - x[i]).T)
    assert np.all(r >= 0.5 * (s[others] + s[i]) * rc * (1 - 1e-9))
    assert 0.5 * s[i] * rc <= x[i, 0] <= 30 - 0.5 * s[i] * rc
    assert x[i, 1] <= 30 - 0.5 * s[i] * rc
