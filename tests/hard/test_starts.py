"""Hard starts: a random start beyond random insertion (area fraction 0.8) and an initial.file
with overlapping grains."""

import pytest

from granmd.effects.lj import shifted_force_energy

from . import cases


@pytest.fixture(scope="module")
def dense():
    return cases.dense_start(steps=10_000)


def test_area_fraction_0_8_starts_on_the_lattice(dense):
    d = dense.data
    assert d["area_fraction"] >= 0.8
    assert d["placement"] == "lattice"
    assert "beyond random insertion" in d["note"]
    assert d["start_min"] >= d["cutoff"]  # no pair inside r_c at step 0


def test_area_fraction_0_8_runs_10_4_steps_stably(dense):
    """10⁴ steps, default γ = 100 (overdamped contacts): no fault, nothing non-finite; the
    budget E + W_damping constant to 1e-3 of E (measured 2e-5) and E never above its start by
    more than that (damping only removes energy; what rises is Verlet's excursion in collisions,
    ≈ ½(ω·dt)² ≈ 1 % of a colliding pair's ≈ 20 ε, 6e-5 of E per pair); no pair ever closer than
    0.8σ: reaching it takes U_sf = 44 ε in one pair, 4.4 times the mean kinetic energy per grain,
    against overdamped contacts."""
    d = dense.data
    assert d["status"] == 0 and d["steps"] == 10_000 and d["finite"]
    assert d["e_max"] <= d["e0"] * (1 + 1e-3)
    assert dense.energy_error < 1e-3
    assert shifted_force_energy(0.8, d["cutoff"]) > 4 * 10.0
    assert d["closest"] > 0.8
    assert d["missed"] == 0


def test_overlapping_initial_file_is_refused_by_the_cli(workdir):
    """Grains 0 and 1 at 0.5σ (U_sf ≈ 16 000 ε, ω·dt = 4.51 at dt = 0.001): one line naming the
    file, the grains, their distance, ω·dt and the dt that resolves it; exit 2; no output file."""
    out = cases.overlapping_file(workdir, 0.5)
    d = out.data
    assert d["exit_code"] == 2
    assert len(d["stderr_lines"]) == 1
    line = d["stderr_lines"][0]
    assert line.startswith("granmd: error: initial.file")
    assert "closest pair (grains 0 and 1) 0.5σ apart: ω·dt = 4.51" in line
    assert line.endswith("use dynamics.dt ≤ 0.00015, or initial.relax = true")
    assert "Traceback" not in line
    assert not d["output_exists"]


@pytest.mark.slow
def test_start_just_outside_the_limit_runs_accurately(workdir):
    """Grains 0 and 1 at 0.85σ (U_sf = 18.5 ε, at rest, γ = 0; ω·dt = 0.10 ≤ 0.7) are accepted
    and fly apart: file
    complete and finite; energy excursion below 5e-3 of E: at 0.85σ ω·dt = 0.10 and Verlet's
    excursion is ≈ ½(ω·dt)² of the pair's energy, which here is all of E (measured 8e-4)."""
    out = cases.overlapping_file(workdir, 0.85)
    d = out.data
    assert d["exit_code"] == 0 and d["status"] == "complete"
    assert d["non_finite"] == [] and d["checked"] > 10
    assert out.energy_error < 5e-3
    assert d["vmax"] > 1.0  # the pair did fly apart: ½v² per grain ≈ 9 ε → |v| ≈ 4.3


def test_large_initial_file_with_coincident_grains_is_refused(workdir):
    """The closest-pair check (a k-d tree) covers every N: refused, exit 2, nothing written."""
    d = cases.coincident_large(workdir).data
    assert d["exit_code"] == 2
    assert len(d["stderr_lines"]) == 1
    assert "(grains 0 and 1) 1e-25σ apart: no step resolves it" in d["stderr_lines"][0]
    assert "non_finite" not in d  # no output file was written
