"""Damaged checkpoints: a slot is checked whole before it is used, the other slot taken when
one is damaged (and the resumed file is then bit for bit the reference), and a file with no
good slot — or one lacking what a resumed run writes to — refused in one line, untouched,
saying that --force starts again. Never a silent restart from step 0.

The damage is done with h5py as it was found: an index out of range in ``nbr_flat``, a key
removed, ``valid`` stored as a string, NaN positions, ``sizes`` off by some rows, a series cut
short or removed, the summary or the whole checkpoint group removed, a garbled object header.
"""

from __future__ import annotations

import shutil

import h5py
import numpy as np
import pytest

from granmd.io import layout
from test_lock_identity import SCENE
from test_resume import assert_identical, cli

SLOT_A = layout.CHECKPOINT + "/a"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """A complete 3000-step file (both slots whole, ``a`` current) and the 4000-step reference
    that resuming it with run.steps = 4000 must reproduce."""
    d = tmp_path_factory.mktemp("damage")
    for name, steps in (("short", 3000), ("ref", 4000)):
        (d / name).mkdir()
        (d / name / "scene.toml").write_text(SCENE)
        r = cli(d / name, "--set", f"run.steps={steps}")
        assert r.returncode == 0, r.stderr
    return d / "short" / "out.h5", d / "ref" / "out.h5"


@pytest.fixture
def damaged(runs, tmp_path):
    """``damaged(edit)``: a copy of the 3000-step file in tmp_path after ``edit(h5py file)``."""
    def make(edit):
        shutil.copyfile(runs[0], tmp_path / "out.h5")
        (tmp_path / "scene.toml").write_text(SCENE)
        with h5py.File(tmp_path / "out.h5", "r+") as f:
            assert f[layout.CHECKPOINT].attrs["current"] == b"a"
            edit(f)
        return tmp_path
    return make


def _resume(d):
    return cli(d, "--resume", "--set", "run.steps=4000")


def _replace(name, value):
    def edit(f, slot=SLOT_A):
        g = f[slot]
        del g[name]
        if value is not None:
            g[name] = value
    return edit


def _set_item(name, index, value):
    def edit(f, slot=SLOT_A):
        data = np.array(f[slot][name][()])
        data[index] = value
        f[slot][name][...] = data
    return edit


def _nbr_out_of_range(f, slot=SLOT_A):
    _set_item("nbr_flat", 0, 10**6)(f, slot)


def _nbr_backwards(f, slot=SLOT_A):  # a pair (i, j) with j <= i: not a list the kernel makes
    _set_item("nbr_flat", 0, 0)(f, slot)


def _nan_position(f, slot=SLOT_A):
    _set_item("x", (5, 0), np.nan)(f, slot)


def _sizes_short(f, slot=SLOT_A):
    _set_item("sizes", 0, f[slot]["sizes"][0] - 3)(f, slot)


def _ids_repeated(f, slot=SLOT_A):
    _set_item("ids", 1, 0)(f, slot)


def _huge_capacity(f, slot=SLOT_A):
    f[slot]["nbr_capacity"][()] = 10**12


def _garbled_header(f, slot=SLOT_A):
    """Bytes of the object header of the slot's ``x`` overwritten (after the file closes)."""
    f.attrs["garble"] = h5py.h5o.get_info(f[slot]["x"].id).addr


DAMAGES = {
    "nbr_flat index 10**6": (_nbr_out_of_range, "nbr_flat holds grain indices"),
    "nbr_flat pair j <= i": (_nbr_backwards, "nbr_flat holds grain indices"),
    "no nbr_capacity": (_replace("nbr_capacity", None), "lacks nbr_capacity"),
    "no initial_temperature": (_replace("initial_temperature", None),
                               "lacks initial_temperature"),
    "no nbr_flat": (_replace("nbr_flat", None), "lacks nbr_flat"),
    "valid a string": (_replace("valid", "1"), "valid flag is missing or not an integer"),
    "valid 0": (_set_item("valid", (), 0), "not completely written"),
    "NaN position": (_nan_position, "x holds non-finite values"),
    "sizes[0] - 3": (_sizes_short, "is not the last one recorded by step 3000"),
    "ids repeated": (_ids_repeated, "ids is not a permutation"),
    "nbr_capacity 10**12": (_huge_capacity, "nbr_capacity = 1000000000000 is outside"),
    "step a text": (_replace("step", "3000"), "step is"),
    "garbled header": (_garbled_header, "slot a:"),
}


def _garble(d):
    with h5py.File(d / "out.h5", "r") as f:
        addr = f.attrs.get("garble")
    if addr is not None:
        with open(d / "out.h5", "r+b") as raw:
            raw.seek(int(addr))
            raw.write(b"\xa5" * 64)


@pytest.mark.parametrize("name", DAMAGES)
def test_a_damaged_current_slot_falls_back_to_the_other(damaged, runs, name):
    edit, reason = DAMAGES[name]
    d = damaged(edit)
    _garble(d)
    r = _resume(d)
    assert r.returncode == 0, r.stderr + r.stdout
    assert "slot a:" in r.stdout and reason in r.stdout, r.stdout
    assert "resuming from slot b (step 3000)" in r.stdout
    if name != "garbled header":  # (the garbled bytes stay in the file: not a whole copy)
        with h5py.File(d / "out.h5", "r+") as f:
            if "garble" in f.attrs:
                del f.attrs["garble"]
        assert_identical(d / "out.h5", runs[1])
    else:
        with h5py.File(d / "out.h5", "r") as f:
            assert f["granmd/summary"].attrs["status"] == "complete"
            assert f["granmd/summary"].attrs["steps"] == 4000


@pytest.mark.parametrize("name", DAMAGES)
def test_both_slots_damaged_is_refused_in_one_line(damaged, name):
    edit, reason = DAMAGES[name]

    def both(f):
        for slot in "ab":
            if name == "garbled header":
                f.attrs["garble"] = h5py.h5o.get_info(f[layout.CHECKPOINT][slot]["x"].id).addr
                continue
            edit(f, f"{layout.CHECKPOINT}/{slot}")

    d = damaged(both)
    if name == "garbled header":  # both headers: the second one's address is kept last
        with h5py.File(d / "out.h5", "r") as f:
            addrs = [h5py.h5o.get_info(f[layout.CHECKPOINT][s]["x"].id).addr for s in "ab"]
        with open(d / "out.h5", "r+b") as raw:
            for addr in addrs:
                raw.seek(int(addr))
                raw.write(b"\xa5" * 64)
    before = (d / "out.h5").read_bytes()
    r = _resume(d)
    assert r.returncode == 2, r.stderr + r.stdout
    line = r.stderr.strip()
    assert "\n" not in line and "Traceback" not in line, line
    assert "no checkpoint slot can be resumed" in line and "slot a:" in line and \
        "slot b:" in line, line
    assert "--force starts the run again" in line
    assert (d / "out.h5").read_bytes() == before
    assert not (d / "out.h5.lock").exists()


def _drop(path):
    def edit(f):
        del f[path]
    return edit


def _shrink_positions(f):
    f[layout.POSITION + "/value"].resize(f[layout.POSITION + "/value"].shape[0] - 2, axis=0)


@pytest.mark.parametrize("edit, words", [
    (_drop(layout.CHECKPOINT), "it has no checkpoint (/granmd/checkpoint is missing)"),
    (_drop(layout.SUMMARY), "is damaged: it lacks /granmd/summary"),
    (_drop(layout.observable("kinetic_energy")), "lacks /observables/kinetic_energy/step"),
    (_drop(layout.VELOCITY + "/value"), "lacks /particles/all/velocity/value"),
    (_shrink_positions, "sizes counts 31 rows of /particles/all/position, which holds value 29"),
], ids=["no checkpoint group", "no summary", "no series", "no velocity value",
        "positions shrunk"])
def test_a_damaged_file_is_refused_never_restarted(damaged, edit, words):
    d = damaged(edit)
    before = (d / "out.h5").read_bytes()
    r = _resume(d)
    assert r.returncode == 2, r.stderr + r.stdout
    line = r.stderr.strip()
    assert words in line and "\n" not in line and "--force starts the run again" in line, line
    assert (d / "out.h5").read_bytes() == before
    # --force is the way to start again
    r = cli(d, "--force")
    assert r.returncode == 0, r.stderr
