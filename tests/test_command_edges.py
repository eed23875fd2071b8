"""The command around a run: odd output names kept as given, signals before and after the
stepping, log targets that are not a log, a wall-time limit shorter than start-up, and a sweep
whose first point is refused.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import h5py
import pytest

from granmd.io import layout
from test_lock_identity import SCENE
from test_resume import Live, cli

ODD_NAMES = ["a\\b.h5", "new\nline.h5", "tab\there.h5", "q'uo\"te.h5", "sp ace.h5", "ü-ß.h5",
             "x=1.h5", "[s].h5"]


@pytest.fixture
def work(tmp_path):
    (tmp_path / "scene.toml").write_text(SCENE)
    return tmp_path


def test_odd_output_names_are_the_names_given(work):
    for name in ODD_NAMES:
        r = cli(work, "-o", name, "-q")
        assert r.returncode == 0, (name, r.stderr)
        assert os.path.isfile(work / name), (name, os.listdir(work))
        with h5py.File(work / name, "r") as f:
            stored = f[layout.PARAMETERS].attrs["output.path"]
        assert (stored.decode() if isinstance(stored, bytes) else stored) == name
        r = cli(work, "-o", name, "-q", "--resume")  # and the same name finds it again
        assert r.returncode == 0 and "already complete" not in r.stderr, r.stderr
    assert sorted(os.listdir(work)) == sorted(ODD_NAMES + ["scene.toml"])


def test_an_output_name_of_bytes_not_utf8_is_refused_in_one_line(work):
    r = subprocess.run([sys.executable, "-m", "granmd", "run", "scene.toml", "-q", "-o",
                        os.fsdecode(b"bad\xff.h5")], cwd=work, capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 2
    assert len(r.stderr.splitlines()) == 1 and "holds bytes that are not UTF-8" in r.stderr
    assert sorted(os.listdir(work)) == ["scene.toml"]


# -- signals -----------------------------------------------------------------------------------
def test_sigterm_while_a_resume_compiles_ends_cleanly(work, tmp_path):
    """A cold kernel cache: the resume compiles while restoring, before its stepping."""
    assert cli(work, "--set", "run.steps=1000").returncode == 0
    before = (work / "out.h5").read_bytes()
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "cold-cache"))
    p = subprocess.Popen([sys.executable, "-m", "granmd", "run", "scene.toml", "--resume",
                          "--status-every", "0"], cwd=work, env=env, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    for line in p.stdout:
        if line.startswith("compiling"):
            break
    time.sleep(0.5)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=300)
    assert p.returncode == 143, (out, err)
    assert err.splitlines() == ["granmd: terminated (SIGTERM) before the run started; the "
                                "output file was not touched"], err
    assert not (work / "out.h5.lock").exists()
    assert (work / "out.h5").read_bytes() == before


def test_sigterm_after_the_status_line_leaves_the_exit_code(work):
    live = Live(work, stop_at="granmd: status=complete")
    assert live.wait_for("granmd: status=complete")
    live.p.send_signal(signal.SIGTERM)  # delivered when it goes on: after the run's last line
    live.go_on()
    rc, out, err = live.finish()
    assert rc == 0, (out, err)


def test_sigint_then_sigterm_exits_as_the_sigint_asks(work):
    (work / "scene.toml").write_text(SCENE.replace("steps = 3000", "steps = 400000000"))
    live = Live(work, stop_at="step ")
    assert live.wait_for("step ")
    live.go_on()
    live.p.send_signal(signal.SIGINT)
    time.sleep(0.17)
    live.p.send_signal(signal.SIGTERM)
    rc, out, err = live.finish()
    assert rc == 130, (out, err)
    assert "by SIGINT, checkpoint written" in err
    assert not (work / "out.h5.lock").exists()


# -- --log -------------------------------------------------------------------------------------
def test_a_log_that_is_the_output_or_the_scene_is_refused(work):
    scene = (work / "scene.toml").read_text()
    for target, words in (("out.h5", "is the output file"), ("scene.toml", "is the scene file"),
                          ("out.h5.lock", "is the output's lock")):
        r = cli(work, "--log", target)
        assert r.returncode == 2 and words in r.stderr, r.stderr
        assert len(r.stderr.splitlines()) == 1
    os.link(work / "scene.toml", work / "hard.log")
    r = cli(work, "--log", "hard.log")
    assert r.returncode == 2 and "is the scene file" in r.stderr, r.stderr
    os.symlink("out.h5", work / "link.log")
    r = cli(work, "--log", "link.log")
    assert r.returncode == 2 and "is the output file" in r.stderr, r.stderr
    assert (work / "scene.toml").read_text() == scene
    assert sorted(os.listdir(work)) == ["hard.log", "link.log", "scene.toml"]


def test_a_fifo_log_is_refused_not_waited_on(work):
    os.mkfifo(work / "log.fifo")
    r = subprocess.run([sys.executable, "-m", "granmd", "run", "scene.toml", "--log",
                        "log.fifo"], cwd=work, capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "is not a regular file" in r.stderr, r.stderr
    assert not (work / "out.h5").exists()


def test_a_log_still_gets_a_refusal_of_the_scene(work):
    r = cli(work, "--log", "run.log", "--set", "run.steps=-1")
    assert r.returncode == 2
    assert "granmd: error: " in (work / "run.log").read_text()


# -- a wall-time limit shorter than start-up ---------------------------------------------------
def test_a_max_wall_shorter_than_start_up_warns_and_exits_5_every_time(work):
    """In this process, which started long ago: the limit is used up before the first step,
    as in a cron loop whose start-up eats a 3 s budget."""
    for _ in range(3):
        r = cli(work, "--resume", "--max-wall", "3s")
        assert r.returncode == 5, (r.stdout, r.stderr)
        assert "leaves no time to step: start-up took" in r.stderr
        assert "without making a step" in r.stderr
        with h5py.File(work / "out.h5", "r") as f:
            assert f[layout.SUMMARY].attrs["steps"] == 0
            assert f[layout.SUMMARY].attrs["status"] == "paused"
    r = cli(work, "--resume")
    assert r.returncode == 0 and "status=complete steps=3000" in r.stdout


# -- a sweep whose first point is refused ------------------------------------------------------
def test_a_sweep_runs_its_points_past_a_refused_first_one(tmp_path):
    import pandas as pd

    from granmd.studies.sweep import SweepFile
    from granmd.studies.sweep.cluster import run_sweep
    from test_sweep import TINY_SCENE

    d = tmp_path / "we\\ir'd \"dir\""  # and a directory whose name TOML would mangle
    d.mkdir()
    (d / "tiny.toml").write_text(TINY_SCENE)
    (d / "sweep.toml").write_text(
        'base = "tiny.toml"\n[set]\n"system.initial_ke" = 2.0\n'
        '[[points]]\n"silo.aperture" = 3\n"initial.file" = "missing.h5"\n'
        '[[points]]\n"silo.aperture" = 4\n')
    lines = []
    report = run_sweep(SweepFile.load(d / "sweep.toml"), d / "out", workers=1,
                       echo=lines.append)
    first, second = report.outcomes
    assert first.action == "failed" and "no such file" in first.error and first.exit_code == 2
    assert second.action == "ran" and second.status == "complete", second
    assert report.exit_code == 2
    assert os.path.isfile(second.path) and os.path.dirname(second.path) == str(d / "out")
    table = pd.read_csv(d / "out" / "sweep.csv")
    assert table["action"].tolist() == ["failed", "ran"]
