"""Pair forces: −dU/dr, continuity at r_c, Newton's third law, neighbour list vs brute force."""

import numpy as np
import pytest

from granmd.effects.lj import shifted_force_energy, shifted_force_force
from granmd.simulation import Simulation
from conftest import scene

TWO_SIXTH = 2 ** (1 / 6)


@pytest.mark.parametrize("cf", [1.0, 2.5])
def test_force_is_minus_energy_gradient(cf):
    rc = cf * TWO_SIXTH
    r = np.linspace(0.85, rc * 0.999, 200)
    h = 1e-6
    numeric = -(shifted_force_energy(r + h, rc) - shifted_force_energy(r - h, rc)) / (2 * h)
    # central difference error ~ h² U''' ≈ 1e-12·1e5: far below 1e-5 relative
    np.testing.assert_allclose(shifted_force_force(r, rc), numeric, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("cf", [1.0, 2.5])
def test_energy_and_force_continuous_at_cutoff(cf):
    rc = cf * TWO_SIXTH
    eps = 1e-9
    # U_sf and F_sf vanish at r_c from below: both are O(eps) and O(eps²) close to zero
    assert abs(shifted_force_energy(rc - eps, rc)) < 1e-8
    assert abs(shifted_force_force(rc - eps, rc)) < 1e-6
    assert shifted_force_energy(rc + eps, rc) == 0.0 and shifted_force_force(rc + eps, rc) == 0.0


def _dense_random(n, lx, ly, rmin, seed, periodic=True):
    """Uniform random positions with no pair closer than rmin (many pairs inside r_c)."""
    rng = np.random.default_rng(seed)
    x = np.empty((0, 2))
    while len(x) < n:
        p = rng.uniform([0, 0], [lx, ly])
        d = x - p
        if periodic:
            d -= [lx, ly] * np.rint(d / [lx, ly])
        if len(x) == 0 or (d**2).sum(1).min() > rmin**2:
            x = np.vstack([x, p])
    return x


def _brute(x, v, lx, ly, rc, gamma, periodic=True):
    """All-pairs reference force: shifted-force LJ + damping, minimum image."""
    n = len(x)
    d = x[:, None, :] - x[None, :, :]
    if periodic:
        d[..., 0] -= lx * np.rint(d[..., 0] / lx)
        d[..., 1] -= ly * np.rint(d[..., 1] / ly)
    r = np.sqrt((d**2).sum(-1))
    np.fill_diagonal(r, np.inf)
    inside = r < rc
    rs = np.where(inside, r, 1.0)
    fmag = np.where(inside, shifted_force_force(rs, rc), 0.0)
    rhat = d / rs[..., None]
    dv = v[:, None, :] - v[None, :, :]
    vr = (dv * rhat).sum(-1)
    fd = np.where(inside, -gamma * vr, 0.0)
    f = ((fmag + fd)[..., None] * rhat).sum(1)
    u = 0.5 * np.where(inside, shifted_force_energy(rs, rc), 0.0).sum()
    power = 0.5 * np.where(inside, gamma * vr**2, 0.0).sum()
    return f, u, power


@pytest.mark.parametrize("cf,gamma,silo", [(1.0, 0.0, False), (1.0, 30.0, False),
                                           (2.5, 30.0, False), (1.0, 30.0, True)])
def test_neighbour_list_forces_equal_brute_force(cf, gamma, silo):
    n = 300 if cf == 1.0 else 50  # r_c = 2.8 at cf 2.5: fewer grains fit the start lattice
    sc = scene(f"system.n_particles={n}", "system.lx=24", "system.ly=20",
               f"system.cutoff_factor={cf}", f"dynamics.damping={gamma}",
               f"silo.enabled={'true' if silo else 'false'}", "neighbors.radius_factor=1.5",
               "dynamics.dt=0.0005")
    sim = Simulation(sc, threads=1)
    rng = np.random.default_rng(3)
    sim.x[:] = _dense_random(n, 24, 20, 0.9, 3, periodic=not silo)
    sim.v[:] = rng.normal(0, 2, sim.v.shape)
    f, u, fd = sim.evaluate_forces()
    power = -float((fd * sim.v).sum())  # Σ_i F_d,i·v_i = −Σ_pairs γ((v_i − v_j)·r̂)²
    fb, ub, pb = _brute(sim.x, sim.v, 24, 20, sc.cutoff, gamma, periodic=not silo)
    if silo:
        fb[:, 1] -= sc.silo.gravity
    assert np.count_nonzero(np.abs(fb).sum(1)) > n // 3  # the check sees real interactions
    # same pair terms summed in another order: agreement to rounding (1e-9 of the largest force)
    scale = np.abs(fb).max()
    np.testing.assert_allclose(f, fb, rtol=0, atol=1e-9 * scale)
    assert u == pytest.approx(ub, rel=1e-10)
    assert power == pytest.approx(pb, rel=1e-10, abs=1e-12)


def test_newton_third_law():
    sc = scene("system.n_particles=200", "dynamics.damping=20", "neighbors.radius_factor=2")
    sim = Simulation(sc, threads=1)
    rng = np.random.default_rng(5)
    sim.x[:] = _dense_random(200, 20, 20, 0.9, 5)
    sim.v[:] = rng.normal(0, 3, sim.v.shape)
    f, _, _ = sim.evaluate_forces()
    # pair forces are computed antisymmetrically: the sum cancels to rounding of |F|max
    assert np.abs(f.sum(0)).max() < 1e-10 * np.abs(f).max() * len(f)
