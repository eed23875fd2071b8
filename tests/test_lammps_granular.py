"""LAMMPS ``pair_style granular`` contact models, LAMMPS alone: its forces against the 2D
equations of scripts/contact_laws.py, the head-on restitution of hooke + coeff_restitution and
hertz + tsuji for every pair of sizes and speeds, the rolling-history transfer at rebuilds, and
the packing that starts the granmd cross-check (tests/test_lammps_contacts.py).

Skips when the ``lammps`` module cannot be imported (``pip install '.[clients]'``).
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import contact_crosscheck as cc  # noqa: E402
import contact_laws as laws  # noqa: E402
import contact_scene  # noqa: E402
import lammps_granular as lg  # noqa: E402
import lammps_reference as ref  # noqa: E402

needs_lammps = pytest.mark.skipif(not ref.lammps_available(),
                                  reason="lammps not importable: pip install '.[clients]' "
                                         "(lammps[mpi], with its MPI library)")

D0 = ref.TWO_SIXTH
#: An isolated pair of unequal disks (d 1 : 1.4, m ∝ d²), overlap 0.02, oblique relative
#: velocity, both spinning; models that exercise every branch of contact_laws.pair_force.
PAIR = dict(diameters=[D0, 1.4 * D0], masses=[1.0, 1.96])
PAIR_MODELS = {
    "hooke_velocity": dict(normal="hooke", kn=1000.0, damping=5.0),
    "hooke_restitution": dict(normal="hooke", kn=1000.0, restitution=0.9),
    "linear_history": dict(normal="hooke", kn=1000.0, restitution=0.9,
                           tangential=("linear_history", 300.0, 0.5, 0.5)),
    "linear_history_sliding": dict(normal="hooke", kn=1000.0, restitution=0.9,
                                   tangential=("linear_history", 300.0, 0.5, 0.05)),
    "rolling_limit_damping": dict(normal="hooke", kn=1000.0, restitution=0.9, limit_damping=True,
                                  tangential=("linear_history", 300.0, 0.5, 0.5),
                                  rolling=("sds", 100.0, 2.0, 0.1)),
    "rolling_sliding": dict(normal="hooke", kn=1000.0, restitution=0.9,
                            tangential=("linear_history", 300.0, 0.5, 0.5),
                            rolling=("sds", 100.0, 2.0, 0.01)),
    "hertz_tsuji": dict(normal="hertz", kn=5000.0, restitution=0.9),
    "mindlin": dict(normal="hertz", kn=5000.0, restitution=0.9,
                    tangential=("mindlin", 3000.0, 0.5, 0.5)),
    "mindlin_sliding_rolling": dict(normal="hertz", kn=5000.0, restitution=0.9,
                                    tangential=("mindlin", 3000.0, 0.5, 0.05),
                                    rolling=("sds", 100.0, 2.0, 0.01)),
}


def _pair_start():
    r = 0.5 * (1.0 + 1.4) * D0 - 0.02
    x = np.array([[10.0 + 0.8 * r, 10.0 + 0.6 * r], [10.0, 10.0]])
    return x, np.array([[-0.3, 0.7], [0.2, -0.1]]), np.array([1.3, -0.4])


def _by_hand(model, steps, setup_update=False, **alternative):
    x, v, w = _pair_start()
    radii = [0.5 * d for d in PAIR["diameters"]]
    return laws.two_grains(x, v, w, radii, PAIR["masses"], dict(model, dt=1e-3, **alternative),
                           steps, setup_update=setup_update)


@needs_lammps
@pytest.mark.parametrize("name", list(PAIR_MODELS))
def test_lammps_contact_follows_the_equations(name):
    """Forces and torques of the start (a setup evaluation) and after 1, 5 and 40 steps, and x,
    v, ω, equal scripts/contact_laws.py's equations to 1e-12 relative (measured ≤ 3e-14: the
    round-off of a few dozen flops); each alternative reading of LAMMPS (history updated at the
    setup, the Coulomb bound from |F_ne| alone, the half-step normal) is off by ≥ 5e-5 in v or
    ω after 40 steps, so the equations are the only ones that fit."""
    model = PAIR_MODELS[name]
    x, v, w = _pair_start()
    for steps in (0, 1, 5, 40):
        got = lg.run_lammps_contact(x, v, w, (20.0, 20.0), **PAIR, steps=steps, dt=1e-3,
                                    skin=0.3, **model)
        want = _by_hand(model, steps)
        for key, k in (("positions", 0), ("velocities", 1), ("omega", 2), ("forces", 3),
                       ("torques", 4)):
            scale = max(np.abs(want[k]).max(), np.abs(_by_hand(model, 0)[k]).max())
            assert np.abs(got[key] - want[k]).max() <= 1e-12 * scale, (steps, key)
    alternatives = [{"normal_at": "half"}]
    if "tangential" in model or "rolling" in model:
        alternatives += [{"setup_update": True}, {"fncrit": "elastic"}]
    for alt in alternatives:
        other = _by_hand(model, 40, **alt)
        assert max(np.abs(got["velocities"] - other[1]).max(),
                   np.abs(got["omega"] - other[2]).max()) > 5e-5, alt


@needs_lammps
@pytest.mark.parametrize("name", list(cc.CASES))
def test_lammps_contact_packing_follows_the_equations(name):
    """The cross-check's packing (1024 grains, 1298 contacts) and model: forces and torques of the
    start and after 1 and 3 steps, and x, v, ω, equal contact_laws.many_grains to 1e-12 relative
    (measured ≤ 1.3e-13: each grain's sum of contacts in another order). The start's contacts are
    fresh (ξ = 0): where the dashpot alone exceeds the Coulomb (or rolling) bound LAMMPS gives no
    force — 592 of them in the frictional hooke case, 347 with mindlin; capping those at ±bound
    instead moves the torques by 3.3–4.3, a tenth of the largest force (measured)."""
    x, v, w, box, size, mass = contact_scene.contact_packing_scene(seed=1)
    model = dict(cc.CASES[name][0], dt=1e-3)
    for steps in (0, 1, 3):
        got = lg.run_lammps_contact(x, v, w, box, size * D0, mass, steps=steps, dt=1e-3,
                                    skin=0.3, **cc.CASES[name][0])
        want = laws.many_grains(x, v, w, box, size * D0 / 2, mass, model, steps)
        for key, k in (("positions", 0), ("velocities", 1), ("omega", 2), ("forces", 3),
                       ("torques", 4)):
            scale = max(np.abs(want[k]).max(), np.abs(v).max() if k == 1 else 1.0)
            assert np.abs(got[key] - want[k]).max() <= 1e-12 * scale, (steps, key)
    if "tangential" in model:
        other = laws.many_grains(x, v, w, box, size * D0 / 2, mass, dict(model, zero_rule=False),
                                 0)
        start = laws.many_grains(x, v, w, box, size * D0 / 2, mass, model, 0)
        assert np.abs(other[4] - start[4]).max() > 1e-3 * np.abs(start[3]).max()


@needs_lammps
@pytest.mark.parametrize("name", ["linear_history", "mindlin_sliding_rolling"])
def test_lammps_run_starts_with_a_setup_evaluation(name):
    """30 steps as two runs of 15: the second run's setup evaluates the forces again at the
    full-step v(15), ω(15) without updating the histories (the caps applied), and the next half
    kick uses them — the equations with that evaluation match to 1e-12 (measured ≤ 7e-16),
    while the single run differs by 2e-6 … 7e-6 in v (the dashpots see v(15), not v(14½))."""
    model = PAIR_MODELS[name]
    x, v, w = _pair_start()
    split = lg.run_lammps_contact(x, v, w, (20.0, 20.0), **PAIR, steps=30, dt=1e-3, skin=0.3,
                                  runs=[15, 15], **model)
    radii = [0.5 * d for d in PAIR["diameters"]]
    want = laws.two_grains(x, v, w, radii, PAIR["masses"], dict(model, dt=1e-3), 30,
                           runs=[15, 15])
    one = laws.two_grains(x, v, w, radii, PAIR["masses"], dict(model, dt=1e-3), 30)
    assert np.abs(split["velocities"] - want[1]).max() < 1e-12
    assert np.abs(split["omega"] - want[2]).max() < 1e-12
    assert np.abs(split["velocities"] - one[1]).max() > 1e-6


def _head_on_es(normal, restitution, sizes, speed, phases=16, limit_damping=False):
    kn = 2000.0 if normal == "hooke" else 10000.0
    d, m = [s * D0 for s in sizes], [s * s for s in sizes]
    return np.array([lg.head_on(normal, kn, restitution, d, m, speed, 1e-3,
                                phase=(k + 0.5) / phases, limit_damping=limit_damping)["e"]
                     for k in range(phases)])


HEAD_ON_SIZES = [(1.0, 1.0), (1.0, 1.4), (1.4, 1.4)]
HEAD_ON_SPEED = 2.0 * np.sqrt(2.0)  # approach speed of two grains of KE 1 (the packing's)


@needs_lammps
@pytest.mark.parametrize("sizes", HEAD_ON_SIZES)
def test_lammps_hooke_restitution_holds_for_every_pair_and_speed(sizes):
    """hooke + coeff_restitution (k_n = 2000, e = 0.9, 50–70 steps a collision): averaged over 16
    contact phases e is 0.9 within 2e-3 at 0.25, 1 and 4× the approach speed (measured
    |ē − 0.9| ≤ 4e-5, the same at every speed: the law is linear). One phase alone errs by up to
    the dashpot's jump at the end of the contact, γ_n v dt/m_eff = 2ζω₀dt (4.2e-3 for two small
    grains; measured ≤ 3e-3)."""
    meff = sizes[0] ** 2 * sizes[1] ** 2 / (sizes[0] ** 2 + sizes[1] ** 2)
    zeta = -np.log(0.9) / np.sqrt(np.pi ** 2 + np.log(0.9) ** 2)
    bound = 2 * zeta * np.sqrt(2000.0 / meff) * 1e-3
    for f in (0.25, 1.0, 4.0):
        es = _head_on_es("hooke", 0.9, sizes, f * HEAD_ON_SPEED)
        assert abs(es.mean() - 0.9) < 2e-3 and np.abs(es - 0.9).max() < bound, (f, es)


@needs_lammps
@pytest.mark.parametrize("normal", ["hooke", "hertz"])
def test_lammps_limit_damping_raises_the_restitution(normal):
    """With limit_damping the dashpot that would pull at the end of the contact is cut, so less
    is dissipated than coeff_restitution's and tsuji's e assume: two small grains at the approach
    speed separate with ē − 0.9 = +2.0e-3 (hooke) and +2.1e-3 (hertz, e′ of the √2 law) measured,
    50× the phase-averaged error without it (≤ 4e-5 and 1.4e-4); +1.8e-2 at e = 0.7."""
    e = 0.9 if normal == "hooke" else lg.lammps_tsuji_restitution(0.9)
    es = _head_on_es(normal, e, (1.0, 1.0), HEAD_ON_SPEED, limit_damping=True)
    assert 1.5e-3 < es.mean() - 0.9 < 2.5e-3


@needs_lammps
@pytest.mark.parametrize("sizes", HEAD_ON_SIZES)
def test_lammps_hertz_tsuji_restitution(sizes):
    """hertz + tsuji (k_n = 10 000, 44–100 steps a collision): with the √2 of the later sources
    (this build's e′ = lammps_tsuji_restitution(0.9) = 0.8624) e is 0.9 within 2e-3 averaged over
    16 phases at 0.25, 1 and 4× the approach speed (measured ≤ 1.4e-4; each phase within 1e-3);
    given e = 0.9 itself, this build's prefactor α(e)√(m_eff F_ne/δ) lacks that √2 and the pair
    separates with e = 0.928 (+0.0284 measured at every size and speed)."""
    for f in (0.25, 1.0, 4.0):
        es = _head_on_es("hertz", lg.lammps_tsuji_restitution(0.9), sizes, f * HEAD_ON_SPEED)
        assert abs(es.mean() - 0.9) < 2e-3 and np.abs(es - 0.9).max() < 2e-3, (f, es)
    es = _head_on_es("hertz", 0.9, sizes, HEAD_ON_SPEED, phases=4)
    assert 0.026 < es.mean() - 0.9 < 0.031


@pytest.mark.slow
@needs_lammps
def test_lammps_negates_the_rolling_history_when_a_rebuild_swaps_the_pair():
    """Two touching disks translating together at (7, 5), spinning at 3 and −2, along n̂ at 150°:
    with the list rebuilt every step the pair changes hands in LAMMPS's half list; the tangential
    history survives (LAMMPS = the equations to 1e-12), the rolling one is negated (ω off by O(1)
    after 300 steps; it agrees to 1e-12 without rebuilds). Why the contact cross-check runs
    LAMMPS without rebuilds."""
    d, delta = D0, 1e-3
    n = np.array([np.cos(np.radians(150)), np.sin(np.radians(150))])
    x = np.array([[5.0, 5.0] + (d - delta) * n, [5.0, 5.0]])
    v, w = np.array([[7.0, 5.0], [7.0, 5.0]]), np.array([3.0, -2.0])
    tangential = dict(normal="hooke", kn=1.0, damping=0.0,
                      tangential=("linear_history", 50.0, 0.0, 1.0))
    rolling = dict(normal="hooke", kn=1.0, damping=0.0, rolling=("sds", 50.0, 0.0, 1e6))
    for model, skin, off in ((tangential, 0.3, False), (rolling, 6.0, False),
                             (rolling, 0.3, True)):
        # skin 6: no rebuild (the pair moves 2.6 < skin/2); skin 0.3: a rebuild every step
        got = lg.run_lammps_contact(x, v, w, (40.0, 40.0), [d, d], [1.0, 1.0], steps=300,
                                    dt=1e-3, skin=skin, neigh_check=skin > 1.0, **model)
        assert (got["neighbor_builds"] == 0) == (skin > 1.0)
        want = laws.two_grains(x, v, w, [d / 2] * 2, [1.0, 1.0], dict(model, dt=1e-3), 300)
        err = np.abs(got["omega"] - want[2]).max()
        assert (err > 0.5) if off else (err < 1e-12), (model, skin, err)


@pytest.mark.slow
@needs_lammps
def test_contact_packing_scene():
    """N = 1024, 512 grains of d = 2^(1/6) and 512 of 1.4 d (m = size²), area fraction 0.8 exactly,
    compressed: pairs overlap by up to 1–3 % of the smaller diameter (2.7 % measured at seed 1,
    2.5 contacts a grain); Σ½m|v|²/N = 1 and Σω²/N = 1 to a few ulp, Σm·v = 0 to round-off;
    deterministic in the seed (0.9–1.5 s measured, one core)."""
    x, v, w, box, size, mass = contact_scene.contact_packing_scene(seed=1)
    n = len(x)
    assert n == 1024 and np.count_nonzero(size == 1.0) == 512
    assert np.count_nonzero(size == 1.4) == 512 and np.array_equal(mass, size * size)
    assert np.all((x >= 0.0) & (x < np.array(box)))
    phi = np.sum(np.pi * (size * D0) ** 2 / 4) / (box[0] * box[1])
    assert phi == pytest.approx(0.8, rel=1e-12)
    ov = contact_scene.overlaps(x, box, size * D0)
    assert 0.01 < ov.max() < 0.03 and len(ov) > n  # > 2 contacts a grain
    assert 0.5 * np.sum(mass[:, None] * v * v) / n == pytest.approx(1.0, rel=1e-12)
    assert np.mean(w * w) == pytest.approx(1.0, rel=1e-12)
    assert np.all(np.abs((mass[:, None] * v).sum(axis=0)) < 1e-12 * n * 2.0 * 3.0)
    again = contact_scene.contact_packing_scene(seed=1)
    other = contact_scene.contact_packing_scene(seed=2)
    assert all(np.array_equal(a, b) for a, b in zip((x, v, w, box, size, mass), again))
    assert not np.array_equal(x, other[0])


@pytest.mark.slow
@needs_lammps
@pytest.mark.parametrize("name", list(cc.CASES))
def test_contact_crosscheck_tolerance_against_lammps_itself(name):
    """The criterion of tests/test_lammps_contacts.py on LAMMPS against itself: another skin
    (3.5, no rebuild either) changes only the summation order and passes (measured after 1000
    steps: ≤ 9e-11 in x, 2e-9 in v, 6e-9 in ω); the same run with e changed by 1e-6 (relative)
    fails it (measured: 2e-5 … 1e-3 in x, 2e-4 … 4e-2 in v)."""
    start = contact_scene.contact_packing_scene(seed=1)

    def lammps(skin, scale=1.0):
        def runner(start, _overrides, steps, dt):
            x, v, w, box, size, mass = start
            model = dict(cc.CASES[name][0], restitution=cc.CASES[name][0]["restitution"] * scale)
            r = lg.run_lammps_contact(x, v, w, box, size * D0, mass, steps=steps, dt=dt,
                                      skin=skin, **model)
            assert r["neighbor_builds"] == 0
            return {"positions": r["positions"], "velocities": r["velocities"],
                    "omega": r["omega"]}
        return runner

    same = cc.crosscheck_contacts(lammps(3.5), name)
    assert all(same[k] <= tol for k, tol in cc.TOLERANCE.items()), same
    off = cc.crosscheck_contacts(lammps(cc.LAMMPS_SKIN, 1.0 + 1e-6), name)
    assert off["dx"] > 1e-5 and off["dv"] > 1e-4, off

