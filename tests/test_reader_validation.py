"""Damaged input files are refused in one line that names the file and the dataset, never a
traceback, a warning or a hang: as ``initial.file`` of a run, and as the FILE of ``analyze``,
``analyze --fields``, ``export`` and ``render``.

Each damage is done with h5py to a copy of a small real run, as it was found: a position
dataset of compound, reference or complex numbers or a group in its place, the last position
frame missing while the velocities have it, one velocity of 1e308, a mass of the wrong shape;
a box edge NaN, inf, 0 or 1e-300, a position frame of three coordinates.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import warnings

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from conftest import scene
from granmd.cli import main
from granmd.errors import InputFileError
from granmd.io import layout
from granmd.simulation import Simulation

POSITION = layout.POSITION + "/value"


def _replace(f, path, data):
    del f[path]
    f[path] = data


def _compound(f):
    x = f[POSITION][()]
    rec = np.zeros(x.shape[:2], dtype=[("x", float), ("y", float)])
    rec["x"], rec["y"] = x[..., 0], x[..., 1]
    _replace(f, POSITION, rec)


def _reference(f):
    refs = np.array([f[layout.VELOCITY].ref] * f[POSITION].shape[0], dtype=h5py.ref_dtype)
    _replace(f, POSITION, refs)


def _complex(f):
    _replace(f, POSITION, f[POSITION][()].astype(complex))


def _group(f):
    del f[POSITION]
    f.create_group(POSITION).create_dataset("x", data=np.zeros(3))


def _last_position_missing(f):
    x = f[POSITION][()]
    _replace(f, POSITION, x[:-1])


def _huge_velocity(f):
    v = f[layout.VELOCITY + "/value"]
    data = v[()]
    data[-1, 3, 0] = 1e308
    v[...] = data


def _mass_shape(f):
    f[layout.MASS] = np.ones(7)


INITIAL = {
    "compound positions": (_compound, f"{POSITION} holds compound records, not real numbers"),
    "reference positions": (_reference, f"{POSITION} holds object references"),
    "complex positions": (_complex, f"{POSITION} holds complex numbers"),
    "positions a group": (_group, f"{POSITION} is a group, not a dataset"),
    "last position frame missing": (_last_position_missing, "the last frame must be whole"),
    "velocity 1e308": (_huge_velocity, "kinetic energy overflows"),
    "mass of 7 values": (_mass_shape, f"{layout.MASS} has shape (7,), granmd needs (64,)"),
}


@pytest.fixture
def damaged_copy(small_runs, tmp_path):
    def make(edit, kind="periodic"):
        path = tmp_path / "damaged.h5"
        shutil.copyfile(small_runs[kind], path)
        with h5py.File(path, "r+") as f:
            edit(f)
        return path
    return make


@pytest.mark.parametrize("name", INITIAL)
def test_a_damaged_initial_file_is_refused_naming_it_and_the_dataset(damaged_copy, name,
                                                                      tmp_path):
    edit, words = INITIAL[name]
    path = damaged_copy(edit)
    sc = scene("run.steps=10", f"initial.file='{path}'", f"output.path='{tmp_path / 'o.h5'}'")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning, no overflow warnings first
        with pytest.raises(InputFileError) as err:
            Simulation(sc)
    text = str(err.value)
    assert text.startswith(f"initial.file '{path}'"), text
    assert words in text and "\n" not in text, text


def test_a_damaged_initial_file_in_a_run_is_one_line(damaged_copy, tmp_path):
    path = damaged_copy(_huge_velocity)
    (tmp_path / "s.toml").write_text(f'[initial]\nfile = "{path}"\n')
    r = subprocess.run([sys.executable, "-m", "granmd", "run", str(tmp_path / "s.toml"), "-q",
                        "-o", str(tmp_path / "o.h5")], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2
    assert r.stderr.splitlines() == [
        f"granmd: error: initial.file '{path}': {layout.VELOCITY}/value: the velocities of "
        f"the last frame are so large their kinetic energy overflows"], r.stderr


def _box(value):
    def edit(f):
        f[layout.BOX + "/edges"][0] = value
    return edit


def _three_coordinates(f):
    x = f[POSITION][()]
    _replace(f, POSITION, np.concatenate([x, np.zeros(x.shape[:2] + (1,))], axis=2))


READERS = {
    "box edge NaN": (_box(np.nan), "/particles/all/box/edges holds non-finite box edges (1 of 2"),
    "box edge inf": (_box(np.inf), "/particles/all/box/edges holds non-finite box edges (1 of 2"),
    "box edge 0": (_box(0.0), "/particles/all/box/edges = [0, 20] is no box"),
    "box edge 1e-300": (_box(1e-300), "/particles/all/box/edges = [1e-300, 20] is no box"),
    "positions of 3 coordinates": (_three_coordinates,
                                   f"{POSITION} has shape (6, 64, 3), granmd needs (…, 64, 2)"),
    "complex positions": (_complex, f"{POSITION} holds complex numbers"),
    "positions a group": (_group, f"{POSITION} is a group, not a dataset"),
}
COMMANDS = {
    "analyze": lambda f, d: ["analyze", str(f), "--from", "0"],  # histograms from the frames
    "analyze --fields": lambda f, d: ["analyze", str(f), "--fields", str(d / "fields")],
    "export": lambda f, d: ["export", str(f), str(d / "x.gsd")],
    "render": lambda f, d: ["render", str(f), str(d / "x.png"), "--dashboard"],
}


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("name", READERS)
def test_a_damaged_output_file_is_refused_by_every_reader(damaged_copy, tmp_path, name,
                                                          command):
    edit, words = READERS[name]
    path = damaged_copy(edit)
    with h5py.File(path, "r") as f:
        assert f[layout.BOX + "/edges"].shape == (2,)
    r = CliRunner().invoke(main, COMMANDS[command](path, tmp_path))
    assert r.exception is None or isinstance(r.exception, SystemExit), repr(r.exception)
    assert r.exit_code == 2, (r.exit_code, r.stderr[-500:], r.stdout[-500:])
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, lines[:5]
    assert lines[0].startswith(f"granmd: error: {path}: ") and words in lines[0], lines[0]
    assert not (tmp_path / "x.gsd").exists() and not (tmp_path / "x.png").exists()


def test_analyze_of_a_nan_box_does_not_hang(damaged_copy):
    """In its own process, with a time limit: the kinetic theory's integration once hung."""
    path = damaged_copy(_box(np.nan))
    r = subprocess.run([sys.executable, "-m", "granmd", "analyze", str(path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "non-finite box edges" in r.stderr, r.stderr


def test_analyze_gives_no_kinetic_theory_for_a_box_no_gas_fills(damaged_copy):
    """A box of valid edges too small for its grains (hard-disk area fraction far above close
    packing): the theory of a cooling gas is left out with a note, instead of integrating a
    T(t) whose contact value is negative."""
    def shrink(f):
        f[layout.BOX + "/edges"][...] = [3.0, 3.0]

    path = damaged_copy(shrink)
    r = subprocess.run([sys.executable, "-m", "granmd", "analyze", str(path), "--json"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "kinetic theory: none for this box" in r.stdout, r.stdout[-2000:]
    assert "haff_tau_theory" not in r.stdout
