"""Shared helpers for the tests: build scenes from overrides and run them to a file; the CI
guard (`ci_guard`: under GRANMD_CI=1 a skip is a failure)."""

from __future__ import annotations

import pytest

from ci_guard import pytest_make_collect_report, pytest_runtest_makereport  # noqa: F401
from granmd import config
from rows import COLUMNS, wide  # noqa: F401  (re-exported for the tests)

def scene(*overrides, path=None):
    """A validated scene from the defaults and ``section.key=value`` overrides."""
    items = list(overrides) + ([f"output.path='{path}'"] if path else [])
    return config.load_scene(None, items)


def run_scene(sc):
    """Run a scene quietly to its output.path; returns the RunResult."""
    from granmd.run.runner import Run

    return Run(sc, quiet=True, force=True).execute()


@pytest.fixture
def make_scene():
    return scene


@pytest.fixture
def run():
    return run_scene
