"""The chute and vibrated-bed analyses (granmd/analysis/chute.py, vibrated_bed.py): Bagnold's fit
recovers a known profile; a small chute's budget closes once the crossings of x = L_x are booked;
a vibrated bed leaves the floor above Γ = 1 only; files of other scenes are refused in one line."""

from __future__ import annotations

import copy
import math
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from granmd.analysis.chute import ChuteFlow

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))


def test_bagnold_fit_recovers_a_known_profile():
    """u(z) = u_s + A(h^{3/2} − (h − z)^{3/2}) with u_s = 1, A = 0.07, h = 30, sampled every 0.3σ
    with noise of 0.05σ/τ (errors given as such) on a bed of φ = 0.78 up to z = 31: h, A and u_s
    are recovered within 4 of their errors, R² > 0.999, and I = 1.5A⟨d⟩/√(φ g cos θ)."""
    rng = np.random.default_rng(3)
    flow = ChuteFlow()
    flow.y_base, flow.d, flow.g, flow.theta = 1.0, 1.3, 1.0, math.radians(22.0)
    flow.y = 1.0 + np.arange(0.15, 40.0, 0.3)
    z = flow.y - 1.0
    u = 1.0 + 0.07 * (30.0 ** 1.5 - np.clip(30.0 - z, 0.0, None) ** 1.5)
    flow.u = u + rng.normal(0.0, 0.05, z.size)
    flow.u_err = np.full(z.size, 0.05)
    flow.phi = np.where(z < 31.0, 0.78, 0.0)
    flow._bagnold()
    b = flow.bagnold
    for key, true in (("h", 30.0), ("A", 0.07), ("u_s", 1.0)):
        assert abs(b[key] - true) < 4.0 * b[f"{key}_err"], (key, b)
    assert b["r2"] > 0.999
    assert flow.inertial == pytest.approx(1.5 * b["A"] * 1.3 / math.sqrt(0.78 * math.cos(
        flow.theta)), rel=1e-12)
    assert flow.fit_range[0] >= 1.3 and flow.fit_range[1] < 31.0


def _small_chute(tmp_path, dt):
    """configs/chute.toml made small (120 grains, 12σ × 30σ, bumps 1.5σ apart), 20τ."""
    import wall_start

    from granmd import run_to_file
    from granmd.config import validate
    from granmd.io.reader import RunFile

    d = tomllib.loads((ROOT / "configs" / "chute.toml").read_text())
    d["system"].update(n_particles=120, lx=12.0, ly=30.0)
    d["walls"][0]["to"] = [12.0, 1.0]
    d["walls"][0]["rough_base"]["spacing"] = 1.5
    d["walls"][1].update({"from": [0.0, 29.0], "to": [12.0, 29.0]})
    start = tmp_path / "start.h5"
    if not start.exists():
        import tomli_w

        toml = tmp_path / "small.toml"
        toml.write_text(tomli_w.dumps({**d, "initial": {"file": str(start)}}))
        assert wall_start.main([str(toml), str(start), "--region", "0", "2.2", "12", "28",
                                "--speed", "3", "--depth", "20"]) == 0
    e = copy.deepcopy(d)
    e["initial"]["file"] = str(start)
    e["dynamics"]["dt"] = dt
    e["run"]["steps"] = int(round(20.0 / dt))
    out = tmp_path / f"chute-{dt}.h5"
    e["output"].update(path=str(out), steps_per_display=int(round(0.5 / dt)),
                       observables_every=int(round(0.1 / dt)))
    assert run_to_file(validate(e, "small chute"), force=True).exit_code == 0
    with RunFile(out) as run:
        return ChuteFlow().compute(run)


@pytest.mark.slow
def test_a_small_chutes_budget_closes_once_the_crossings_are_booked(tmp_path):
    """Over 20τ ~500 net crossings of x = L_x move the unbooked budget by the whole work of
    gravity (≈ 3600 ε); booked, the largest deviation is below 1e-3 of it at dt = 2e-3
    (measured 6.0e-4) and falls by more than 3 when dt halves (measured 4.3, then 3.5 at
    5e-4: velocity Verlet's second order)."""
    coarse, fine = (_small_chute(tmp_path, dt).budget for dt in (2e-3, 1e-3))
    for b in (coarse, fine):
        assert b["crossings"] > 100
        assert abs(b["drift_unbooked"]) > 0.9 * b["scale"]
    assert coarse["relative_deviation_booked"] < 1e-3
    assert coarse["relative_deviation_booked"] / fine["relative_deviation_booked"] > 3.0


@pytest.mark.slow
def test_a_vibrated_bed_leaves_the_floor_above_gamma_one_only(tmp_path):
    """scripts/vibrated_sweep.py at Γ = 0.5 and 3, 30 periods each: at Γ = 0.5 the bed is in
    the air in no frame; at Γ = 3 it is for more than a fifth of the time (measured 0.37 over
    100 periods) and its centre of mass is higher by more than 0.3σ (measured 0.64σ)."""
    import vibrated_sweep

    from granmd.analysis.vibrated_bed import VibratedBed
    from granmd.io.reader import RunFile

    assert vibrated_sweep.main([str(tmp_path), "--gammas", "0.5", "3", "--periods", "30",
                                "--settle", "30"]) == 0
    beds = {}
    for g in ("0.5", "3"):
        with RunFile(tmp_path / f"bed-G{g}.h5") as run:
            beds[g] = VibratedBed().compute(run)
    assert beds["0.5"].gamma == pytest.approx(0.5, rel=1e-5)
    assert beds["0.5"].airborne == 0.0
    assert beds["3"].airborne > 0.2
    assert beds["3"].height.mean > beds["0.5"].height.mean + 0.3
    assert beds["3"].periods == 20  # (30 periods, the first 10 left out)


@pytest.mark.parametrize("option, says", [("--chute", "not a chute (no walls.rough_base"),
                                          ("--vibrated-bed", "not a vibrated bed")])
def test_other_scenes_are_refused_in_one_line(tmp_path, option, says):
    from synthetic import write_run

    path = tmp_path / "gas.h5"
    write_run(path)
    r = subprocess.run([sys.executable, "-m", "granmd", "analyze", str(path), option],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and says in r.stderr
