"""The hooke and hertz contact laws (granmd/effects/hooke.py, hertz.py, rolling.py,
granmd/contact_numbers.py): the force and energy of a pair against the equations, e for every
pair and speed, limit_damping, the energy budget, rolling resistance, angular momentum,
serial = parallel, checkpoints, bad input. WCA scenes keep their kernel: tests/test_golden.py.
The LAMMPS cross-checks: tests/test_lammps_contacts.py."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granmd import contact_numbers as cn
from granmd import contact_table
from granmd.config import load_scene
from granmd.errors import ConfigError
from granmd.scene import InitialState
from granmd.simulation import Simulation

RC = 2 ** (1 / 6)
QUIET = ["output.steps_per_display=1000000", "output.observables_every=1000000"]


def scene(model, *overrides):
    return load_scene(None, [f'contact.model="{model}"', "dynamics.restitution=0.9",
                             "system.initial_ke=1", *QUIET, *overrides])


def _pair_forces(sc, r, sizes, v_rel=0.0):
    """(F on grain 0 along x, ½ΣU) of two grains ``r`` apart along x, approaching at v_rel."""
    size = np.array(sizes, float)
    m = size**2
    x = np.array([[10.0, 10.0], [10.0 + r, 10.0]])
    v = np.array([[0.5 * v_rel, 0.0], [-0.5 * v_rel, 0.0]])
    sim = Simulation(sc, initial=InitialState(x, v, "file", size=size, mass=m)
                     if sc.sized else InitialState(x, v, "file"))
    f, u, fd = sim.evaluate_forces()[:3]
    return f[0, 0], u, fd[0, 0], sim


@pytest.mark.slow
@pytest.mark.parametrize("model", ["hooke", "hertz"])
def test_a_static_pair_feels_the_law_and_its_energy(model):
    """A pair of a base and a 1.4 grain at rest, overlap δ = 0.02: F = k_n δ (hooke) or
    k_n √(δR_eff) δ (hertz) pushing them apart, U = ½k_n δ² or (2/5)k_n a δ², to rounding."""
    sc = scene(model, 'grains.dispersity="bidisperse"', "contact.kn=1000", "system.lx=20",
               "system.ly=20", "system.n_particles=2")
    a0, a1 = 0.5 * RC, 0.7 * RC
    delta = 0.02
    fx, u, fd, _ = _pair_forces(sc, a0 + a1 - delta, (1.0, 1.4))
    reff = a0 * a1 / (a0 + a1)
    ka = 1000.0 * (1.0 if model == "hooke" else math.sqrt(delta * reff))
    assert -fx == pytest.approx(ka * delta, rel=1e-12)  # grain 0 is pushed to −x
    assert u == pytest.approx((0.5 if model == "hooke" else 0.4) * ka * delta**2, rel=1e-12)
    assert fd == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("model", ["hooke", "hertz"])
def test_the_dashpot_follows_each_pairs_own_mass(model):
    """An approaching pair at the same overlap: the dashpot is γ_n·v_n with γ_n = β(e)√(m_eff k_n)
    (hooke) or √2α(e)√(m_eff k_n a) (hertz), m_eff of the pair (½ for two base grains, 0.662
    for a base and a 1.4 grain of area masses)."""
    for sizes in ((1.0, 1.0), (1.0, 1.4)):
        sc = scene(model, 'grains.dispersity="bidisperse"', "contact.kn=1000",
                   "system.n_particles=2")
        a0, a1 = 0.5 * RC * sizes[0], 0.5 * RC * sizes[1]
        delta, vn = 0.01, 0.3
        _, _, fd, _ = _pair_forces(sc, a0 + a1 - delta, sizes, v_rel=vn)
        m0, m1 = sizes[0] ** 2, sizes[1] ** 2
        meff = m0 * m1 / (m0 + m1)
        reff = a0 * a1 / (a0 + a1)
        if model == "hooke":
            gamma = cn.hooke_damping_factor(0.9) * math.sqrt(meff * 1000.0)
        else:
            gamma = cn.tsuji_damping_factor(0.9) * math.sqrt(meff * 1000.0 *
                                                             math.sqrt(delta * reff))
        assert -fd == pytest.approx(gamma * vn, rel=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("model", ["hooke", "hertz"])
def test_limit_damping_never_pulls(model):
    """A receding pair at a tiny overlap, with a strong dashpot: without limit_damping the
    normal force attracts; with it the force is exactly zero (elastic + dashpot cut at 0)."""
    common = ("contact.kn=1000", "system.n_particles=2", "dynamics.restitution=0.2")
    delta = 1e-4
    f_free = _pair_forces(scene(model, *common), RC - delta, (1, 1), v_rel=-2.0)[0]
    f_lim = _pair_forces(scene(model, *common, "contact.limit_damping=true"), RC - delta,
                         (1, 1), v_rel=-2.0)[0]
    assert f_free > 0.0  # grain 0 pulled towards +x, to grain 1
    assert f_lim == 0.0


@pytest.mark.slow
@pytest.mark.parametrize("model", ["hooke", "hertz"])
def test_every_pair_and_speed_rebounds_with_the_chosen_e(model):
    """Head-on pairs in the kernel at 0.25, 1 and 4 × the impact speed, small–small,
    small–large and large–large (1 : 1.4), e = 0.9, 50 steps a collision: averaged over 8
    phases of where in a step the contact begins, e is within 1e-3 of 0.9 (measured: hooke
    ≤ 1.4e-4, hertz ≤ 1.6e-4 — the Tsuji polynomial's own fit); each single phase within 5e-3
    (the last step of contact is taken whole or not: a jump ≈ 2γ_n dt/m_eff = 4e-3 for the
    lightest pair). WCA's e moves with size and speed instead (tests/test_sizes.py)."""
    sc = scene(model, 'grains.dispersity="bidisperse"', "system.n_particles=128",
               "system.lx=20", "system.ly=20")
    u = contact_table._speed(sc)
    for name, a, b in contact_table.size_pairs(sc):
        for factor in contact_table.TABLE_FACTORS:
            es = [contact_table.head_on(sc, factor * u, (a, b), k / 8) for k in range(8)]
            assert abs(np.mean(es) - 0.9) < 1e-3, (name, factor, es)
            assert max(abs(e - 0.9) for e in es) < 5e-3, (name, factor, es)


def _budget(model, dt, *extra):
    sc = scene(model, 'grains.dispersity="bidisperse"', "system.n_particles=128",
               "system.lx=20", "system.ly=20", f"dynamics.dt={dt!r}",
               "output.observables_every=10", "output.steps_per_display=1000000", *extra)
    sim = Simulation(sc)
    sim.start()
    rows = []
    sim.run_until(int(round(3 / dt)), lambda b: rows.append(b.rows))
    r = np.concatenate(rows)
    col = {k: r[:, i] for i, k in enumerate(sim.observable_columns)}
    total = col["total_energy"] + col["dissipated_work"]
    if "friction_work" in col:
        total = total + col["rotational_energy"] + col["friction_work"]
    assert col["dissipated_work"][-1] > 0.2 * total[0]  # the dashpot took a share
    return np.abs(total - total[0]).max() / total[0]


@pytest.mark.slow
@pytest.mark.parametrize("model, extra", [
    ("hooke", ()), ("hertz", ()),
    ("hooke", ("friction.enabled=true", "friction.rolling_mu=0.1", "friction.rolling_kr=200",
               "friction.rolling_gamma=1")),
])
def test_energy_budget_closes_and_converges(model, extra):
    """E_kin + U (+ E_rot) + W_dissipated (+ W_friction, rolling's torques in it) over 3 τ of a
    bidisperse gas at φ ≈ 0.47: the largest deviation is below 2e-3 of E at 50 steps a
    collision and falls by at least 3 when dt halves (the dashpot switches on at contact,
    so the order is between 1 and 2: measured 3.4–4.8)."""
    coarse, fine = _budget(model, 1e-3, *extra), _budget(model, 5e-4, *extra)
    assert coarse < 2e-3
    assert coarse / fine > 3.0


def _cluster(model, *extra):
    n = 40
    rs = np.random.default_rng(3)
    k = np.arange(n)
    x = np.stack([100 + 1.40 * (k % 7), 100 + 1.40 * (k // 7)], 1) + rs.normal(0, 0.05, (n, 2))
    size = np.where(rs.random(n) < 0.5, 1.0, 1.4)
    m = size**2
    v = rs.normal(0, 1, (n, 2))
    v -= (m[:, None] * v).sum(0) / m.sum()
    sc = scene(model, f"system.n_particles={n}", "system.lx=200", "system.ly=200",
               'grains.dispersity="bidisperse"', "friction.enabled=true", *extra)
    sim = Simulation(sc, initial=InitialState(x, v, "file", size=size, mass=m))
    sim.start()
    return sim


def _momenta(sim):
    g = sim.grains
    com = (g.mass[:, None] * g.x).sum(0) / g.mass.sum()
    d = g.x - com
    arm = g.mass * (d[:, 0] * g.v[:, 1] - d[:, 1] * g.v[:, 0])
    spin = 0.5 * g.mass * (0.5 * g.size * RC) ** 2 * g.omega
    return arm.sum() + spin.sum(), np.abs(arm).sum() + np.abs(spin).sum()


@pytest.mark.slow
@pytest.mark.parametrize("model, extra", [
    ("hooke", ("friction.rolling_mu=0.2", "friction.rolling_kr=200", "friction.rolling_gamma=1")),
    ("hertz", ('friction.model="mindlin"', "friction.kt=500")),
])
def test_an_isolated_cluster_keeps_its_angular_momentum(model, extra):
    """The rolling torques ±R_eff F_r and the tangential ones (lever arms a − δ/2) cancel
    pairwise: L about the centre of mass changes only by rounding (bound 1e-10 of its scale,
    as tests/test_friction.py argues) while the grains spin."""
    sim = _cluster(model, *extra)
    l0, _ = _momenta(sim)
    sim.run_until(4000)
    l1, scale = _momenta(sim)
    assert np.abs(sim.grains.omega).max() > 0.05
    assert abs(l1 - l0) < 1e-10 * scale


@pytest.mark.slow
def test_rolling_resistance_brakes_the_spins_of_a_pile():
    """60 grains settle into a pile on a silo floor, started spinning (ω from N(0, 2)), with no
    sliding friction (μ = 0) and centre-reflecting walls: without rolling resistance nothing
    exerts a torque and every ω stays as it was, to the last bit; with it (μ_r = 0.5) the
    rolling springs of the pile's lasting contacts brake the spins: the rms ω falls below a
    third of its start within 8 τ."""
    def run(*extra):
        sc = scene("hooke", "friction.enabled=true", "friction.mu=0", "silo.enabled=true",
                   "system.n_particles=60", "system.lx=10", "system.ly=30",
                   "silo.aperture=0.2", "dynamics.restitution=0.3", *extra)
        sim = Simulation(sc)
        w0 = np.random.default_rng(5).normal(0.0, 2.0, sim.n)
        sim.grains.omega[:] = w0
        sim.start()
        sim.run_until(8000)
        return w0, sim.grains.omega.copy()
    w0, w = run()
    np.testing.assert_array_equal(np.sort(w), np.sort(w0))
    w0, w = run("friction.rolling_mu=0.5", "friction.rolling_kr=500", "friction.rolling_gamma=2")
    assert np.sqrt(np.mean(w**2)) < np.sqrt(np.mean(w0**2)) / 3


@pytest.mark.slow
def test_rolling_histories_survive_rebuilds_and_sorting():
    """A sticky frictional gas with rolling resistance, the list rebuilt every step or every
    10, the grains sorted by cell or not: the runs agree to rounding (1e-8 after 1500 steps).
    Sorting swaps some pairs' order in memory, which reverses t̂: the rolling history ψ then
    changes sign (ξ does not); a ψ carried with its old sign moves grains by ~1e-3."""
    common = ("system.n_particles=300", "system.lx=28", "system.ly=28", "system.initial_ke=2",
              "friction.enabled=true", "friction.mu=1", "friction.rolling_mu=0.3",
              "friction.rolling_kr=300", "friction.rolling_gamma=1", "dynamics.restitution=0.5")
    out = []
    for interval, sort_from in ((1, 0), (10, 0), (10, 64), (1, 64)):
        sim = Simulation(scene("hooke", *common, f"neighbors.interval={interval}",
                               f"neighbors.sort_from={sort_from}"))
        sim.start()
        sim.run_until(1500)
        omega = np.empty(sim.n)
        omega[sim.ids] = sim.grains.omega
        out.append((sim.positions(), omega))
    for x, w in out[1:]:
        np.testing.assert_allclose(x, out[0][0], atol=1e-8)
        np.testing.assert_allclose(w, out[0][1], atol=1e-6)


@pytest.mark.slow
def test_serial_and_parallel_kernels_are_bit_identical():
    common = ("system.n_particles=300", "system.lx=28", "system.ly=28", "system.initial_ke=2",
              'grains.dispersity="bidisperse"', "neighbors.sort_from=64", "friction.enabled=true",
              "friction.rolling_mu=0.1", "friction.rolling_kr=200", "friction.rolling_gamma=1",
              "contact.limit_damping=true")
    out = []
    for parallel in (False, True):
        sim = Simulation(scene("hooke", *common), threads=2, parallel=parallel)
        sim.start()
        sim.run_until(1500)
        omega = np.empty(sim.n)
        omega[sim.ids] = sim.grains.omega
        out.append((sim.positions(), sim.velocities(), omega))
    for a, b in zip(*out):
        np.testing.assert_array_equal(a, b)


@pytest.mark.slow
def test_a_checkpoint_restores_rolling_histories_bit_for_bit():
    """state() at step 700, restored into a new Simulation, then both to 1500: identical (the
    contacts' ξ and ψ rows are part of the state)."""
    common = ("system.n_particles=300", "system.lx=28", "system.ly=28", "system.initial_ke=2",
              'grains.dispersity="bidisperse"', "friction.enabled=true",
              "friction.rolling_mu=0.1", "friction.rolling_kr=200", "friction.rolling_gamma=1")
    a = Simulation(scene("hooke", *common))
    a.start()
    a.run_until(700)
    state = {k: np.array(v) for k, v in a.state().items()}
    assert state["xi"].shape[1] == 2 and np.count_nonzero(state["xi"][:, 1]) > 10
    b = Simulation(scene("hooke", *common))
    b.restore(state)
    a.run_until(1500)
    b.run_until(1500)
    np.testing.assert_array_equal(a.positions(), b.positions())
    np.testing.assert_array_equal(a.grains.omega, b.grains.omega)


HOOKE_SILO = """\
[system]
n_particles = 300
lx = 30.0
ly = 40.0
initial_ke = 1.0
[grains]
dispersity = "bidisperse"
[contact]
model = "hooke"
collision_time = 0.05
limit_damping = true
[friction]
enabled = true
rolling_mu = 0.1
rolling_kr = 200.0
rolling_gamma = 1.0
[silo]
enabled = true
aperture = 4.0
wall_friction = 0.5
[dynamics]
restitution = 0.8
[neighbors]
sort_from = 1
[run]
steps = 12000
checkpoint_every = 1000
[output]
path = "out.h5"
steps_per_display = 500
observables_every = 10
"""


@pytest.mark.slow
def test_kill9_and_resume_of_a_hooke_rolling_silo_is_bitwise_identical(tmp_path):
    """The contacts' ξ and ψ rows (and the walls' histories) go through the checkpoint in the
    file and back: a run killed at step ~6000 and resumed equals the uninterrupted one."""
    from test_resume import assert_identical, killed_and_resumed

    assert_identical(*killed_and_resumed(tmp_path, HOOKE_SILO, 6000))


def test_kn_auto_gives_the_collision_time():
    """contact.kn = "auto": the base pair's collision lasts contact.collision_time (hooke, with
    its dashpot; hertz, elastic, at the impact speed)."""
    for model in ("hooke", "hertz"):
        sc = scene(model, "contact.collision_time=0.08")
        rec = cn.record(sc)
        assert rec["base_collision_time"] == pytest.approx(0.08, rel=1e-9)


@pytest.mark.parametrize("overrides, says", [
    (['contact.model="hookean"'], "contact.model"),
    (['contact.model="hooke"', "contact.kn=0"], "contact.kn"),
    (['contact.model="hooke"', "contact.kn=-3"], "contact.kn"),
    (['contact.model="hooke"', 'contact.kn="soft"'], "contact.kn"),
    (['contact.model="hooke"', "dynamics.restitution=1.2"], "dynamics.restitution"),
    (['contact.model="hooke"', "dynamics.restitution=-0.5"], "dynamics.restitution"),
    (['contact.model="hooke"', "dynamics.restitution=0.9", "dynamics.damping=5"],
     "both set"),
    (['contact.model="hooke"', "dynamics.restitution=0.9", "contact.collision_time=0.01"],
     r"dynamics.dt ≤ 0\.0005"),
    (["friction.enabled=true", 'friction.model="mindlin"'], "mindlin"),
    (['contact.model="hooke"', "friction.enabled=true", 'friction.model="mindlin"'],
     "mindlin"),
    (["friction.rolling_mu=-0.1"], "friction.rolling_mu"),
    (["friction.enabled=true", "friction.rolling_mu=0.1"], "rolling_kr"),
    (["friction.rolling_mu=0.1", "friction.rolling_kr=5"], "friction.enabled"),
    (["friction.rolling_gamma=-1"], "friction.rolling_gamma"),
    (["contact.limit_damping=true"], "wca"),
    (["contact.kn=100"], "wca"),
])
def test_bad_contact_keys_are_refused_in_one_line(overrides, says):
    with pytest.raises(ConfigError, match=says) as err:
        load_scene(None, ["system.initial_ke=1", *overrides])
    assert "\n" not in str(err.value)


def test_hooke_and_hertz_leave_the_wca_kernel_alone():
    """A WCA scene's effects are the seed's: no hooke or hertz term, no rolling hook."""
    from granmd.effects import enabled_effects

    names = [e.name for e in enabled_effects(load_scene(None, []))]
    assert names[:2] == ["lj", "damping"] and "hooke" not in names and "rolling" not in names
    names = [e.name for e in enabled_effects(scene("hooke"))]
    assert "lj" not in names and "damping" not in names and "hooke" in names
