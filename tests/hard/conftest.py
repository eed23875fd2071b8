"""Slow tests are skipped unless asked for: ``--runslow`` (when this directory is given on the
command line, e.g. ``pytest tests/hard --runslow``), ``GRANMD_SLOW=1``, or a ``-m`` expression that
selects ``slow``. ``scripts/hard_cases.py`` runs every case, the slow ones included."""

import os

import pytest


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False,
                     help="also run the tests marked slow (the long hard cases)")


def _slow_wanted(config) -> bool:
    if os.environ.get("GRANMD_SLOW", "") == "1":
        return True
    try:
        if config.getoption("--runslow"):
            return True
    except ValueError:  # the option is registered only when this conftest is an initial one
        pass
    expr = config.getoption("-m", default="") or ""
    return "slow" in expr and "not slow" not in expr


def pytest_collection_modifyitems(config, items):
    if _slow_wanted(config):
        return
    skip = pytest.mark.skip(reason="slow: run with --runslow, GRANMD_SLOW=1 or scripts/hard_cases.py")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


@pytest.fixture
def workdir(tmp_path):
    return str(tmp_path)
