"""Under ``GRANMD_CI=1`` (set by ``.ci/run``) a skipped test is a failure that names the skip's
reason: CI installs everything every test needs (``.[clients]``, a mount as root) and selects the
slow tests, so a test that skips there would hide a claim CI no longer checks. Without the
variable a skip stays a skip (the README's ``pytest`` without the extras). Loaded by
``tests/conftest.py``; an expected failure (xfail) is left alone.
"""

from __future__ import annotations

import os

import pytest

VARIABLE = "GRANMD_CI"


def _active() -> bool:
    return os.environ.get(VARIABLE, "") == "1"


def _reason(report) -> str:
    longrepr = report.longrepr
    if isinstance(longrepr, tuple) and len(longrepr) == 3:  # (file, line, "Skipped: reason")
        return str(longrepr[2])
    return str(longrepr)


def _fail_a_skip(report) -> None:
    if report.skipped and not hasattr(report, "wasxfail"):
        report.outcome = "failed"
        report.longrepr = f"skipped under {VARIABLE}=1, where every test must run: {_reason(report)}"


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    if _active():
        _fail_a_skip(outcome.get_result())


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    if _active():
        _fail_a_skip(outcome.get_result())
