"""The kinetic theory of cooling inelastic hard disks (granmd/analysis/kinetic_theory.py): its
one-size limit, the bookkeeping of a mixture's pairs, and the seed's cooling gas against it."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from granmd.analysis import kinetic_theory as K
from granmd.analysis.report import analyse_file

RC = 2 ** (1 / 6)
ROOT = Path(__file__).resolve().parents[1]


def constant(e):
    return lambda sab, mu, energy: e


def test_contact_value_of_one_size_is_hendersons():
    for phi in (0.05, 0.3, 0.6):
        want = (1 - 7 * phi / 16) / (1 - phi) ** 2
        assert K.contact_value(phi, 1.3, 1.3, 1.3, 1.3**2) == pytest.approx(want, rel=1e-14)


def test_one_size_gives_the_closed_form():
    """A = (1 − e²)·n·χ·d·√(π/m), d the Barker–Henderson diameter at T (Brilliantov & Pöschel,
    ch. 7, d = 2)."""
    n, area, t = 400, 400 / 0.2, 4.0
    pred = K.HaffPrediction(constant(0.9)).compute(np.full(n, RC), np.ones(n), area, t, RC)
    d = K.barker_henderson_diameter(RC, t)
    phi = 0.2 * math.pi * d * d / 4
    chi = (1 - 7 * phi / 16) / (1 - phi) ** 2
    want = (1 - 0.81) * 0.2 * chi * d * math.sqrt(math.pi)
    assert pred.cooling_rate(t) == pytest.approx(want, rel=1e-12)
    assert pred.tau == pytest.approx(2 / (want * math.sqrt(t)), rel=1e-12)


def test_barker_henderson_diameter_is_below_contact_and_grows_as_t_falls():
    d = [K.barker_henderson_diameter(RC, t) for t in (100.0, 10.0, 1.0, 0.01)]
    assert all(a < b for a, b in zip(d, d[1:])) and d[-1] < RC
    assert d[-1] > 0.97 * RC  # a cold gas's contacts turn close to r_c


def test_a_mixture_of_nearly_equal_grains_cools_as_one_size():
    """Two species of diameters 1 and 1 + 1e-9 (and masses 1, 1 + 2e-9): the pair sums with
    their factors ½ (like) and 1 (unlike) must add up to the one-size rate."""
    n, area, t = 400, 2000.0, 2.0
    one = K.HaffPrediction(constant(0.8)).compute(np.full(n, RC), np.ones(n), area, t, RC)
    d = np.where(np.arange(n) % 2 == 0, RC, RC * (1 + 1e-9))
    two = K.HaffPrediction(constant(0.8)).compute(d, (d / RC) ** 2, area, t, RC)
    assert len(two.species) == 2
    assert two.cooling_rate(t) == pytest.approx(one.cooling_rate(t), rel=1e-7)


def test_constant_e_and_diameter_give_haffs_law(monkeypatch):
    """With e and d independent of T, dT/dt = −A·T^{3/2} is solved by T0/(1 + t/τ)² exactly."""
    monkeypatch.setattr(K, "barker_henderson_diameter", lambda rc, t: rc)
    pred = K.HaffPrediction(constant(0.9)).compute(np.full(100, RC), np.ones(100), 500.0, 5.0, RC)
    times = np.linspace(0, 5 * pred.tau, 50)
    np.testing.assert_allclose(pred.temperature(times), 5.0 / (1 + times / pred.tau) ** 2,
                               rtol=1e-6)


@pytest.mark.slow
def test_seed_cooling_gas_follows_the_kinetic_theory(tmp_path):
    """configs/cooling.toml (64 grains, area fraction 0.16, γ = 0.181): the fitted Haff τ within
    10 % of the theory's. Why 10 %: Enskog's theory of a dilute hard-disk gas holds to a few per
    cent (molecular chaos at φ = 0.16), the soft contact's effective diameter to ~1 %, and τ of a
    64-grain run fluctuates by ≈ 3 % between seeds (scripts/tune_cooling.py: 66.9 ± 0.6 over six
    seeds for the time to T = 1); a change of the force, the masses or the e used would move the
    ratio by far more (e.g. e at the start alone, not averaged over the collisions: 0.63)."""
    out = tmp_path / "cool.h5"
    done = subprocess.run([sys.executable, "-m", "granmd", "run", str(ROOT / "configs/cooling.toml"),
                           "-q", "--set", f"output.path={out}"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    t = analyse_file(out).result["temperature"]
    assert t["haff_tau_theory"] is not None
    assert abs(t["haff_tau_over_theory"] - 1.0) < 0.10


@pytest.mark.parametrize("model", ["hooke", "hertz"])
def test_spring_softness_is_the_barker_henderson_integral(model):
    """∫₀^∞ exp(−U(δ)/T) dδ in closed form against quad of U = ½k_n δ² (hooke) or
    (2/5)k_n√R δ^{5/2} (hertz), over stiffnesses and temperatures."""
    from scipy.integrate import quad

    reff = 0.3
    for kn, t in ((2000.0, 10.0), (12350.0, 0.5), (1e5, 3.0)):
        if model == "hooke":
            def u(x):
                return 0.5 * kn * x * x
        else:
            def u(x):
                return 0.4 * kn * math.sqrt(reff) * x**2.5
        want = quad(lambda x: math.exp(-u(x) / t), 0.0, math.inf, epsabs=1e-14, epsrel=1e-12)[0]
        assert K.spring_softness(model, kn, reff, t) == pytest.approx(want, rel=1e-9)


def test_spring_contacts_shift_every_pair_by_their_softness():
    """hooke: d_ab(T) = (d_a + d_b)/2 − √(πT/2k_n) for every pair (additive); hertz: the shift
    of each pair's own R_ab."""
    d = np.where(np.arange(200) % 2 == 0, RC, 1.4 * RC)
    for model in ("hooke", "hertz"):
        pred = K.HaffPrediction(constant(0.9), contact=(model, 5000.0)).compute(
            d, (d / RC) ** 2, 3000.0, 2.0, RC)
        got = pred.pair_diameters(2.0)
        for a, da in enumerate((RC, 1.4 * RC)):
            for b, db in enumerate((RC, 1.4 * RC)):
                reff = da * db / (2 * (da + db))
                want = 0.5 * (da + db) - K.spring_softness(model, 5000.0, reff, 2.0)
                assert got[a, b] == pytest.approx(want, rel=1e-14)


def test_hooke_restitution_inverts_the_coeff_restitution_dashpot():
    """e of a linear spring with γ_n = β(e)√(μ k_n) (LAMMPS coeff_restitution) is e again, for
    any reduced mass; overdamped: 0."""
    from granmd.contact_numbers import hooke_damping_factor

    for e in (0.3, 0.7, 0.9, 0.99):
        for mu in (0.5, 0.662, 0.98):
            gamma = hooke_damping_factor(e) * math.sqrt(mu * 2000.0)
            assert K.hooke_restitution(gamma, mu, 2000.0) == pytest.approx(e, rel=1e-12)
    assert K.hooke_restitution(2.0 * math.sqrt(0.5 * 2000.0), 0.5, 2000.0) == 0.0


@pytest.mark.slow
def test_hooke_cooling_gas_is_compared_with_the_theory_of_its_own_law(tmp_path):
    """configs/hooke-cooling.toml, 4000 steps (2τ): the analysis reads the law from
    /granmd/contact and uses e = 0.9 and the hooke spring's distances — its τ at T0 is the one a
    HaffPrediction of that law gives to 1e-12 — and the fitted τ is within 20 % of the theory's.
    Why 20 %: the full 20τ runs give 1.08–1.13 over three seeds (docs/contact_models.md), the
    same gap as the WCA mixture's at φ = 0.3 (Enskog's assumptions, not e); a theory that read
    the WCA branch (no restitution record: γ = dynamics.damping = 100, overdamped) would be off
    by orders of magnitude."""
    from granmd.io import layout
    from granmd.io.reader import RunFile

    out = tmp_path / "hooke.h5"
    done = subprocess.run([sys.executable, "-m", "granmd", "run",
                           str(ROOT / "configs/hooke-cooling.toml"), "-q", "--set",
                           f"output.path={out}", "--set", "run.steps=4000"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    t = analyse_file(out).result["temperature"]
    assert "hooke contacts: e = 0.9" in t["theory"]
    with RunFile(out) as f:
        kn = float(f.group_attrs(layout.CONTACT)["kn"])
        t0 = float(f.observable("temperature").value[0])
        want = K.HaffPrediction(constant(0.9), contact=("hooke", kn)).compute(
            f.diameters(), f.masses(), f.box[0] * f.box[1], t0, f.diameter).tau
    assert t["haff_tau_start_theory"] == pytest.approx(want, rel=1e-12)
    assert abs(t["haff_tau_over_theory"] - 1.0) < 0.2
