"""The README's ``pytest`` in two processes: pyproject's addopts ask pytest-xdist (of the
``[test]`` extra) for ``-n 2 --dist loadfile``. Nearly all of the suite's time is single-threaded
(numba compiling each kind of scene's kernel, serial kernels), so two processes use both cores of
a 2-core machine; each test file runs whole in one of them, so a module's fixtures are made once.
The processes share numba's on-disk cache, which granmd reads and writes under a lock
(granmd/jit.py). ``-n 0`` runs the tests in this one process; so does ``-p no:xdist`` or an
environment without pytest-xdist, where the two options are accepted and ignored and the header
says so. Under xdist the workers' count of deselected slow tests reaches the summary. Loaded by
``tests/conftest.py``."""

from __future__ import annotations

import pytest


def add_options(parser, pluginmanager) -> None:
    """Without pytest-xdist, accept (and ignore) the options pyproject's addopts give it (pytest
    keeps lowercase short options such as ``-n`` to ``_addoption``, which xdist uses too)."""
    if pluginmanager.has_plugin("xdist"):
        return
    group = parser.getgroup("granmd", "granmd without pytest-xdist")
    group._addoption("-n", "--numprocesses", dest="numprocesses", default=None,
                    help="ignored: pytest-xdist is not loaded, the tests run in one process")
    group._addoption("--dist", dest="dist", default="no",
                    help="ignored: pytest-xdist is not loaded")


def pytest_report_header(config):
    if not config.pluginmanager.has_plugin("xdist") and config.getoption("numprocesses", None):
        return "pytest-xdist not loaded: the tests run in one process"
    return None


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    """A worker's count of deselected slow tests (tests/selection.py), for the summary."""
    n = getattr(node, "workeroutput", {}).get("granmd_slow_deselected", 0)
    config = node.config
    config._granmd_slow_deselected = max(getattr(config, "_granmd_slow_deselected", 0), n)
