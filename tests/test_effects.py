"""Each seed effect, pinned down: gravity, walls, re-feed, kicks, the three safeguards, zero
cost when off, and the energy budget across effects."""

import h5py
import numpy as np
import pytest

from granmd.io import layout
from granmd.effects import enabled_effects
from granmd.engine import structure_of
from granmd.simulation import Simulation
from conftest import scene, wide


def _run(sim, steps, events=None):
    """Rows (``wide`` columns) and frames of a run to ``steps``; event rows into ``events``."""
    sim.start()
    rows, frames = [sim.take_observables()], [sim.take_frames()]

    def keep(batch):
        rows.append(batch.rows)
        frames.append(batch.frames)
        if events is not None:
            events.append(batch.events)

    assert not sim.run_until(steps, keep).is_fault, "the run faulted"
    fr = [np.concatenate([f[k] for f in frames]) for k in range(4)]
    return wide(sim, np.concatenate(rows)), fr


@pytest.mark.slow
def test_free_fall_is_the_parabola():
    """Velocity Verlet integrates a constant force exactly: y = y0 + v0 t − g t²/2 to rounding."""
    sc = scene("silo.enabled=true", "silo.gravity=2", "system.n_particles=2", "system.lx=40",
               "system.ly=40", "dynamics.damping=0", "output.steps_per_display=10")
    sim = Simulation(sc, threads=1)
    sim.x[:] = [[10.0, 30.0], [30.0, 30.0]]
    sim.v[:] = [[0.0, 1.5], [0.0, 0.0]]
    _, (step, t, x, v) = _run(sim, 2000)
    np.testing.assert_allclose(x[:, 0, 1], 30 + 1.5 * t - t**2, rtol=0, atol=1e-10)
    np.testing.assert_allclose(v[:, 0, 1], 1.5 - 2 * t, rtol=0, atol=1e-10)
    np.testing.assert_allclose(x[:, 1, 1], 30 - t**2, rtol=0, atol=1e-10)


@pytest.mark.parametrize("dt", [1e-3, 5e-4])
@pytest.mark.slow
def test_bouncing_on_the_floor_keeps_the_energy(dt):
    """A grain dropped from 0.5σ bounces every 2τ. Each bounce of a plain mirror changes the
    energy by g(2|y| − |v_h|·dt), up to ±2e-3 ε here (cancelling only for a uniform bounce
    phase); the floor's correction removes it: KE + g·y is kept to rounding (1e-11 of E, 20
    bounces; measured 2e-13)."""
    steps = round(40.0 / dt)
    sc = scene("silo.enabled=true", "silo.gravity=1", "system.n_particles=2", "system.lx=20",
               "system.ly=20", "dynamics.damping=0", f"dynamics.dt={dt}",
               "output.steps_per_display=100000", "output.observables_every=10")
    sim = Simulation(sc, threads=1)
    sim.x[:] = [[2.0, 0.5], [18.0, 10.0]]
    sim.v[:] = [[0.0, 0.0], [0.0, 0.0]]
    obs, _ = _run(sim, steps)
    e = obs[:, 3] + obs[:, 6]  # kinetic + g·y (the grains never touch: U = 0)
    assert (obs[:, 4] == 0).all()
    assert sim.counter("exited") == 0 and obs[:, 3].max() > 0.4  # it fell and bounced
    assert np.abs(e - e[0]).max() / e[0] < 1e-11


@pytest.mark.parametrize("start,vel", [((0.3, 10.0), (-3.0, 0.5)),   # left wall
                                       ((19.7, 10.0), (3.0, -0.5)),  # right wall
                                       ((4.0, 19.7), (0.5, 3.0)),    # ceiling
                                       ((3.0, 0.3), (0.5, -3.0))])   # floor, beside the aperture
def test_elastic_reflection_at_each_wall(start, vel):
    sc = scene("silo.enabled=true", "silo.gravity=0", "system.n_particles=2", "dynamics.damping=0",
               "output.steps_per_display=1")
    sim = Simulation(sc, threads=1)
    sim.x[:] = [start, (15.0, 15.0)]
    sim.v[:] = [vel, (0.0, 0.0)]
    _, (step, t, x, v) = _run(sim, 400)
    speed = np.hypot(v[:, 0, 0], v[:, 0, 1])
    np.testing.assert_allclose(speed, np.hypot(*vel), rtol=1e-14)  # speed and energy kept
    assert (x[:, 0] >= 0).all() and (x[:, 0, 0] <= 20).all() and (x[:, 0, 1] <= 20).all()
    flipped = 0 if start[0] in (0.3, 19.7) else 1
    assert np.sign(v[-1, 0, flipped]) == -np.sign(vel[flipped])  # the normal component turned
    assert sim.counter("exited") == 0


@pytest.mark.slow
def test_kicks_thermalise_at_desired_ke():
    """γ = 0, kicks on: T → desired_ke, and v_x is Gaussian with variance T.

    T of 64 grains fluctuates by ≈ 1/√64 = 12 % per sample, decorrelating in ≈ 64 steps (every
    grain kicked once); 20 000 averaged steps give ≈ 300 samples, a 0.7 % error: 5 % is 7σ."""
    sc = scene("kicks.enabled=true", "kicks.desired_ke=5.05", "dynamics.damping=0",
               "run.steps=30000", "output.steps_per_display=100")
    sim = Simulation(sc, threads=1)
    obs, (_, _, _, v) = _run(sim, 30_000)
    t_late = obs[10_000:, 2].mean()
    assert t_late == pytest.approx(5.05, rel=0.05)
    assert sim.counter("kicks") == 30_000
    vx = v[100:, :, 0].ravel()
    assert vx.var() == pytest.approx(t_late, rel=0.1)  # 12 800 draws, fewer independent ones
    # Gaussian: excess kurtosis ≈ 0 (uniform would be −1.2), |skew| small
    z = (vx - vx.mean()) / vx.std()
    assert abs((z**4).mean() - 3.0) < 0.3 and abs((z**3).mean()) < 0.15


@pytest.mark.slow
def test_silo_drains_linearly_and_refeeds_without_overlap():
    sc = scene("silo.enabled=true", "dynamics.damping=5", "run.steps=30000",
               "output.steps_per_display=1")
    sim = Simulation(sc, threads=1)
    obs, (step, t, x, v) = _run(sim, 30_000)
    count, exited = obs[:, 11], obs[:, 12]
    assert exited[-1] > 50 and np.array_equal(count, -exited)
    # no grain ever leaves the box
    assert (x >= 0).all() and (x[..., 0] <= 20).all() and (x[..., 1] <= 20).all()
    # every insertion: the frame of the step a grain was fed back holds no pair closer than r_c
    fed = np.nonzero(np.diff(exited) > 0)[0] + 1
    assert len(fed) > 30
    for k in fed:
        jumped = np.nonzero(x[k, :, 1] - x[k - 1, :, 1] > 5.0)[0]
        assert len(jumped) >= 1
        for i in jumped:
            d = np.hypot(*(x[k] - x[k, i]).T)
            d[i] = np.inf
            assert d.min() >= sc.cutoff
    # after the transient the count falls linearly: R² of a line over the second half
    half = len(count) // 2
    tt, cc = obs[half:, 1], count[half:]
    fit = np.polyfit(tt, cc, 1)
    r2 = 1 - ((cc - np.polyval(fit, tt)) ** 2).sum() / ((cc - cc.mean()) ** 2).sum()
    assert fit[0] < 0 and r2 > 0.95


@pytest.mark.slow
def test_every_exit_is_logged_with_its_step_grain_and_x():
    """The exit log has one row per exit, at the step the exit count rose, naming the grain that
    was fed back at that step (original index: the grains are reordered in memory here) and its
    x inside the aperture, where the frame before shows it (it moved by at most one step's
    travel, ≤ 0.05σ at these speeds)."""
    sc = scene("silo.enabled=true", "dynamics.damping=5", "neighbors.sort_from=2",
               "output.steps_per_display=1")
    sim = Simulation(sc, threads=1)
    events = []
    obs, (step, t, x, v) = _run(sim, 8000, events)
    ev = np.concatenate(events)
    ev = ev[ev[:, 3] == sim.kernel.slots.event_log["exit"]]
    exits = np.diff(obs[:, 12]).astype(int)
    assert exits.sum() > 10 and sim.counter("exits_unlogged") == 0
    np.testing.assert_array_equal(ev[:, 0], np.repeat(obs[1:, 0], exits))
    half = 0.5 * sc.silo.aperture * sc.cutoff
    for s, g, xe, _ in ev:
        k, g = int(np.searchsorted(step, s)), int(g)
        assert step[k] == s and x[k, g, 1] - x[k - 1, g, 1] > 5.0  # fed back at that step
        assert abs(xe - 10.0) <= half and abs(x[k - 1, g, 0] - xe) < 0.05


@pytest.fixture(scope="module")
def default_counters():
    sc = scene("safeguards.close_cutoff=true", "safeguards.temperature_reduction=true",
               "safeguards.slow_time_down=true", "run.steps=5000", "output.steps_per_display=1000")
    sim = Simulation(sc, threads=1)
    _run(sim, 5000)
    return sim


@pytest.mark.slow
def test_safeguards_do_not_fire_in_the_default_scene(default_counters):
    c = default_counters.counters()
    assert c["close_cutoff"] == 0 and c["temperature_reductions"] == 0 and c["slowed_steps"] == 0


@pytest.mark.slow
def test_close_cutoff_fires_when_built_to():
    """close_distance 0.7 at KE 50: pairs come within 0.7σ on both axes and feel no force."""
    sc = scene("safeguards.close_cutoff=true", "safeguards.close_distance=0.7",
               "system.initial_ke=50", "dynamics.damping=0", "output.steps_per_display=1000")
    sim = Simulation(sc, threads=1)
    sim.x[:2] = [[5.0, 5.0], [5.3, 5.3]]  # one pair starts inside the test box
    f, u, _ = sim.evaluate_forces()
    assert np.abs(f[:2]).max() < 1e3  # U(0.42σ) would give |F| ≈ 1e6
    _run(sim, 3000)
    assert sim.counter("close_cutoff") > 0


@pytest.mark.slow
def test_temperature_reduction_fires_and_books_energy():
    sc = scene("safeguards.temperature_reduction=true", "safeguards.ke_factor=1.5",
               "dynamics.damping=0", "run.steps=3000", "output.steps_per_display=1000")
    sim = Simulation(sc, threads=1)
    logged = []
    obs, _ = _run(sim, 3000, logged)
    events = np.concatenate(logged)
    n = sim.counter("temperature_reductions")
    assert n > 10 and len(events) == n
    assert (events[:, 2] > 15.0).all()  # KE before > 1.5 × initial_ke
    removed = obs[:, 9]
    budget = obs[:, 5] + removed  # E + energy the safeguard removed
    assert removed[-1] > 0.1 * obs[0, 5]
    assert np.abs(budget - budget[0]).max() / obs[0, 5] < 1e-3  # VV error (see test_dynamics)


@pytest.mark.slow
def test_slow_time_down_shortens_the_step_and_time_stays_exact():
    sc = scene("safeguards.slow_time_down=true", "safeguards.close_distance=0.7",
               "system.initial_ke=50", "dynamics.damping=0", "output.steps_per_display=1000")
    sim = Simulation(sc, threads=1)
    obs, _ = _run(sim, 4000)
    slowed = sim.counter("slowed_steps")
    assert 0 < slowed < 4000
    dts = np.diff(obs[:, 1])
    np.testing.assert_allclose(np.sort(np.unique(np.round(dts, 12))), [1e-5, 1e-3])
    assert np.count_nonzero(dts < 1e-4) == slowed
    assert obs[-1, 1] == pytest.approx((4000 - slowed) * 1e-3 + slowed * 1e-5, rel=1e-12)


def test_disabled_effects_compile_nothing():
    off = scene("dynamics.damping=0")
    assert [e.name for e in enabled_effects(off)] == ["lj"]
    assert structure_of(off, False) != structure_of(scene(), False)
    assert [e.name for e in enabled_effects(scene())] == ["lj", "damping"]
    every = scene("silo.enabled=true", "kicks.enabled=true", "safeguards.close_cutoff=true",
                  "safeguards.temperature_reduction=true", "safeguards.slow_time_down=true",
                  "dynamics.adaptive=true")
    assert {e.name for e in enabled_effects(every)} == {
        "lj", "damping", "gravity", "walls", "refeed", "kicks", "close_cutoff",
        "temperature_reduction", "slow_time_down", "adaptive_step"}


@pytest.mark.slow
def test_absent_section_and_disabled_effect_give_identical_files(tmp_path, run):
    from test_dynamics import _exact

    out = tmp_path / "o.h5"
    a = scene("run.steps=300", f"output.path='{out}'")
    b = scene("run.steps=300", f"output.path='{out}'", "kicks.enabled=false",
              "silo.enabled=false", "safeguards.close_cutoff=false",
              "safeguards.temperature_reduction=false", "safeguards.slow_time_down=false")
    contents = []
    for k, sc in enumerate((a, b)):
        run(sc)
        items = {}
        with h5py.File(out, "r") as f:
            f.visititems(lambda n, o: items.update(
                {n + "@": {k2: _exact(v) for k2, v in o.attrs.items()}}
                | ({n: _exact(o[()])} if isinstance(o, h5py.Dataset) else {})))
        contents.append(items)
        out.rename(tmp_path / f"{k}.h5")
    assert contents[0] == contents[1]


@pytest.mark.parametrize("extra", [("silo.enabled=true", "dynamics.damping=5"),
                                   ("kicks.enabled=true", "dynamics.damping=5")])
@pytest.mark.slow
def test_energy_budget_across_effects(extra):
    """E_kin + U + Σg·y + W_damping − E_kicks + E_safeguards − E_refeed stays constant to
    integration accuracy (VV's bounded collision error ≈ 2e-4 of E; wall reflections add
    2g|y| ≤ 2g·v·dt per bounce)."""
    sim = Simulation(scene(*extra, "output.steps_per_display=10000"), threads=1)
    obs, _ = _run(sim, 20_000)
    signs = layout.BUDGET_SIGNS
    cols = {"gravitational_energy": 6, "dissipated_work": 7, "kick_energy": 8,
            "safeguard_energy": 9, "refeed_energy": 10}
    budget = obs[:, 5] + sum(signs[k] * obs[:, c] for k, c in cols.items())
    moved = max(np.abs(obs[:, c]).max() for c in cols.values())
    assert moved > 0.2 * abs(obs[0, 5])  # the terms carry real energy
    scale = abs(obs[0, 5]) + abs(obs[0, 6])
    assert np.abs(budget - budget[0]).max() / scale < 2e-3
