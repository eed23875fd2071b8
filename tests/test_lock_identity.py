"""One writer per file whatever name leads to it, no write through a link granmd did not make,
and a run whose output vanishes under it stops.

Each attack is reproduced as it was found: a second writer through a symbolic link, a linked
directory or a hard link; a lock file planted as a link to a precious file, as a hard link to
it, as a FIFO; a planted ``OUT.new`` link; the output removed or replaced while a run writes
it; and ``--resume`` after the scene's ``initial.file`` was removed.
"""

from __future__ import annotations

import os
import shutil

import h5py
import pytest

from granmd.errors import GranmdError
from granmd.run.lock import OutputLock
from test_resume import Live, cli

#: 64 grains with kicks and damping, a few thousand steps: a fraction of a second of stepping.
SCENE = """\
[kicks]
enabled = true
[run]
steps = 3000
checkpoint_every = 500
[output]
path = "out.h5"
steps_per_display = 100
observables_every = 50
"""
PRECIOUS = "do not overwrite me\n"


@pytest.fixture
def work(tmp_path):
    (tmp_path / "scene.toml").write_text(SCENE)
    (tmp_path / "precious.txt").write_text(PRECIOUS)
    return tmp_path


@pytest.fixture
def done(work):
    """``work`` with out.h5 complete."""
    r = cli(work)
    assert r.returncode == 0, r.stderr
    return work


def _bytes(path):
    with open(path, "rb") as f:
        return f.read()


def test_a_second_writer_through_a_symlink_takes_the_same_lock(done):
    os.symlink("out.h5", done / "link.h5")
    before = _bytes(done / "out.h5")
    holder = OutputLock(str(done / "out.h5"))
    holder.acquire()  # as a run writing out.h5 holds it
    try:
        r = cli(done, "-o", "link.h5", "--resume", "--set", "run.steps=4000")
        assert r.returncode == 2 and "is being written by process" in r.stderr, r.stderr
        assert str(done / "out.h5.lock") in r.stderr
        with pytest.raises(GranmdError, match="is being written"):
            OutputLock(str(done / "link.h5")).acquire()
    finally:
        holder.release()
    assert _bytes(done / "out.h5") == before
    assert not os.path.exists(done / "link.h5.lock")


def test_a_second_writer_through_a_linked_directory_takes_the_same_lock(done):
    os.symlink(".", done / "here")
    holder = OutputLock(str(done / "here" / "out.h5"))
    holder.acquire()
    try:
        r = cli(done, "--resume", "--set", "run.steps=4000")
        assert r.returncode == 2 and "is being written by process" in r.stderr, r.stderr
    finally:
        holder.release()


def test_the_run_through_a_symlink_writes_the_file_it_names(done):
    """Alone, a run through the link continues the real file; the link stays a link."""
    os.symlink("out.h5", done / "link.h5")
    r = cli(done, "-o", "link.h5", "--resume", "--set", "run.steps=4000")
    assert r.returncode == 0, r.stderr
    assert os.path.islink(done / "link.h5") and os.path.isfile(done / "out.h5")
    with h5py.File(done / "out.h5", "r") as f:
        assert f["granmd/summary"].attrs["steps"] == 4000
    assert sorted(os.listdir(done)) == ["link.h5", "out.h5", "precious.txt", "scene.toml"]


def test_a_hard_link_is_refused(done):
    os.link(done / "out.h5", done / "hard.h5")
    before = _bytes(done / "out.h5")
    for name in ("hard.h5", "out.h5"):
        r = cli(done, "-o", name, "--resume", "--set", "run.steps=4000")
        assert r.returncode == 2, r.stderr
        assert "other name(s) (hard links)" in r.stderr and name in r.stderr
        assert "Traceback" not in r.stderr
    assert _bytes(done / "out.h5") == before


@pytest.mark.parametrize("kind", ["symlink", "hardlink"])
def test_a_planted_lock_link_is_never_written_through(work, kind):
    lock = work / "out.h5.lock"
    (os.symlink if kind == "symlink" else os.link)(work / "precious.txt", lock)
    r = cli(work)
    assert r.returncode == 2, r.stderr
    assert "lock file" in r.stderr and "granmd does not make" in r.stderr, r.stderr
    assert (work / "precious.txt").read_text() == PRECIOUS
    assert not os.path.exists(work / "out.h5")
    assert os.path.lexists(lock)  # left as it was: the user removes it


def test_a_fifo_as_the_lock_is_refused_as_input(work):
    os.mkfifo(work / "out.h5.lock")
    r = cli(work)
    assert r.returncode == 2, r.stderr
    assert "not a regular file" in r.stderr and "Traceback" not in r.stderr


def test_a_planted_new_link_is_removed_not_followed(work):
    os.symlink("precious.txt", work / "out.h5.new")
    r = cli(work)
    assert r.returncode == 0, r.stderr
    assert (work / "precious.txt").read_text() == PRECIOUS
    assert os.path.isfile(work / "out.h5") and not os.path.islink(work / "out.h5")
    assert not os.path.lexists(work / "out.h5.new")
    with h5py.File(work / "out.h5", "r") as f:
        assert f["granmd/summary"].attrs["status"] == "complete"


def _long(work):
    (work / "scene.toml").write_text(SCENE.replace("steps = 3000", "steps = 400000000")
                                     .replace("checkpoint_every = 500",
                                              "checkpoint_every = 20000"))


@pytest.mark.parametrize("how", ["removed", "replaced"])
def test_the_output_vanishing_under_a_run_stops_it_with_exit_4(work, how):
    _long(work)
    live = Live(work, stop_at="step ")
    assert live.wait_for("step "), live.finish()
    os.unlink(work / "out.h5")
    if how == "replaced":
        shutil.copyfile(work / "precious.txt", work / "out.h5")
    live.go_on()
    rc, out, err = live.finish()
    assert rc == 4, (out, err)
    assert f"output.path 'out.h5' was {how if how == 'removed' else 'replaced by another file'}" \
        in err, err
    assert "Traceback" not in err
    if how == "replaced":
        assert (work / "out.h5").read_text() == PRECIOUS
    else:
        assert not os.path.exists(work / "out.h5")
    assert not os.path.exists(work / "out.h5.lock")


def test_resume_after_the_initial_file_was_removed(done, tmp_path):
    """The checkpoint holds the whole state: the file the run started from is not needed,
    and the resumed file equals one resumed with the initial file still there."""
    from test_resume import assert_identical

    start = done / "start.h5"
    shutil.copyfile(done / "out.h5", start)
    for name in ("a", "b"):
        d = tmp_path / name
        d.mkdir()
        (d / "scene.toml").write_text(SCENE + f'[initial]\nfile = "{start}"\n')
        r = cli(d, "--set", "run.steps=1000")
        assert r.returncode == 0, r.stderr
    os.unlink(start)
    r = cli(tmp_path / "a", "--resume", "--set", "run.steps=2000")
    assert r.returncode == 0, r.stderr
    assert "initial.file" not in r.stderr
    # the same resume with the file there, for comparison
    shutil.copyfile(done / "out.h5", start)
    r = cli(tmp_path / "b", "--resume", "--set", "run.steps=2000")
    assert r.returncode == 0, r.stderr
    assert_identical(tmp_path / "a" / "out.h5", tmp_path / "b" / "out.h5")
