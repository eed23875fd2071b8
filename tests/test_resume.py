"""Long unattended runs: checkpoints, bitwise resume, signals, kill -9, --max-wall, the lock.

Every interrupted run is compared with an uninterrupted run of the same scene, dataset by
dataset and attribute by attribute, bit for bit: the kernel's trajectory does not depend on
where a chunk ends and a checkpoint holds the whole state, so nothing weaker would be right.
The scene files name a relative output path and every run happens in its own directory, so
the files' /parameters agree too. Runs are subprocesses (``python -m granmd run``) because
signals, kill -9 and locks are about processes.
"""

from __future__ import annotations

import os
import queue
import shutil
import signal
import socket
import subprocess
import sys
import threading
import time

import h5py
import numpy as np
import pytest

from granmd import config
from granmd.io import checkpoint
from granmd.io import layout
from granmd.run.runner import Run
from test_dynamics import _exact

#: N = 300 grains with kicks (the generator state matters) and damping, 60 000 steps, a
#: checkpoint every 1000 steps: 0.4 s of stepping here (1.5e5 steps/s at 90de96c+). The grains
#: are reordered in memory at every list build (sort_from = 1), so the checkpoint must carry
#: the permutation too.
SCENE = """\
[system]
n_particles = 300
lx = 36.0
ly = 36.0
[neighbors]
sort_from = 1
[kicks]
enabled = true
[run]
steps = 60000
checkpoint_every = 1000
[output]
path = "out.h5"
steps_per_display = 500
observables_every = 10
"""
#: 64 grains, many cheap steps (run.steps is set by the test).
LONG_SCENE = """\
[kicks]
enabled = true
[output]
path = "out.h5"
steps_per_display = 10000
observables_every = 200
"""
TIMEOUT = 600


def contents(path) -> dict:
    """Every dataset's bytes and every object's attributes (the root's included)."""
    items = {}
    with h5py.File(path, "r") as f:
        items["/@attrs"] = {k: _exact(v) for k, v in f.attrs.items()}

        def visit(name, obj):
            items[name + "@attrs"] = {k: _exact(v) for k, v in obj.attrs.items()}
            if isinstance(obj, h5py.Dataset):
                items[name] = _exact(obj[()])
        f.visititems(visit)
    return items


def assert_identical(a, b) -> None:
    ca, cb = contents(a), contents(b)
    assert ca.keys() == cb.keys(), set(ca) ^ set(cb)
    differ = [k for k in ca if ca[k] != cb[k]]
    assert not differ, differ


def _reference(d, text: str, *overrides):
    """An uninterrupted run of ``text`` in directory ``d`` (in this process)."""
    d.mkdir()
    (d / "scene.toml").write_text(text)
    cwd = os.getcwd()
    os.chdir(d)
    try:
        Run(config.load_scene("scene.toml", list(overrides)), quiet=True).execute()
    finally:
        os.chdir(cwd)
    return d / "out.h5"


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return _reference(tmp_path_factory.mktemp("resume") / "ref", SCENE)


@pytest.fixture
def work(tmp_path):
    (tmp_path / "scene.toml").write_text(SCENE)
    return tmp_path


def granmd(cwd, *args, scene="scene.toml"):
    """``granmd run`` in its own process."""
    return subprocess.run([sys.executable, "-m", "granmd", "run", scene, *args], cwd=cwd,
                          capture_output=True, text=True, timeout=TIMEOUT)


def cli(cwd, *args, scene="scene.toml"):
    """``granmd run`` through the same command line, in this process (no start-up cost); a
    result with ``returncode``, ``stdout`` and ``stderr`` like :func:`granmd`'s."""
    from click.testing import CliRunner

    from granmd.cli import main

    old = os.getcwd()
    os.chdir(cwd)
    try:
        r = CliRunner().invoke(main, ["run", scene, *args])
    finally:
        os.chdir(old)
    if r.exception is not None and not isinstance(r.exception, SystemExit):
        raise r.exception
    return subprocess.CompletedProcess(args, r.exit_code, r.stdout, r.stderr)


def killed_and_resumed(tmp_path, text: str, step: int):
    """``text`` run in the background, killed (SIGKILL) once it reports ``step``, then
    ``--resume``d to its end: (the resumed file, the file of an uninterrupted run)."""
    reference = _reference(tmp_path / "ref", text)
    d = tmp_path / "killed"
    d.mkdir()
    (d / "scene.toml").write_text(text)
    live = Live(d)
    if live.wait_for(f"step {step}/"):
        time.sleep(0.01)
    live.p.send_signal(signal.SIGKILL)
    live.finish()
    r = subprocess.run([sys.executable, "-m", "granmd", "run", "scene.toml", "--resume"],
                       cwd=d, capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr
    return d / "out.h5", reference


class Live:
    """A ``granmd run`` in the background whose stdout lines can be waited for.

    ``stop_at``: the reader stops the process (SIGSTOP) the moment it reads a line starting so,
    before the test even sees the line, so the run cannot end while the test acts on it (a
    signal sent while it is stopped is handled when it goes on: :meth:`go_on`)."""

    def __init__(self, cwd, *args, scene="scene.toml", stop_at: str | None = None):
        self.stop_at = stop_at
        self.p = subprocess.Popen([sys.executable, "-m", "granmd", "run", scene,
                                   "--status-every", "0", *args], cwd=cwd,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.t0 = time.monotonic()
        self.lines: queue.Queue = queue.Queue()
        self.out: list[str] = []
        self.pump = threading.Thread(target=self._pump, daemon=True)
        self.pump.start()

    def _pump(self):
        for line in self.p.stdout:
            if self.stop_at is not None and line.startswith(self.stop_at):
                self.p.send_signal(signal.SIGSTOP)
                self.stop_at = None
            self.out.append(line)
            self.lines.put(line)
        self.lines.put(None)

    def wait_for(self, prefix: str) -> bool:
        """Block until a line starting with ``prefix``; False when the run ended first."""
        while True:
            line = self.lines.get(timeout=TIMEOUT)
            if line is None:
                return False
            if line.startswith(prefix):
                return True

    def go_on(self):
        self.p.send_signal(signal.SIGCONT)

    def finish(self):
        rc = self.p.wait(timeout=TIMEOUT)
        self.pump.join(timeout=TIMEOUT)
        return rc, "".join(self.out), self.p.stderr.read()


def _resume_to_end(cwd, *args):
    r = cli(cwd, "--resume", *args)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1].startswith("granmd: status=complete steps=60000 ")
    return r


def test_kill9_at_random_moments_then_resume_is_bitwise_identical(reference, tmp_path):
    from granmd.io.reader import RunFile

    rng = np.random.default_rng(7)
    resumed_at = []
    for trial, kills in enumerate((1, 1, 2)):
        d = tmp_path / f"trial{trial}"
        d.mkdir()
        (d / "scene.toml").write_text(SCENE)
        for k in range(kills):
            live = Live(d, "--resume")
            # stepping: kill at a random moment after a random status line (one per 1000-step
            # chunk; a chunk takes ~10 ms here, so a kill within 20 ms lands mid-run, often
            # mid-chunk or mid-checkpoint — tied to steps, not to wall time, so a faster
            # kernel still gets killed mid-run)
            if live.wait_for(f"step {1000 * int(rng.integers(1, 59))}/"):
                time.sleep(rng.uniform(0.0, 0.02))
            live.p.send_signal(signal.SIGKILL)
            live.finish()
            if (d / "out.h5").exists():  # readable up to its last flush, in h5py and analyze
                with RunFile(d / "out.h5") as run:
                    assert run.status in ("running", "complete")
                with h5py.File(d / "out.h5", "r") as f:
                    f[layout.POSITION + "/value"][()]
        stale = (d / "out.h5.lock").exists()  # absent when the kill came after the run ended
        r = _resume_to_end(d, "--log", "cron.log")
        resumed_at += [int(line.split()[7]) for line in r.stdout.splitlines()
                       if line.startswith("resuming out.h5 from its checkpoint at step ")]
        assert ("lock: taking over out.h5.lock, left by process" in r.stdout) == stale
        assert not (d / "out.h5.lock").exists()
        assert_identical(d / "out.h5", reference)
        log = (d / "cron.log").read_text().splitlines()
        assert "granmd: status=complete steps=60000 time=60 file=out.h5" in log[-1]
    assert any(0 < k < 60000 for k in resumed_at), resumed_at  # some kills came mid-run


def test_stale_lock_of_a_dead_process_is_taken_over(reference, work):
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    shutil.copy(reference, work / "out.h5")
    (work / "out.h5.lock").write_text(f"{dead.pid} {socket.gethostname()}\n")
    r = cli(work, "--resume")
    assert r.returncode == 0, r.stderr
    assert f"left by process {dead.pid}" in r.stdout
    assert "already complete" in r.stdout
    assert r.stdout.strip().splitlines()[-1] == \
        "granmd: status=complete steps=60000 time=60 file=out.h5"
    assert not (work / "out.h5.lock").exists()
    assert_identical(work / "out.h5", reference)


def test_sigterm_checkpoints_exits_143_and_a_second_writer_is_refused(reference, work):
    # stopped at its first status line (step 1000 of 60 000): the second writer is tried and
    # SIGTERM sent while the run is alive and mid-run, however long the try takes
    live = Live(work, stop_at="step 1000/")
    assert live.wait_for("step 1000/")
    before = (work / "out.h5").stat().st_size
    other = cli(work, "--force")  # another process; would overwrite the file: refused
    assert other.returncode == 2
    assert f"is being written by process {live.p.pid} on {socket.gethostname()}" in other.stderr
    assert (work / "out.h5").exists() and (work / "out.h5").stat().st_size >= before
    live.p.send_signal(signal.SIGTERM)
    live.go_on()
    rc, out, err = live.finish()
    assert rc == 143, (rc, out, err)
    assert out.strip().splitlines()[-1].startswith("granmd: status=paused steps=")
    lines = [ln for ln in err.splitlines() if ln]
    assert len(lines) == 1 and "by SIGTERM, checkpoint written; continue with: " in lines[0]
    assert lines[0].endswith("granmd run scene.toml --resume")
    with h5py.File(work / "out.h5", "r") as f:
        assert f[layout.SUMMARY].attrs["status"] == "paused"
        steps = int(f[layout.SUMMARY].attrs["steps"])
        assert 0 <= steps < 60000
        ck = checkpoint.read(f)
        assert ck.step == steps
    r = _resume_to_end(work)
    assert f"resuming out.h5 from its checkpoint at step {steps}" in r.stdout
    assert_identical(work / "out.h5", reference)


def test_sigint_exits_130_and_a_second_sigint_stops_at_once(reference, work):
    live = Live(work, stop_at="step 1000/")  # mid-run when SIGINT comes (as SIGTERM's test)
    assert live.wait_for("step 1000/")
    live.p.send_signal(signal.SIGINT)
    live.go_on()
    rc, out, err = live.finish()
    assert rc == 130, (rc, out, err)
    assert "by SIGINT, checkpoint written" in err
    live = Live(work, "--resume")
    assert live.wait_for("resuming ")
    live.p.send_signal(signal.SIGINT)
    time.sleep(0.3)  # the first one is being handled (at the end of a chunk)
    live.p.send_signal(signal.SIGINT)
    rc, _, _ = live.finish()
    assert rc in (130, -signal.SIGINT, 0)  # at once (killed by SIGINT) or already checkpointed
    with h5py.File(work / "out.h5", "r") as f:
        f[layout.POSITION + "/value"][()]
    _resume_to_end(work)
    assert_identical(work / "out.h5", reference)


def test_max_wall_pauses_before_the_limit_and_resume_goes_on(tmp_path):
    """Paused at whatever step this machine reaches before the limit (the run is far too long
    to end first), then resumed to 20 000 steps further; the reference has that length."""
    warm = tmp_path / "warm"  # compile (or load) the kernel first: the limit is about pausing,
    warm.mkdir()  # and a cold numba cache on a loaded machine can alone take longer than it
    (warm / "scene.toml").write_text(LONG_SCENE)
    assert granmd(warm, "--set", "run.steps=10").returncode == 0
    d = tmp_path / "run"
    d.mkdir()
    (d / "scene.toml").write_text(LONG_SCENE)
    limit = 8.0
    t0 = time.monotonic()
    r = granmd(d, "--max-wall", f"{limit:g}s", "--set", "run.steps=1000000000")
    elapsed = time.monotonic() - t0
    assert r.returncode == 0, r.stderr
    last = r.stdout.strip().splitlines()[-1]
    assert last.startswith("granmd: status=paused steps="), r.stdout
    assert "before the wall-time limit of 8s, checkpoint written; continue with: granmd run " \
           "scene.toml --set run.steps=1000000000 --resume" in r.stdout
    assert elapsed < limit
    with h5py.File(d / "out.h5", "r") as f:
        assert f[layout.SUMMARY].attrs["status"] == "paused"
        paused = int(f[layout.SUMMARY].attrs["steps"])
    total = paused + 20000
    r = cli(d, "--resume", "--set", f"run.steps={total}")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1].startswith(f"granmd: status=complete steps={total} ")
    assert_identical(d / "out.h5", _reference(tmp_path / "ref", LONG_SCENE, f"run.steps={total}"))


def test_resume_extends_a_complete_run_when_run_steps_grows(reference, work):
    r = cli(work, "--set", "run.steps=12000")
    assert r.returncode == 0, r.stderr
    with h5py.File(work / "out.h5", "r") as f:
        assert f[layout.PARAMETERS].attrs["run.steps"] == 12000
        assert checkpoint.read(f).step == 12000
    r = _resume_to_end(work)
    assert "from its checkpoint at step 12000" in r.stdout
    assert_identical(work / "out.h5", reference)


def test_resume_refused_on_a_file_of_another_scene(reference, work):
    shutil.copy(reference, work / "out.h5")
    r = cli(work, "--resume", "--set", "run.seed=2", "--set", "dynamics.damping=50")
    assert r.returncode == 2
    line = r.stderr.strip()
    assert len(line.splitlines()) == 1 and "Traceback" not in r.stderr
    assert "was written by another scene" in line
    assert "run.seed = 1 in the file, 2 here" in line
    assert "dynamics.damping = 100.0 in the file, 50.0 here" in line
    assert_identical(work / "out.h5", reference)
    r = cli(work, "--resume", "--force")
    assert r.returncode == 2 and "exclude each other" in r.stderr
    r = cli(work, "--max-wall", "3 hours")
    assert r.returncode == 2 and "--max-wall '3 hours'" in r.stderr


def test_a_torn_checkpoint_write_leaves_the_previous_one(reference, tmp_path):
    """A write that dies after marking its slot invalid: the current slot stays the one read,
    and resuming from it still gives the reference file."""
    d = tmp_path / "torn"
    d.mkdir()
    (d / "scene.toml").write_text(SCENE)
    r = cli(d, "--set", "run.steps=6000")
    assert r.returncode == 0, r.stderr

    class Crash:  # what np.asarray meets half-way through the slot
        def __array__(self, *a, **k):
            raise RuntimeError("crash")

    with h5py.File(d / "out.h5", "r+") as f:
        good = checkpoint.read(f)
        state = dict(good.state)
        state["x"] = state["x"] + 1.0
        state["rng"] = Crash()
        writer = checkpoint.CheckpointWriter(f, None)
        with pytest.raises(RuntimeError):
            writer.write(state, good.sizes)
        torn = "b" if good.slot == "a" else "a"
        assert f[layout.CHECKPOINT][torn]["valid"][()] == 0
    with h5py.File(d / "out.h5", "r") as f:
        again = checkpoint.read(f)
        assert again.slot == good.slot and again.step == 6000
        np.testing.assert_array_equal(again.state["x"], good.state["x"])
    _resume_to_end(d)
    assert_identical(d / "out.h5", reference)


def test_parse_duration():
    from granmd.errors import GranmdError
    from granmd.run.schedule import parse_duration

    assert parse_duration("3h") == 10800.0
    assert parse_duration("1h30m") == 5400.0
    assert parse_duration("2.5m") == 150.0
    assert parse_duration("45") == 45.0
    assert parse_duration("1d2h") == 93600.0
    for bad in ("3x", "h", "-5", "1h 30m", ""):
        with pytest.raises(GranmdError):
            parse_duration(bad)
