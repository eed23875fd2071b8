"""Friction with contact history and rotating grains (granmd/effects/friction.py,
wall_friction.py; the engine's rotation): rolling, an oblique collision against scipy, angular
momentum, the energy budget, histories across rebuilds, serial = parallel, kill -9 and resume,
bad input. Frictionless scenes keep their kernel: tests/test_golden.py."""

from __future__ import annotations

import math
import subprocess
import sys

import h5py
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from granmd.config import load_scene
from granmd.effects.lj import lj_force
from granmd.errors import ConfigError, InputFileError
from granmd.io import layout
from granmd.scene import InitialState
from granmd.simulation import Simulation
from test_resume import assert_identical, killed_and_resumed

RC = 2 ** (1 / 6)
QUIET = ["output.steps_per_display=1000000", "output.observables_every=1000000"]


def scene(*overrides):
    return load_scene(None, ["friction.enabled=true", *QUIET, *overrides])


# --- rolling and collisions -------------------------------------------------------------------

@pytest.mark.slow
def test_a_disk_sliding_on_a_frictional_floor_ends_rolling():
    """v₀ = 3, no spin, μ_w = 0.5, g = 1: sliding friction μg decelerates it and spins it up
    until v = aω; the rigid-body result for I = ½ma² is v = v₀/(1 + ½) = 2 after
    t* = (v₀ − v)/(μg) = 2. The soft floor holds the disk's centre at h < a (its weight
    compresses the contact), so the friction acts with the lever arm h and v = v₀/(1 + ½a/h):
    that within 2e-3 (the tangential spring's residual oscillation), the rigid-body 2 within 1 %."""
    sc = scene("silo.enabled=true", "silo.wall_friction=0.5", "system.n_particles=2",
               "system.lx=40", "system.ly=40", "dynamics.damping=1", "silo.aperture=1",
               "system.initial_ke=0")
    a = 0.5 * RC
    x = np.array([[22.0, 0.999 * a], [2.0, 38.0]])
    v = np.array([[3.0, 0.0], [0.0, 0.0]])
    sim = Simulation(sc, initial=InitialState(x, v, "file"))
    sim.start()
    sim.run_until(1500)  # 1.5 τ: still sliding
    assert sim.v[0, 0] - a * -sim.grains.omega[0] > 0.2
    sim.run_until(8000)  # rolling, before it reaches the wall at x = 40
    vx, w, h = sim.v[0, 0], sim.grains.omega[0], sim.x[0, 1]
    assert 0.98 < h / a < 1.0
    assert abs(vx - (-a * w)) < 2e-3 * vx  # rolls without slipping (ω < 0: clockwise)
    assert vx == pytest.approx(3.0 / (1 + 0.5 * a / h), rel=2e-3)
    assert vx == pytest.approx(2.0, rel=1e-2)


def _reference_collision(mu, b, speed, t_end):
    """Two equal disks (m = 1, d = r_c, I = ½m(d/2)²), WCA normal force, no damping, the
    tangential spring k_t with the Coulomb limit μ|F_n| in continuous time: ξ̇ = v_t while it
    sticks; while it slides ξ is held at the limit (ξ̇ = μḞ_n/k_t·sign ξ) until k_t·v_t·sign ξ
    < μḞ_n. Integrated by DOP853 (rtol 1e-11) from contact, impact parameter ``b``."""
    kt = 1000.0 / 3.0
    a = 0.5 * RC

    def forces(y):
        x1, y1, x2, y2, vx1, vy1, vx2, vy2, w1, w2, xi = y
        dx, dy = x1 - x2, y1 - y2
        r = math.hypot(dx, dy)
        nx, ny = dx / r, dy / r
        if r >= RC:
            return None
        fn = lj_force(r) - lj_force(RC)
        dfn = (24.0 * (-26.0 * r**-14 + 7.0 * r**-8))  # dF_n/dr
        vn = (vx1 - vx2) * nx + (vy1 - vy2) * ny
        vt = -(vx1 - vx2) * ny + (vy1 - vy2) * nx - a * (w1 + w2)
        return r, nx, ny, fn, dfn * vn, vt

    def rhs(t, y):
        x1, y1, x2, y2, vx1, vy1, vx2, vy2, w1, w2, xi = y
        c = forces(y)
        if c is None:
            return [vx1, vy1, vx2, vy2, 0, 0, 0, 0, 0, 0, 0]
        r, nx, ny, fn, dfn, vt = c
        limit = mu * fn
        ft = -kt * xi
        if abs(ft) >= limit and kt * vt * math.copysign(1.0, xi) >= mu * dfn:
            ft = -math.copysign(limit, xi)  # sliding: held at the limit
            dxi = mu * dfn / kt * math.copysign(1.0, xi)
        else:
            dxi = vt
        fx, fy = fn * nx - ft * ny, fn * ny + ft * nx
        lever = a - 0.5 * (2 * a - r)
        torque = -lever * ft
        inertia = 0.5 * a * a
        return [vx1, vy1, vx2, vy2, fx, fy, -fx, -fy, torque / inertia, torque / inertia, dxi]

    y0 = [-0.5 * math.sqrt(RC**2 - b * b), 0.5 * b, 0.5 * math.sqrt(RC**2 - b * b), -0.5 * b,
          speed, 0.0, -speed, 0.0, 0.0, 0.0, 0.0]
    sol = solve_ivp(rhs, (0, t_end), y0, method="DOP853", rtol=1e-11, atol=1e-13,
                    max_step=1e-3)
    return sol.y[:, -1]


def _granmd_collision(mu, b, speed, t_end, dt):
    sc = scene("system.n_particles=2", "system.lx=40", "system.ly=40", "dynamics.damping=0",
               f"friction.mu={mu}", f"friction.kt={1000.0 / 3.0!r}", "friction.gamma_t=0",
               f"dynamics.dt={dt!r}", "guards.collision_resolution=0")
    c = 20.0
    h = 0.5 * math.sqrt(RC**2 - b * b)
    x = np.array([[c - h, c + 0.5 * b], [c + h, c - 0.5 * b]])
    v = np.array([[speed, 0.0], [-speed, 0.0]])
    sim = Simulation(sc, initial=InitialState(x, v, "file"))
    sim.start()
    sim.run_until(int(round(t_end / dt)))
    return sim.v.copy(), sim.grains.omega.copy()


@pytest.mark.parametrize("mu", [10.0, 0.1])
@pytest.mark.slow
def test_oblique_collision_agrees_with_an_independent_integration(mu):
    """Impact parameter 0.4σ at relative speed 4: μ = 10 sticks throughout, μ = 0.1 slides
    then sticks. Outgoing velocities and spins at dt = 1e-4 within 2e-3 of the reference
    (velocity Verlet's O(dt²) error and the O(dt) timing of the stick–slip switches, measured:
    the error halves with dt), and the dt = 2e-4 error larger (convergence, not coincidence)."""
    ref = _reference_collision(mu, 0.4, 2.0, 0.5)
    vr, wr = ref[4:8].reshape(2, 2), ref[8:10]
    assert abs(wr[0]) > 0.1  # the collision spun the disks
    errs = []
    for dt in (2e-4, 1e-4):
        v, w = _granmd_collision(mu, 0.4, 2.0, 0.5, dt)
        errs.append(max(np.abs(v - vr).max(), 0.5 * RC * np.abs(w - wr).max()))
    assert errs[1] < 2e-3
    assert errs[1] < errs[0]


@pytest.mark.slow
def test_isolated_cluster_conserves_angular_and_linear_momentum():
    """L = Σ m (r − R) × v + Σ I ω about the centre of mass, in a box 200σ wide (no image
    ever meets): the contact torques' lever arms add up to r, so L changes only by rounding.
    The cluster sits near x = 100, where a position's last bit is 1.4e-14: each drift rounds
    each grain's m r × v by ~1e-14·|v|, a random walk of ~1e-11 over 5000 steps and 40 grains
    (measured 5e-11, 1e-12 of the scale Σ|m (r − R) × v| + Σ I|ω|); bound 1e-10 of the scale.
    Lever arms of a full radius instead of a − δ/2 change L by 1e-3 of it (measured)."""
    n = 40
    rs = np.random.default_rng(1)
    k = np.arange(n)
    x = np.stack([100 + 1.45 * (k % 7), 100 + 1.45 * (k // 7)], 1) + rs.normal(0, 0.05, (n, 2))
    size = np.where(rs.random(n) < 0.5, 1.0, 1.4)
    m = size**2
    v = rs.normal(0, 1, (n, 2))
    v -= (m[:, None] * v).sum(0) / m.sum()
    sc = scene(f"system.n_particles={n}", "system.lx=200", "system.ly=200",
               "dynamics.damping=20", 'grains.dispersity="bidisperse"',
               "guards.collision_resolution=0")
    sim = Simulation(sc, initial=InitialState(x, v, "file", size=size, mass=m))
    sim.start()

    def momenta():
        g = sim.grains
        com = (g.mass[:, None] * g.x).sum(0) / g.mass.sum()
        d = g.x - com
        arm = g.mass * (d[:, 0] * g.v[:, 1] - d[:, 1] * g.v[:, 0])
        spin = 0.5 * g.mass * (0.5 * g.size * RC) ** 2 * g.omega
        return arm.sum() + spin.sum(), np.abs(arm).sum() + np.abs(spin).sum(), \
            (g.mass[:, None] * g.v).sum(0)

    l0, _, p0 = momenta()
    sim.run_until(5000)
    l1, scale, p1 = momenta()
    assert np.abs(sim.grains.omega).max() > 0.1
    assert abs(l1 - l0) < 1e-10 * scale
    assert np.all(np.abs(p1 - p0) < 1e-12 * np.abs(m[:, None] * v).sum())


def _budget_error(dt):
    sc = scene("system.n_particles=256", "system.lx=26", "system.ly=26", "dynamics.damping=5",
               "system.initial_ke=5", 'grains.dispersity="bidisperse"', f"dynamics.dt={dt!r}",
               "output.observables_every=10", "output.steps_per_display=1000000")
    sim = Simulation(sc)
    sim.start()
    rows = []
    sim.run_until(int(round(3 / dt)), lambda b: rows.append(b.rows))
    r = np.concatenate(rows)
    col = {k: r[:, i] for i, k in enumerate(sim.observable_columns)}
    total = (col["total_energy"] + col["rotational_energy"] + col["dissipated_work"]
             + col["friction_work"])
    assert col["friction_work"][-1] > 0.1 * total[0]  # friction did a share of the work
    return np.abs(total - total[0]).max() / total[0]


@pytest.mark.slow
def test_energy_budget_closes_to_second_order_in_dt():
    """E_kin + E_rot + U + W_diss + W_friction: the largest deviation over 3 τ falls by ≈ 4 when
    dt halves (3–5 allowed) and is below 1e-4 of E at dt = 1e-3."""
    coarse, fine = _budget_error(2e-3), _budget_error(1e-3)
    assert fine < 1e-4
    assert 3.0 < coarse / fine < 5.0


@pytest.mark.slow
def test_histories_survive_rebuilds_and_sorting():
    """The same sticking gas with the list rebuilt every step and every 10 steps, sorted by cell
    or not: the contacts' histories carried over, the runs agree to rounding (1e-9 after 2000
    steps; a history lost at a rebuild would move grains by ~1e-3)."""
    common = ["system.n_particles=300", "system.lx=28", "system.ly=28", "dynamics.damping=10",
              "friction.mu=1.0"]
    out = []
    for interval, sort_from in ((1, 0), (10, 0), (10, 64)):
        sim = Simulation(scene(*common, f"neighbors.interval={interval}",
                               f"neighbors.sort_from={sort_from}"))
        sim.start()
        sim.run_until(2000)
        omega = np.empty(sim.n)
        omega[sim.ids] = sim.grains.omega
        out.append((sim.positions(), omega))
    for x, w in out[1:]:
        np.testing.assert_allclose(x, out[0][0], atol=1e-9)
        np.testing.assert_allclose(w, out[0][1], atol=1e-7)


@pytest.mark.parametrize("boundary", [[], ["silo.enabled=true", "silo.wall_friction=0.5",
                                             "system.ly=40"]])
@pytest.mark.slow
def test_serial_and_parallel_kernels_are_bit_identical(boundary):
    common = ["system.n_particles=300", "system.lx=28", "system.ly=28", "dynamics.damping=10",
              'grains.dispersity="bidisperse"', "neighbors.sort_from=64", *boundary]
    out = []
    for parallel in (False, True):
        sim = Simulation(scene(*common), threads=2, parallel=parallel)
        sim.start()
        sim.run_until(2000)
        omega = np.empty(sim.n)
        omega[sim.ids] = sim.grains.omega
        out.append((sim.positions(), sim.velocities(), omega))
    for a, b in zip(*out):
        np.testing.assert_array_equal(a, b)


SILO = """\
[system]
n_particles = 300
lx = 30.0
ly = 40.0
[grains]
dispersity = "bidisperse"
[friction]
enabled = true
[silo]
enabled = true
aperture = 4.0
wall_friction = 0.5
[dynamics]
damping = 10.0
[neighbors]
sort_from = 1
[run]
steps = 20000
checkpoint_every = 1000
[output]
path = "out.h5"
steps_per_display = 500
observables_every = 10
"""


@pytest.mark.slow
def test_kill9_and_resume_of_a_frictional_silo_is_bitwise_identical(tmp_path):
    resumed, reference = killed_and_resumed(tmp_path, SILO, 8000)
    with h5py.File(reference, "r") as f:
        assert f[layout.ANGULAR_VELOCITY + "/value"].shape == (41, 300)
        assert int(f[layout.COUNTERS].attrs["exited"]) > 10  # re-feeds happened
    assert_identical(resumed, reference)


# --- bad input --------------------------------------------------------------------------------

@pytest.mark.parametrize("override, key", [
    ("friction.mu=-0.1", "friction.mu"), ("friction.kt=0", "friction.kt"),
    ("friction.kt=-5", "friction.kt"), ("friction.gamma_t=-1", "friction.gamma_t"),
    ('friction.kt="stiff"', "friction.kt"), ("friction.inertia_factor=0", "friction.inertia_factor"),
])
def test_bad_friction_keys_are_refused_naming_the_key(override, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        load_scene(None, [override])


def test_wall_friction_needs_friction_and_a_silo():
    with pytest.raises(ConfigError, match="needs friction.enabled"):
        load_scene(None, ["silo.enabled=true", "silo.wall_friction=0.5"])


@pytest.mark.slow
def test_a_start_file_with_malformed_spins_is_refused(tmp_path):
    out = tmp_path / "spin.h5"
    r = subprocess.run([sys.executable, "-m", "granmd", "run",
                        str(__import__("pathlib").Path(__file__).parents[1] / "configs/default.toml"),
                        "-q", "--set", f"output.path={out}", "--set", "run.steps=20",
                        "--set", "friction.enabled=true", "--set", "dynamics.damping=5"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    sc = scene(f"initial.file={out}", "dynamics.damping=5")
    from granmd import rng
    from granmd.scene import initial_state

    init = initial_state(sc, rng.new_state(1))  # its spins are read back
    with h5py.File(out, "r") as f:
        np.testing.assert_array_equal(init.omega, f[layout.ANGULAR_VELOCITY + "/value"][-1])
    with h5py.File(out, "a") as f:
        f[layout.ANGULAR_VELOCITY + "/value"][-1, 3] = np.nan
    with pytest.raises(InputFileError, match="angular_velocity/value holds non-finite values"):
        initial_state(sc, rng.new_state(1))


@pytest.mark.slow
def test_frames_hold_the_rotation_and_gsd_exports_it(tmp_path):
    """The run file's angle and angular velocity frames, and the GSD export: orientation the
    rotation θ about z, angmom the quaternion 2q ⊗ (0, 0, 0, Iω), moment_inertia (0, 0, ½ma²)."""
    gsd = pytest.importorskip("gsd.hoomd")
    out = tmp_path / "spin.h5"
    r = subprocess.run([sys.executable, "-m", "granmd", "run",
                        str(__import__("pathlib").Path(__file__).parents[1] / "configs/default.toml"),
                        "-q", "--set", f"output.path={out}", "--set", "run.steps=2000",
                        "--set", "output.steps_per_display=500", "--set", "friction.enabled=true",
                        "--set", "dynamics.damping=5"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with h5py.File(out, "r") as f:
        theta = f[layout.ANGLE + "/value"][-1]
        omega = f[layout.ANGULAR_VELOCITY + "/value"][-1]
    assert np.abs(omega).max() > 0.1
    g = tmp_path / "spin.gsd"
    r = subprocess.run([sys.executable, "-m", "granmd", "export", str(out), str(g)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    frame = gsd.open(str(g))[-1]
    q = frame.particles.orientation.astype(float)
    np.testing.assert_allclose(np.angle(np.exp(1j * 2 * np.arctan2(q[:, 3], q[:, 0]))),
                               np.angle(np.exp(1j * theta)), atol=1e-5)
    inertia = 0.5 * (0.5 * RC) ** 2
    np.testing.assert_allclose(frame.particles.moment_inertia[:, 2], inertia, rtol=1e-6)
    p = frame.particles.angmom.astype(float)
    lz = 0.5 * (q[:, 0] * p[:, 3] - q[:, 3] * p[:, 0])  # (½ q* ⊗ p)_z
    np.testing.assert_allclose(lz, inertia * omega, rtol=1e-5, atol=1e-6)
