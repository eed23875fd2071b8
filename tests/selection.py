"""Which tests the README's ``pytest`` runs: every test but those marked ``slow`` (the long
statistical, stability and cross-check runs), which are deselected — not skipped — so the default
selection takes minutes on a 2-core machine. They are selected by ``GRANMD_SLOW=1``, by
``GRANMD_CI=1`` (``.ci/run`` sets both: CI runs every test, and ``tests/ci_guard.py`` fails any
that skips), by ``--runslow``, by a ``-m`` expression naming ``slow``, or by naming the test
(``path::name``) on the command line. Loaded by ``tests/conftest.py``."""

from __future__ import annotations

import os
from pathlib import Path

MARK = "slow"


def pytest_addoption(parser):
    parser.addoption("--runslow", action="store_true", default=False,
                     help="also run the tests marked slow (deselected by default)")


def slow_wanted(config) -> bool:
    """Whether this session selects the tests marked slow."""
    if os.environ.get("GRANMD_SLOW", "") == "1" or os.environ.get("GRANMD_CI", "") == "1":
        return True
    if config.getoption("--runslow"):
        return True
    expr = config.getoption("-m", default="") or ""
    return MARK in expr and f"not {MARK}" not in expr


def _named(item, args) -> bool:
    """True when the command line names this test itself (``file::test``, with or without its
    parameters)."""
    for arg in args:
        path, _, name = arg.partition("::")
        if Path(path).resolve() == item.path and item.nodeid.partition("::")[2].startswith(name):
            return True
    return False


def pytest_collection_modifyitems(config, items):
    if slow_wanted(config):
        return
    args = [a for a in config.args if "::" in a]
    keep, drop = [], []
    for item in items:
        (drop if MARK in item.keywords and not _named(item, args) else keep).append(item)
    if drop:
        config.hook.pytest_deselected(items=drop)
        items[:] = keep
        config._granmd_slow_deselected = len(drop)
        if hasattr(config, "workeroutput"):  # a pytest-xdist worker: tell the controller
            config.workeroutput["granmd_slow_deselected"] = len(drop)


def pytest_terminal_summary(terminalreporter, config):
    n = getattr(config, "_granmd_slow_deselected", 0)
    if n:
        terminalreporter.write_line(f"{n} slow test(s) deselected: GRANMD_SLOW=1 (or --runslow) "
                                    f"runs them; CI does")
