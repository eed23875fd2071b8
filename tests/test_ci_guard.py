"""The CI guard of ``tests/ci_guard.py``: under GRANMD_CI=1 a skip fails with its reason, without
it a skip stays a skip; and the default selection of ``tests/selection.py``: a test marked slow is
deselected (not skipped) unless GRANMD_SLOW=1 or GRANMD_CI=1. Run in a pytest of its own on a
small file of skips or marks, in one process and in the README's two (pytest-xdist's ``-n 2``,
tests/parallel.py)."""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent

SKIPS = '''
import pytest

@pytest.mark.skip(reason="a marker's reason")
def test_marker():
    pass

def test_call():
    pytest.skip("a call's reason")

def test_import():
    pytest.importorskip("granmd_no_such_module", reason="an import's reason")

@pytest.mark.xfail(reason="expected", strict=True)
def test_expected_failure():
    assert False

def test_runs():
    pass
'''


#: The README's ``pytest`` runs in two processes (pytest-xdist, of the [test] extra).
TWO = ("-n", "2")
needs_xdist = pytest.mark.skipif(importlib.util.find_spec("xdist") is None,
                                 reason="needs pytest-xdist: pip install '.[test]'")


def _pytest(tmp_path, ci: str | None, processes=()) -> subprocess.CompletedProcess:
    (tmp_path / "test_skips.py").write_text(SKIPS)
    env = {k: v for k, v in os.environ.items() if k != "GRANMD_CI"}
    if ci is not None:
        env["GRANMD_CI"] = ci
    env["PYTHONPATH"] = os.pathsep.join([str(TESTS), env.get("PYTHONPATH", "")])
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "ci_guard", "-p",
                           "no:cacheprovider", "-rA", "-c", os.devnull, *processes, str(tmp_path)],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)


def _check_failed_skips(r: subprocess.CompletedProcess) -> None:
    assert r.returncode == 1, r.stdout
    last = r.stdout.strip().splitlines()[-1]
    assert "2 failed" in last and "1 error" in last and "1 passed" in last, last  # marker: setup
    assert "1 xfailed" in last and "skipped" not in last, last
    for reason in ("a marker's reason", "a call's reason", "an import's reason"):
        assert f"skipped under GRANMD_CI=1, where every test must run: Skipped: {reason}" \
            in r.stdout, r.stdout


def _check_kept_skips(r: subprocess.CompletedProcess) -> None:
    assert r.returncode == 0, r.stdout
    last = r.stdout.strip().splitlines()[-1]
    assert "3 skipped" in last and "1 passed" in last and "1 xfailed" in last, last
    assert "GRANMD_CI" not in r.stdout


def test_under_granmd_ci_a_skip_fails_naming_its_reason(tmp_path):
    _check_failed_skips(_pytest(tmp_path, "1"))


def test_without_it_a_skip_stays_a_skip(tmp_path):
    for ci in (None, "0"):
        _check_kept_skips(_pytest(tmp_path, ci))


MARKED = '''
import pytest

@pytest.mark.slow
def test_long():
    pass

def test_short():
    pass
'''


def _select(tmp_path, env_add: dict, *args) -> str:
    (tmp_path / "test_marked.py").write_text(MARKED)
    env = {k: v for k, v in os.environ.items() if k not in ("GRANMD_CI", "GRANMD_SLOW")}
    env.update(env_add)
    env["PYTHONPATH"] = os.pathsep.join([str(TESTS), env.get("PYTHONPATH", "")])
    r = subprocess.run([sys.executable, "-m", "pytest", "-p", "selection", "-p", "ci_guard",
                        "-p", "parallel",
                        "-p", "no:cacheprovider", "-W", "ignore::pytest.PytestUnknownMarkWarning",
                        "-c", os.devnull, *args, str(tmp_path)], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stdout
    return r.stdout


def test_slow_tests_are_deselected_by_default_and_selected_by_ci(tmp_path):
    out = _select(tmp_path, {})
    last = out.strip().splitlines()[-1]
    assert "1 passed" in last and "1 deselected" in last and "skipped" not in last, last
    assert "1 slow test(s) deselected: GRANMD_SLOW=1" in out
    for env in ({"GRANMD_SLOW": "1"}, {"GRANMD_CI": "1"}):
        last = _select(tmp_path, env).strip().splitlines()[-1]
        assert "2 passed" in last and "deselected" not in last, (env, last)
    for args in (("--runslow",), ("-m", "slow")):
        last = _select(tmp_path, {}, *args).strip().splitlines()[-1]
        assert "passed" in last and "skipped" not in last, (args, last)
    assert "2 passed" in _select(tmp_path, {}, "--runslow").strip().splitlines()[-1]


@pytest.mark.slow  # four pytest runs of two workers each: 7 s; CI, which relies on it, runs it
@needs_xdist
def test_in_two_processes_the_guard_and_the_selection_hold(tmp_path):
    """The workers fail a skip under GRANMD_CI=1 and keep it without; they deselect the slow test,
    and the summary still says so (pytest-xdist's own line does not count the deselected)."""
    (tmp_path / "skips").mkdir()
    _check_failed_skips(_pytest(tmp_path / "skips", "1", TWO))
    _check_kept_skips(_pytest(tmp_path / "skips", None, TWO))
    (tmp_path / "marks").mkdir()
    out = _select(tmp_path / "marks", {}, *TWO)
    assert "1 passed" in out.strip().splitlines()[-1], out
    assert "1 slow test(s) deselected: GRANMD_SLOW=1" in out
    last = _select(tmp_path / "marks", {"GRANMD_CI": "1"}, *TWO).strip().splitlines()[-1]
    assert "2 passed" in last, last
