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

import errno
import hashlib
import os
import re
import resource
import shutil
import signal
import subprocess
import sys

import h5py
import numpy as np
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


@pytest.mark.slow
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


@pytest.mark.slow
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


@pytest.mark.slow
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


class _Budget:
    """``os`` for granmd.io.guarded whose ``pwrite`` refuses (ENOSPC) once ``left`` bytes
    are written: a disk that fills at a chosen byte."""

    def __init__(self, left: int):
        self.left = left

    def __getattr__(self, name):
        return getattr(os, name)

    def pwrite(self, fd, data, offset):
        n = len(memoryview(data).cast("B"))
        if n > self.left:
            written = os.pwrite(fd, memoryview(data).cast("B")[:self.left], offset) \
                if self.left else 0
            self.left = 0
            if written:
                return written
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.left -= n
        return os.pwrite(fd, data, offset)


@pytest.mark.slow
def test_a_disk_full_at_any_byte_keeps_a_checkpoint_that_resumes_bitwise(reference, tmp_path,
                                                                         monkeypatch):
    """The disk fills at 12 bytes spread over the run's writes (appends in the background
    thread, flushes, checkpoints, the final close): each time one OutputError (exit 4), the
    lock and ``.new`` gone, and the checkpoint the message names resumes bit for bit."""
    from granmd import config
    from granmd.errors import OutputError
    from granmd.io import guarded
    from granmd.run.runner import Run

    def run(d, budget):
        d.mkdir()
        (d / "scene.toml").write_text(SCENE)
        cwd = os.getcwd()
        os.chdir(d)
        monkeypatch.setattr(guarded, "os", budget)
        try:
            Run(config.load_scene("scene.toml", []), quiet=True).execute()
        finally:
            monkeypatch.setattr(guarded, "os", os)
            os.chdir(cwd)

    unlimited = _Budget(1 << 62)
    run(tmp_path / "all", unlimited)
    written = (1 << 62) - unlimited.left  # every byte the run writes, rewrites included
    steps = set()
    for trial, at in enumerate(np.linspace(0.01, 0.99, 12) * written):
        d = tmp_path / f"t{trial}"
        with pytest.raises(OutputError) as caught:
            run(d, _Budget(int(at)))
        line = str(caught.value)
        assert caught.value.exit_code == 4 and "\n" not in line
        names = sorted(p.name for p in d.iterdir())
        if "before its first checkpoint" in line:
            assert names == ["scene.toml"], (line, names)
            continue
        assert names == ["out.h5", "scene.toml"], (line, names)
        match = re.search(r"the last checkpoint \(step (\d+)\) is intact", line)
        assert match, line
        with h5py.File(d / "out.h5", "r") as f:
            assert checkpoint.read(f).step == int(match.group(1))
        steps.add(int(match.group(1)))
        r = limited_run(d, "--resume", "-q")
        assert r.returncode == 0, (line, r.stderr)
        assert_identical(reference, d / "out.h5")
    assert len(steps) >= 8, steps  # refusals all along the run
