"""A write the system refuses ends a run with one line and exit 4, never a crash.

Two ways to refuse: a file-size limit (``RLIMIT_FSIZE``: EFBIG), which any user can set, so
that variant always runs; and a small tmpfs (ENOSPC, a full disk as users meet it), mounted
where the test may (root), skipped with the reason elsewhere. Each checks what the user is
promised: exit 4, exactly one line on stderr and no traceback, the lock released, no
``.new`` left, the file opening in h5py with the checkpoint the message names, ``--resume``
still refused (one line, exit 4, the file untouched) while the disk is full, and once there
is room ``--resume`` writing the same file, bit for bit, as a run never interrupted.
"""

from __future__ import annotations

import hashlib
import os
import re
import resource
import shutil
import signal
import subprocess
import sys

import h5py
import pytest

from granmd.io import checkpoint
from test_resume import SCENE, TIMEOUT, _reference, assert_identical

LINE = re.compile(r"^granmd: error: (no space left on device|file too large) writing (\S+) at "
                  r"step (\d+); the last checkpoint \(step (\d+)\) is intact; .* and run with "
                  r"--resume$")


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The uninterrupted run (it also compiles the kernel into the cache, so the limited
    runs below only read the cache)."""
    return _reference(tmp_path_factory.mktemp("diskfull") / "ref", SCENE)


def limited_run(cwd, *args, fsize=None):
    """``granmd run scene.toml`` in its own process, with files limited to ``fsize`` bytes
    (SIGXFSZ ignored, so a write past the limit fails with EFBIG instead of killing)."""
    def limit():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    return subprocess.run([sys.executable, "-m", "granmd", "run", "scene.toml", *args],
                          cwd=cwd, capture_output=True, text=True, timeout=TIMEOUT,
                          preexec_fn=limit if fsize is not None else None)


def digest(path) -> str:
    return hashlib.sha256(open(path, "rb").read()).hexdigest()


def assert_one_line_exit_4(r) -> str:
    assert r.returncode == 4, (r.returncode, r.stderr)
    assert "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    return lines[0]


def assert_refused_and_kept(d, r) -> int:
    """The run refused mid-way: its line, nothing left beside the file, the checkpoint the
    line names readable. Returns that checkpoint's step."""
    line = assert_one_line_exit_4(r)
    match = LINE.match(line)
    assert match, line
    step, kept = int(match.group(3)), int(match.group(4))
    assert 0 < kept <= step < 60000 and kept % 1000 == 0, line
    assert sorted(p.name for p in d.iterdir()) == ["out.h5", "scene.toml"]
    with h5py.File(d / "out.h5", "r") as f:
        ck = checkpoint.read(f)
        assert ck is not None and ck.step == kept
        assert f["particles/all/position/value"].shape[0] >= ck.sizes["frames"]
    return kept


def resume_when_there_is_room(reference, d, big) -> None:
    """Copied to a disk with room, ``--resume`` completes the run bit for bit."""
    big.mkdir()
    shutil.copy(d / "out.h5", big / "out.h5")
    (big / "scene.toml").write_text(SCENE)
    r = limited_run(big, "--resume", "-q")
    assert r.returncode == 0, r.stderr
    assert_identical(reference, big / "out.h5")


def test_a_file_size_limit_mid_run_is_one_line_exit_4_and_resume_is_bitwise(reference,
                                                                            tmp_path):
    d = tmp_path / "limited"
    d.mkdir()
    (d / "scene.toml").write_text(SCENE)
    fsize = os.path.getsize(reference) // 2
    assert_refused_and_kept(d, limited_run(d, "-q", fsize=fsize))
    before = digest(d / "out.h5")
    line = assert_one_line_exit_4(limited_run(d, "--resume", "-q", fsize=fsize))
    assert "file too large" in line and "--resume" in line, line
    assert digest(d / "out.h5") == before  # refused before it touched the file
    assert sorted(p.name for p in d.iterdir()) == ["out.h5", "scene.toml"]
    resume_when_there_is_room(reference, d, tmp_path / "big")


def test_a_limit_before_the_first_checkpoint_leaves_nothing(reference, tmp_path):
    (tmp_path / "scene.toml").write_text(SCENE)
    line = assert_one_line_exit_4(limited_run(tmp_path, "-q", fsize=4096))
    assert "before its first checkpoint" in line and "out.h5.new removed" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


def _mount_tmpfs(where, size: str) -> None:
    where.mkdir()
    try:
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs",
                               str(where)], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.TimeoutExpired) as err:
        pytest.skip(f"cannot mount a tmpfs here to fill a disk: {err}")
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here to fill a disk (not root?): "
                    f"{done.stderr.strip() or done.returncode}")


@pytest.fixture
def small_disk(reference, tmp_path):
    """A tmpfs of half the finished file's size, unmounted afterwards."""
    where = tmp_path / "disk"
    _mount_tmpfs(where, f"{os.path.getsize(reference) // 2 // 4096 * 4}k")
    yield where
    subprocess.run(["umount", str(where)], capture_output=True, timeout=60)


def test_a_full_disk_mid_run_is_one_line_exit_4_and_resume_is_bitwise(reference, small_disk,
                                                                      tmp_path):
    d = small_disk
    (d / "scene.toml").write_text(SCENE)
    r = limited_run(d, "-q")
    assert_refused_and_kept(d, r)
    assert "no space left on device" in r.stderr
    before = digest(d / "out.h5")
    line = assert_one_line_exit_4(limited_run(d, "--resume", "-q"))
    assert line.startswith("granmd: error: no space left on device") and "--resume" in line
    assert digest(d / "out.h5") == before
    assert sorted(p.name for p in d.iterdir()) == ["out.h5", "scene.toml"]
    resume_when_there_is_room(reference, d, tmp_path / "big")
