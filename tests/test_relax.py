"""Starting from a file by the resolution criterion, and ``initial.relax`` (FIRE).

The 3-grain pile: three grains at mutual distance 0.5σ (U_sf ≈ 1.6·10⁴ ε a pair). At 0.5σ,
U″ = 4(156·2¹⁴ − 42·2⁸) ≈ 1.02·10⁷ ε/σ², ω = √(2U″) ≈ 4512/τ: ω·dt = 4.51 at dt = 0.001, far
above guards.collision_resolution = 0.7, and dt ≤ 0.7/4512 = 1.55·10⁻⁴ resolves it.
"""

import math
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest
from scipy.optimize import brentq

from conftest import run_scene, scene
from granmd import relax as relax_module
from granmd.effects.lj import shifted_force_energy, shifted_force_force
from granmd.errors import InputFileError
from granmd.io import layout
from granmd.scene import closest_pair
from granmd.simulation import Simulation

RC = 2.0 ** (1.0 / 6.0)
DEFAULT = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "configs",
                       "default.toml")


def granmd_run(out, *sets):
    """``granmd run configs/default.toml --set … -o out``."""
    cmd = [sys.executable, "-m", "granmd", "run", DEFAULT, "-o", str(out)]
    for item in sets:
        cmd += ["--set", item]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def write_start(path, x, v=None, box=None):
    """A one-frame H5MD file holding positions ``x`` (and velocities ``v``, default 0)."""
    x = np.asarray(x, float)
    v = np.zeros_like(x) if v is None else np.asarray(v, float)
    with h5py.File(path, "w") as f:
        f[layout.POSITION + "/value"] = x[None]
        f[layout.VELOCITY + "/value"] = v[None]
        if box is not None:
            f[layout.BOX + "/edges"] = np.asarray(box, float)
    return path


def pile(centre=(10.0, 10.0), side=0.5):
    """Three grains on an equilateral triangle of the given side."""
    r = side / math.sqrt(3.0)
    angles = math.pi / 2 + 2 * math.pi / 3 * np.arange(3)
    return np.asarray(centre) + r * np.stack([np.cos(angles), np.sin(angles)], axis=1)


def pairwise(x):
    return [float(np.hypot(*(x[a] - x[b]))) for a, b in ((0, 1), (0, 2), (1, 2))]


@pytest.fixture
def pile_file(tmp_path):
    return write_start(tmp_path / "pile.h5", pile())


def test_refusal_names_the_dt_that_can(pile_file):
    """Refused by ω·dt at the closest pair, naming dt ≤ 0.00015 (module text): that dt starts,
    the next one up, 0.00016 (ω·dt = 0.722 > 0.7), is refused."""
    with pytest.raises(InputFileError) as err:
        Simulation(scene("system.n_particles=3", f"initial.file='{pile_file}'"))
    msg = str(err.value)
    assert "closest pair (grains 0 and 1) 0.5σ apart: ω·dt = 4.51 at dt = 0.001" in msg
    assert msg.endswith("exceeds guards.collision_resolution = 0.7; use dynamics.dt ≤ 0.00015, "
                        "or initial.relax = true")
    sim = Simulation(scene("system.n_particles=3", f"initial.file='{pile_file}'",
                           "dynamics.dt=0.00015"))
    sim.start()
    with pytest.raises(InputFileError, match="ω·dt = 0.722"):
        Simulation(scene("system.n_particles=3", f"initial.file='{pile_file}'",
                         "dynamics.dt=0.00016"))


def test_refusal_is_one_line_exit_2_and_no_file(pile_file, tmp_path):
    out = tmp_path / "o.h5"
    r = granmd_run(out, "system.n_particles=3", f"initial.file='{pile_file}'", "run.steps=10")
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "use dynamics.dt ≤ 0.00015, or initial.relax = true" \
        in r.stderr
    assert list(tmp_path.iterdir()) == [pile_file]  # neither o.h5 nor o.h5.new


@pytest.mark.slow
def test_hot_dense_frame_of_a_run_restarts(tmp_path):
    """A run at number density 0.7 and initial_ke = 10 (γ = 0: it stays hot) leaves pairs
    closer than the former fixed limit of 0.8σ in its last frame; started from that frame, the
    same scene runs (its pairs turned where the resolution check allowed). N = 4096: the closest
    pair of such a frame is ≈ 0.78σ from N = 1024 on (65 536: 0.777σ)."""
    n = 4096
    side = math.sqrt(n / 0.7)
    common = (f"system.n_particles={n}", f"system.lx={side}", f"system.ly={side}",
              "system.initial_ke=10", "dynamics.damping=0", "output.steps_per_display=1000",
              "output.observables_every=100")
    hot = tmp_path / "hot.h5"
    assert run_scene(scene(*common, "run.steps=2000", path=hot)).status == "complete"
    with h5py.File(hot, "r") as f:
        x = f[layout.POSITION + "/value"][-1]
    d = closest_pair(x, side, side, True)[0]
    assert d < 0.8  # the frame the former rule refused
    again = run_scene(scene(*common, "run.steps=500", f"initial.file='{hot}'",
                            path=tmp_path / "again.h5"))
    assert again.status == "complete" and again.summary["steps"] == 500
    # elastic, resolved: the energy is kept to the integrator's accuracy (5·10⁻⁶ of the total
    # is what one resolved collision leaves, granmd/resolution.py; 10⁻⁴ over 500 steps)
    with h5py.File(tmp_path / "again.h5", "r") as f:
        e = f[layout.observable("total_energy") + "/value"][()]
    assert abs(e[-1] - e[0]) < 1e-4 * abs(e[0])


@pytest.mark.slow
def test_fire_separates_the_pile(pile_file):
    """FIRE leaves the WCA pile with every pair where U_sf < 10⁻⁸ ε: a residual force below
    FORCE_TOLERANCE = 10⁻³ ε/σ at a contact of stiffness U″(r_c) ≈ 57 ε/σ² leaves at most
    F²/2U″ ≈ 9·10⁻⁹ ε (granmd/relax.py); the pair energy falls from 3·U_sf(0.5σ)."""
    sim = Simulation(scene("system.n_particles=3", f"initial.file='{pile_file}'",
                           "initial.relax=true"))
    r = sim.initial.relaxation
    u_small = 1e-8
    r_small = brentq(lambda s: float(shifted_force_energy(s, RC)) - u_small, 0.9, RC * (1 - 1e-12))
    assert min(pairwise(sim.x)) >= r_small
    assert r.initial_energy == pytest.approx(3 * float(shifted_force_energy(0.5, RC)), rel=1e-12)
    assert r.energy < u_small and r.max_force < relax_module.FORCE_TOLERANCE
    assert 0 < r.iterations < relax_module.MAX_ITERATIONS
    np.testing.assert_allclose(sim.x.mean(axis=0), [10.0, 10.0], rtol=0, atol=1e-12)  # pair
    # forces only: no gravity or drift moves the centre (rounding of 10σ positions: 1e-15·10)
    np.testing.assert_array_equal(sim.v, 0.0)  # the velocities read, not FIRE's
    sim.start()  # and the relaxed start passes the resolution checks


@pytest.mark.slow
def test_fire_finds_the_attractive_minimum(tmp_path):
    """With attraction (cutoff_factor 2.5) the pile relaxes to an equilateral triangle of side
    r_m, F_sf(r_m) = 0. The residual force on a grain, F < 10⁻³ ε/σ, is the sum of its two
    bonds at 60° (√3·kδ for a uniform stretch δ, k = U″(r_m) ≈ 57 ε/σ²), so |r − r_m| < 10⁻⁵σ;
    10⁻⁴σ allows any mix of stretches."""
    x = pile()
    p = write_start(tmp_path / "pile.h5", x)
    sim = Simulation(scene("system.n_particles=3", "system.cutoff_factor=2.5",
                           f"initial.file='{p}'", "initial.relax=true"))
    rc = 2.5 * RC
    r_m = brentq(lambda s: float(shifted_force_force(s, rc)), 1.0, 1.3)
    np.testing.assert_allclose(pairwise(sim.x), r_m, rtol=0, atol=1e-4)
    r = sim.initial.relaxation
    assert r.energy == pytest.approx(3 * float(shifted_force_energy(r_m, rc)), rel=1e-6)
    assert r.energy < 0 < r.initial_energy


@pytest.mark.slow
def test_fire_keeps_grains_inside_the_silo(tmp_path):
    """Piles pressed into a corner and onto the aperture: the pair forces push the outer grains
    out of the box; FIRE's walls keep every centre inside [0, Lx] × [0, Ly] (the aperture is
    closed while relaxing) and the piles still separate (energy < 10⁻⁸ ε, as above). Neither
    damping nor gravity enters: other γ and g give the same positions bit for bit."""
    lx = ly = 20.0
    corner = pile(centre=(0.1, 0.1))
    floor = pile(centre=(10.0, 0.1))
    x = np.clip(np.vstack([corner, floor]), 0.0, None)
    p = write_start(tmp_path / "silo.h5", x, box=[lx, ly])
    common = ("system.n_particles=6", "silo.enabled=true", f"initial.file='{p}'",
              "initial.relax=true")
    sim = Simulation(scene(*common))
    y = sim.x
    assert (y >= 0).all() and (y[:, 0] <= lx).all() and (y[:, 1] <= ly).all()
    assert sim.initial.relaxation.energy < 1e-8
    assert min(pairwise(y[:3]) + pairwise(y[3:])) >= 1.12  # U_sf(1.12σ) ≈ 3·10⁻⁵ ε > 10⁻⁸ ε
    other = Simulation(scene(*common, "dynamics.damping=3", "silo.gravity=7"))
    np.testing.assert_array_equal(other.x, y)


@pytest.mark.slow
def test_relax_record_in_the_file_and_the_summary(pile_file, tmp_path):
    out = tmp_path / "o.h5"
    r = granmd_run(out, "system.n_particles=3", f"initial.file='{pile_file}'",
                   "initial.relax=true", "run.steps=100")
    assert r.returncode == 0, r.stderr
    assert "relaxed     FIRE, " in r.stdout and "velocities as initially drawn or read" in r.stdout
    with h5py.File(out, "r") as f:
        rec = dict(f[layout.RELAX].attrs)
        s = f[layout.SUMMARY].attrs
        assert rec["method"] == "FIRE" and rec["iterations"] > 0
        assert rec["max_force"] < rec["force_tolerance"] == relax_module.FORCE_TOLERANCE
        assert rec["energy"] < 1e-8 < rec["initial_energy"]
        assert s["relax_iterations"] == rec["iterations"] and s["relax_energy"] == rec["energy"]
        assert s["status"] == "complete"


def test_no_relax_group_without_relax(tmp_path):
    sc = scene("run.steps=10", path=tmp_path / "o.h5")
    run_scene(sc)
    with h5py.File(tmp_path / "o.h5", "r") as f:
        assert layout.RELAX not in f and "relax_iterations" not in f[layout.SUMMARY].attrs


@pytest.mark.slow
def test_unconverged_or_coincident_starts_are_refused(pile_file, tmp_path, monkeypatch):
    sc = scene("system.n_particles=3", f"initial.file='{pile_file}'", "initial.relax=true")
    monkeypatch.setattr(relax_module, "MAX_ITERATIONS", 1)
    with pytest.raises(InputFileError, match="FIRE did not converge in 1 iterations"):
        Simulation(sc)
    monkeypatch.undo()
    same = write_start(tmp_path / "same.h5", [[5.0, 5.0], [5.0, 5.0], [9.0, 9.0]])
    with pytest.raises(InputFileError, match="grains 0 and 1 sit at the same position"):
        Simulation(scene("system.n_particles=3", f"initial.file='{same}'", "initial.relax=true"))
