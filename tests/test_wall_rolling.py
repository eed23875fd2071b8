"""Rolling resistance at the ``[[walls]]`` (granmd/effects/wall_rolling.py): a disk rolling on a
flat frictional wall decelerates as the rolling model says and the budget closes; a grain in
rigid co-rotation with a turning circle feels no rolling torque; a grain on the treadmill of a
turning circle sits where the rolling torque holds it, and its power at the wall is booked; a wall's rolling_friction without the grains' rolling is refused. One
kernel for all (a fixed floor and a turning circle in one scene)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from granmd.config import scene_from_toml_text
from granmd.errors import ConfigError
from granmd.scene import InitialState
from granmd.simulation import Simulation

RC = 2 ** (1 / 6)
A = 0.5 * RC
KN = 2000.0
MU_R = 0.1
OMEGA = 0.5
CENTER = (20.0, 25.0)
RADIUS = 8.0
SCENE = f"""
[system]
n_particles = {{n}}
lx = 40.0
ly = 40.0
initial_ke = 0.0
[contact]
model = "hooke"
kn = {KN}
[dynamics]
dt = 0.001
restitution = 0.5
[friction]
enabled = true
mu = 0.5
rolling_mu = {MU_R}
rolling_kr = 1000.0
rolling_gamma = 1.0
[gravity]
g = {{g}}
[output]
steps_per_display = 1000000
observables_every = 100
[[walls]]
from = [0.0, 2.0]
to = [40.0, 2.0]
friction = 0.5
[[walls]]
center = [{CENTER[0]}, {CENTER[1]}]
radius = {RADIUS}
friction = 0.5
angular_velocity = {OMEGA}
pivot = [{{px}}, {{py}}]
"""


def scene(n, g=1.0, pivot=CENTER):
    return scene_from_toml_text(SCENE.format(n=n, g=g, px=pivot[0], py=pivot[1]), "test")


def start(sc, x, v, omega):
    sim = Simulation(sc, initial=InitialState(np.asarray(x, float), np.asarray(v, float), "file"))
    sim.grains.omega[:] = omega
    sim.start()
    return sim


def budget(sim, rows):
    r = np.concatenate(rows)
    c = {k: r[:, i] for i, k in enumerate(sim.observable_columns)}
    total = (c["total_energy"] + c["gravitational_energy"] + c["rotational_energy"]
             + c["dissipated_work"] + c["friction_work"] - c["wall_work"])
    return c, total


def test_a_disk_rolling_on_a_flat_wall_decelerates_as_the_rolling_model_says():
    """A disk (radius a, I = ½ma²) rolling at v₀ = 1 on the fixed floor under g = 1. Its rolling
    spring slides at once (k_r ψ reaches μ_r F_n within 1e-4 τ), so the wall's rolling torque is
    a·μ_r F_n against the spin, F_n = mg. With no slip (v = −aω, μ_w = 0.5 ≫ the friction
    needed), m v̇ = F_x and I ω̇ = h F_x + a μ_r m g (h = a − δ the lever of F_x, δ = mg/2k_n)
    give v̇ = −μ_r g/(½ + h/a) = −(2/3) μ_r g (1 + δ/3a): from v(t) over 1 ≤ t ≤ 8 τ to 1 %
    (the floor's history is ξ and ψ; the dashpots add nothing in steady rolling). The budget
    total + E_grav + E_rot + W_diss + W_friction − W_walls holds to 1e-3 of the energy the rolling took."""
    delta = 1.0 / (2.0 * KN)
    h = A - delta
    sc = scene(2)
    sim = start(sc, [[5.0, 2.0 + h], [CENTER[0], CENTER[1] - RADIUS + A]],
                [[1.0, 0.0], [0.0, 0.0]], [-1.0 / A, 0.0])
    rows, ts, vs = [], [], []
    for k in range(1, 81):
        sim.run_until(100 * k, lambda b: rows.append(b.rows))
        if k >= 10:
            ts.append(sim.time)
            vs.append(sim.v[0, 0])
    expected = -MU_R / (0.5 + h / A)
    assert np.polyfit(ts, vs, 1)[0] == pytest.approx(expected, rel=1e-2)
    slip = -sim.v[0, 0] - A * sim.grains.omega[0]  # t̂ = ẑ × n̂ = −x̂ on the floor
    assert abs(slip) < 1e-2 * sim.v[0, 0]
    c, total = budget(sim, rows)
    lost = c["friction_work"][-1] + c["dissipated_work"][-1]
    assert lost > 0.3  # ½(1 + ½)(1 − v²) of the disk's energy, v ≈ 0.47 at t = 8
    assert np.abs(total - total[0]).max() < 1e-3 * lost


def test_a_grain_co_rotating_with_a_turning_circle_feels_no_rolling_torque():
    """A grain against the inside of the circle turning at Ω = 0.5, without gravity, started in
    rigid co-rotation (orbit and spin Ω): its rolling velocity a(ω − Ω_w) is 0, so it keeps
    spinning at Ω to 1e-6 over 20 τ. (Were Ω_w taken as 0, as LAMMPS fix wall/gran does, the
    rolling torque a μ_r F_n ≈ 0.1 would stop its spin within a few τ.)"""
    rr = RADIUS - A
    sim = start(scene(2, g=0.0), [[CENTER[0] + rr, CENTER[1]], [5.0, 10.0]],
                [[0.0, OMEGA * rr], [0.0, 0.0]], [OMEGA, 0.0])
    sim.run_until(20000)
    assert sim.grains.omega[0] == pytest.approx(OMEGA, rel=1e-6)
    d = sim.x[0] - CENTER
    assert (d[0] * sim.v[0, 1] - d[1] * sim.v[0, 0]) / (d @ d) == pytest.approx(OMEGA, rel=1e-3)


def test_a_grain_on_the_treadmill_of_a_turning_circle_sits_at_tan_phi_mu_r():
    """One grain in the circle turning at Ω = 0.5 under g = 1: it can sit still at an angle φ
    from the bottom (toward the wall's motion), spinning at ω = ΩR/a so that its contact point
    moves with the wall (no slip). Then it rolls on the wall at v_r = a(ω − Ω) = Ω(R − a) > 0,
    the rolling spring slides and the wall's rolling torque is −a μ_r F_n; the spin is steady
    when the friction's torque −h F_t balances it (F_t = −a μ_r F_n/h along t̂ = −θ̂: up the
    wall), and the grain is still when that balances gravity: tan φ = μ_r a/h. Started there,
    it stays there over 20 τ (φ to 1e-3, speed below 1e-3 ΩR, ω = ΩR/a to 1e-3). Its rolling
    dissipates μ_r F_n Ω(R − a) (the walls' work), of which the rolling torque's power at the
    wall's spin, −a μ_r F_n Ω, is a/(R − a) = 7.5 %: the budget holds to 1e-3 of the walls'
    work only with it booked."""
    h = A - 1.0 / (2.0 * KN) * math.cos(math.atan(MU_R))
    phi = math.atan(MU_R * A / h)
    rr = RADIUS - h
    x0 = [CENTER[0] + rr * math.sin(phi), CENTER[1] - rr * math.cos(phi)]
    sim = start(scene(2), [x0, [5.0, 2.0 + h]], [[0.0, 0.0], [0.0, 0.0]],
                [OMEGA * RADIUS / A, 0.0])
    rows = []
    sim.run_until(20000, lambda b: rows.append(b.rows))
    d = sim.x[0] - CENTER
    assert math.atan2(d[0], -d[1]) == pytest.approx(phi, rel=1e-3)
    assert np.hypot(*sim.v[0]) < 1e-3 * OMEGA * RADIUS
    assert sim.grains.omega[0] == pytest.approx(OMEGA * RADIUS / A, rel=1e-3)
    c, total = budget(sim, rows)
    assert c["wall_work"][-1] == pytest.approx(20.0 * MU_R * math.cos(phi) * OMEGA
                                               * (RADIUS - A), rel=2e-2)
    assert np.abs(total - total[0]).max() < 1e-3 * c["wall_work"][-1]


def test_a_walls_rolling_friction_needs_the_grains_rolling():
    text = SCENE.format(n=2, g=1.0, px=20.0, py=25.0).replace("rolling_mu = 0.1", "rolling_mu = 0.0")
    text = text.replace("friction = 0.5\nangular_velocity", "friction = 0.5\nrolling_friction = 0.2\n"
                        "angular_velocity")
    with pytest.raises(ConfigError) as err:
        scene_from_toml_text(text, "scene.toml")
    assert "walls[1]: rolling_friction = 0.2 needs the grains' rolling resistance" in str(err.value)
    assert "\n" not in str(err.value)
