"""kill -9 and ``granmd run --resume`` of a rotating drum, bit for bit: the walls' state (their
grid, rebuilt as the circle turns about an off-centre pivot), each grain's wall histories (the
tangential ξ and the rolling ψ of granmd/effects/wall_rolling.py), sorted with the grains at
every list build, all come back from the checkpoint, so the resumed file equals an uninterrupted
run's dataset by dataset (tests/test_resume.py's comparison)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))

from drum_start import lattice_in_circle, write_start  # noqa: E402

#: 150 grains of a 1 : 1.4 mixture, friction and rolling resistance, in a drum of radius 12
#: turning at Ω = 0.3 about a pivot 0.5σ off its centre (so the wall sweeps through the cells and
#: the grid is rebuilt), under gravity; 30 000 steps, a checkpoint every 1000, the grains sorted
#: at every list build.
SCENE = """\
[system]
n_particles = 150
lx = 28.0
ly = 28.0
initial_ke = 0.0
[grains]
dispersity = "bidisperse"
size_ratio = 1.4
[contact]
model = "hooke"
collision_time = 0.05
[dynamics]
restitution = 0.5
dt = 0.002
[friction]
enabled = true
mu = 0.5
rolling_mu = 0.1
rolling_kr = 500.0
[gravity]
g = 1.0
[neighbors]
sort_from = 1
[[walls]]
center = [14.0, 14.0]
radius = 12.0
friction = 0.5
angular_velocity = 0.3
pivot = [14.5, 14.0]
[initial]
file = "{start}"
[run]
steps = 30000
checkpoint_every = 1000
[output]
path = "out.h5"
steps_per_display = 1000
observables_every = 100
"""


@pytest.mark.slow
def test_kill9_then_resume_of_a_rotating_drum_is_bitwise(tmp_path):
    from granmd.io.reader import RunFile
    from test_resume import assert_identical, killed_and_resumed

    rc = 2 ** (1 / 6)
    x = lattice_in_circle(150, (14.0, 14.0), 12.0, 1.02 * 1.4 * rc, 0.525 * 1.4 * rc + 0.5)
    d = np.where(np.random.default_rng(3).permutation(150) < 75, rc, 1.4 * rc)
    start = tmp_path / "start.h5"
    write_start(str(start), x, d, (28.0, 28.0))
    resumed, reference = killed_and_resumed(tmp_path, SCENE.format(start=start), 12000)
    assert_identical(resumed, reference)
    with RunFile(reference) as run:  # the drum did carry the grains round: they move
        speeds = np.hypot(*run.frame(run.n_frames - 1)[3].T)
    assert np.median(speeds) > 0.1


@pytest.mark.parametrize("region", ["[]", "[0.0, 0.0, 28.0, 24.0]"])
def test_a_list_key_read_back_from_the_file_is_the_scenes(tmp_path, region):
    """``initial.region`` (a list) is stored in /parameters as an array; read back, it equals the
    scene's list (a resume compares them) and differs from another list."""
    import h5py

    from granmd.config import scene_from_toml_text
    from granmd.io import checkpoint
    from granmd.io.writer import _set_attrs

    text = SCENE.format(start="").replace('file = ""', f"region = {region}")
    scene = scene_from_toml_text(text, "test")
    with h5py.File(tmp_path / "p.h5", "w") as f:
        _set_attrs(f.create_group("p"), scene.flat())
        stored = dict(f["p"].attrs)
    assert checkpoint.differences(stored, scene) == []
    other = scene_from_toml_text(text.replace(f"region = {region}",
                                              "region = [0.0, 0.0, 28.0, 26.0]"), "test")
    assert [d for d in checkpoint.differences(stored, other) if d.startswith("initial.region")]
