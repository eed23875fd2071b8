"""``walls.rough_base`` (granmd/effects/rough_base.py): a grain rests in a gap between two bumps
where the geometry puts it, or on the segment beneath when the gap is wider than it; a bump
returns a head-on grain with the pair law's restitution; an endless row has no seam; the energy
budget closes with a vibrating rough segment; bad bases are refused in one line."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.optimize import brentq

from granmd.config import scene_from_toml_text
from granmd.errors import ConfigError
from granmd.scene import InitialState
from granmd.simulation import Simulation

RC = 2 ** (1 / 6)
A = 0.5 * RC
KN = 2000.0


def text(n, spacing=1.25, mu=0.5, dt=5e-4, every=1000000, grains=""):
    """Wall 0: an endless rough floor at y = 2 (bumps of one grain's diameter, ``spacing``
    apart, one at x = 0); wall 1: a rough vertical wall at x = 15 (bumps at y = 3, 4, …);
    wall 2: a rough segment at y = 10, 1 ≤ x ≤ 13, vibrating along y. Hooke, e = 0.5, μ = 0.5
    between grains, g = 1 along −y."""
    return f"""
[system]
n_particles = {n}
lx = 20.0
ly = 20.0
initial_ke = 0.0
{grains}
[contact]
model = "hooke"
kn = {KN}
[dynamics]
dt = {dt}
restitution = 0.5
[friction]
enabled = true
mu = 0.5
[gravity]
g = 1.0
[output]
steps_per_display = 1000000
observables_every = {every}
[[walls]]
from = [0.0, 2.0]
to = [20.0, 2.0]
friction = {mu}
rough_base = {{ diameter = 1.0, spacing = {spacing} }}
[[walls]]
from = [15.0, 3.0]
to = [15.0, 18.0]
friction = 0.5
rough_base = {{ diameter = 1.0, spacing = 1.0 }}
[[walls]]
from = [1.0, 10.0]
to = [13.0, 10.0]
friction = 0.5
oscillate = {{ amplitude = 0.2, frequency = 1.0, direction = [0.0, 1.0] }}
rough_base = {{ diameter = 1.0, spacing = 1.0 }}
"""


def start(sc, x, v):
    sim = Simulation(sc, initial=InitialState(np.asarray(x, float), np.asarray(v, float), "file"))
    sim.start()
    return sim


ASIDE = [17.5, 3.0]  # (a grain that falls onto the floor right of wall 1, away from the others)


def resting_height(half_gap):
    """Height above the line of a frictionless grain resting on two bumps at ±half_gap: the
    overlap δ with 2k_nδ cos α = mg, cos α = y/(a + R_b − δ), y² = (a + R_b − δ)² − half_gap²."""
    def balance(d):
        return 2.0 * KN * d * math.sqrt((RC - d) ** 2 - half_gap ** 2) / (RC - d) - 1.0

    d = brentq(balance, 0.0, 0.1)
    return math.sqrt((RC - d) ** 2 - half_gap ** 2), d


def test_a_grain_rests_in_a_gap_between_two_bumps_where_the_geometry_says():
    """Bumps of diameter r_c 1.25 σ apart: frictionless grains dropped into three gaps (one at
    the row's seam, between bump 15 and bump 16 ≡ 0) settle at its centre, at the height of the
    force balance on the two bumps (above: 1e-9 σ, the settling's residue after 10 τ at e =
    0.5). With μ_w = 0.5 the tangential springs hold a landed grain up to one overlap δ higher
    (a frictional rest is not unique)."""
    y, delta = resting_height(0.625)
    x0 = [[0.625, 3.2], [19.375, 3.2], [10.625, 3.2]]
    for mu, tol in ((0.0, 1e-9), (0.5, delta)):
        sim = start(scene_from_toml_text(text(3, mu=mu), "t"), x0, np.zeros((3, 2)))
        sim.run_until(20000)
        got = sim.x[:3]
        np.testing.assert_allclose(got[:, 0], [0.625, 19.375, 10.625], atol=1e-9)
        assert np.all(np.abs(got[:, 1] - (2.0 + y)) < tol), (got[:, 1] - 2.0 - y, tol)


def test_a_grain_in_a_gap_wider_than_itself_rests_on_the_segment():
    """Bumps 2.5 σ apart: a grain at a gap's centre is 1.25 σ > a + R_b from both bumps and
    rests on the segment itself, at h = a − mg/(2k_n) (the wall's mirror contact)."""
    sim = start(scene_from_toml_text(text(2, spacing=2.5, mu=0.0), "t"), [[3.75, 2.8], ASIDE],
                np.zeros((2, 2)))
    sim.run_until(20000)
    assert sim.x[0, 0] == pytest.approx(3.75, abs=1e-9)
    assert sim.x[0, 1] - 2.0 == pytest.approx(A - 1.0 / (2.0 * KN), abs=1e-9)


def test_an_endless_row_has_no_seam():
    """Bumps 1 σ apart (closer than a + R_b = r_c: a grain near x = 0 touches bump −1 ≡ 19):
    a grain dropped at x = 0.05 and one at x = 10.05 (the same place relative to the bumps)
    follow the same path to 1e-9 σ over 5 τ."""
    sc = scene_from_toml_text(text(2, spacing=1.0), "t")
    sim = start(sc, [[0.05, 3.5], [10.05, 3.5]], [[-0.3, 0.0], [-0.3, 0.0]])
    moved = False
    for k in range(1, 11):
        sim.run_until(1000 * k)
        dx = (sim.x[0, 0] - sim.x[1, 0] + 10.0) % 20.0 - 10.0
        assert abs(dx - (-10.0)) < 1e-9 or abs(dx - 10.0) < 1e-9
        assert sim.x[0, 1] == pytest.approx(sim.x[1, 1], abs=1e-9)
        moved |= sim.x[0, 0] > 1.0  # (it crossed the seam: wrapped to the box's far side)
    assert moved


def head_on_restitution(phase):
    """A grain sent at 2 σ/τ along +x into bump 5 of wall 1 (centre (15, 8)), starting 0.03 σ +
    ``phase``·v dt short of contact: −v_n(out)/v_n(in) along the line from the bump's centre."""
    sc = scene_from_toml_text(text(2), "t")
    v0 = 2.0
    x = 15.0 - RC - 0.03 - phase * v0 * sc.dynamics.dt
    sim = start(sc, [[x, 8.0], ASIDE], [[v0, 0.0], [0.0, 0.0]])
    sim.run_until(400)  # (the contact lasts ≈ 0.07 τ, 145 steps)
    n = sim.x[0] - [15.0, 8.0]
    n /= np.linalg.norm(n)
    assert np.linalg.norm(sim.x[0] - [15.0, 8.0]) > RC  # (out of contact)
    return (sim.v[0] @ n) / v0


def test_a_bump_returns_a_grain_with_the_pair_restitution():
    """Hooke with e = 0.5: a bump is a partner of infinite mass (m_eff = m), whose dashpot
    β(e)√(m_eff k_n) gives e itself. Averaged over 8 phases of where in a step the contact
    begins, e = 0.5 to 1e-3 (measured 4e-4; each phase to 2e-2: the last step of contact is
    taken whole or not, a jump ≈ 2γ_n dt/m = 0.019; gravity during the 0.08 τ shifts the normal
    by 3e-3 rad).
    The equal pair's γ_n = β√(k_n/2) instead would give e = 0.62."""
    es = [head_on_restitution(k / 8) for k in range(8)]
    assert abs(np.mean(es) - 0.5) < 1e-3, es
    assert max(abs(e - 0.5) for e in es) < 2e-2, es


def _budget(dt):
    """Twelve grains dropped onto the vibrating rough segment (wall 2) for 10 τ: the largest
    deviation of total + E_rot + W_diss + W_friction + E_grav − W_walls, in units of the
    largest |W_walls|."""
    xs = [[1.5 + 1.05 * i, 11.5 + 0.5 * (i % 2)] for i in range(12)]
    sc = scene_from_toml_text(text(12, dt=dt, every=int(round(0.05 / dt))), "t")
    sim = start(sc, xs, np.zeros((12, 2)))
    rows = []
    sim.run_until(int(round(10.0 / dt)), lambda b: rows.append(b.rows))
    r = np.concatenate(rows)
    c = {k: r[:, i] for i, k in enumerate(sim.observable_columns)}
    budget = c["total_energy"].copy()
    for o in sim.kernel.columns:  # (E_rot, W_diss, W_friction, E_grav, −W_walls)
        if o.budget_sign is not None:
            budget += o.budget_sign * c[o.name]
    assert np.abs(c["wall_work"]).max() > 1.0  # the vibrating bumps did work
    return np.abs(budget - budget[0]).max() / np.abs(c["wall_work"]).max()


@pytest.mark.slow
def test_the_budget_closes_on_a_vibrating_rough_base():
    """Deviation below 1e-3 of the walls' work at dt = 5e-4 (measured 9.2e-5; 2.6e-4 at dt =
    1e-3, 1.7e-5 at 2.5e-4) and falling when dt halves (the integrator's own error; the bumps'
    energy is the pair's U, their work booked as the flat walls')."""
    coarse, fine = _budget(1e-3), _budget(5e-4)
    assert fine < 1e-3
    assert coarse / fine > 2.5


BAD = [("diameter = 0.0, spacing = 1.0", "walls[0]: rough_base.diameter = 0.0: Input should "
        "be greater than 0"),
       ("diameter = 1.0, spacing = -1.0", "walls[0]: rough_base.spacing = -1.0:"),
       ("diameter = 1.0, spacing = 30.0", "walls[0]: rough_base.spacing = 30 is longer than the "
        "segment"),
       ("diameter = 1.0, spacing = 0.1", "walls[0]: rough_base.spacing = 0.1 is less than a "
        "quarter of the bumps' diameter"),
       ("diameter = 1.0, spacing = 0.9", "walls[0] spans the periodic box (system.lx = 20) but "
        "rough_base.spacing = 0.9 does not divide it"),
       ("diameter = 1.0, spacing = 1.0, jitter = 0.1", "walls[0]: unknown key "
        "'rough_base.jitter'")]


@pytest.mark.parametrize("base, message", BAD)
def test_bad_rough_bases_are_refused_in_one_line(base, message):
    body = text(3).replace("rough_base = { diameter = 1.0, spacing = 1.25 }",
                           f"rough_base = {{ {base} }}")
    with pytest.raises(ConfigError) as err:
        scene_from_toml_text(body, "scene.toml")
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_a_rough_circle_exits_2_with_one_line_and_no_file(tmp_path):
    out = tmp_path / "out.h5"
    scene = tmp_path / "bad.toml"
    scene.write_text(text(3) + "[[walls]]\ncenter = [5.0, 5.0]\nradius = 3.0\n"
                     "rough_base = { diameter = 1.0, spacing = 1.0 }\n")
    r = subprocess.run([sys.executable, "-m", "granmd", "run", str(scene), "--set",
                        f'output.path="{out}"'], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1
    assert "walls[3]: rough_base is a row of grains along a segment, not a circle" in r.stderr
    assert not out.exists()
