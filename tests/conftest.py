"""Shared helpers for the tests: build scenes from overrides and run them to a file; small real
runs (one periodic, one silo) run once a session and copied, with or without grain sizes; the CI
guard (`ci_guard`: under GRANMD_CI=1 a skip is a failure); the default selection (`selection`: the
tests marked slow are deselected unless GRANMD_SLOW=1 or GRANMD_CI=1); the two processes
(`parallel`: pytest-xdist's -n 2)."""

from __future__ import annotations

import shutil

import pytest

import parallel
import selection
from ci_guard import pytest_make_collect_report, pytest_runtest_makereport  # noqa: F401
from parallel import pytest_report_header, pytest_testnodedown  # noqa: F401
from selection import pytest_collection_modifyitems, pytest_terminal_summary  # noqa: F401
from granmd import config
from rows import COLUMNS, wide  # noqa: F401  (re-exported for the tests)


def pytest_addoption(parser, pluginmanager):
    selection.pytest_addoption(parser)
    parallel.add_options(parser, pluginmanager)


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


#: The small real runs of :func:`small_runs`: 64 grains, a few frames each.
SMALL_RUNS = {
    "periodic": ("run.steps=500", "output.steps_per_display=100"),
    "silo": ("silo.enabled=true", "system.initial_ke=1", "run.steps=3000",
             "output.steps_per_display=500", "output.observables_every=10"),
}


def run_scenes(specs: dict, where) -> dict:
    """Run each scene of ``specs`` (name → overrides) to ``where/<name>.h5``, each to the end;
    returns name → path."""
    files = {}
    for name, overrides in specs.items():
        files[name] = where / f"{name}.h5"
        result = run_scene(scene(*overrides, path=files[name]))
        assert result.status == "complete", result.message
    return files


@pytest.fixture(scope="session")
def small_runs(tmp_path_factory):
    """The output file of each scene of SMALL_RUNS, run once a session (do not modify them)."""
    return run_scenes(SMALL_RUNS, tmp_path_factory.mktemp("small_runs"))


@pytest.fixture
def sized_run(small_runs, tmp_path):
    """``sized_run(kind, sized=True, name=None, **add_sizes options)``: a copy of the small real
    run ``kind`` in tmp_path; with ``sized``, its grains given two sizes (synthetic.add_sizes:
    1 : 1.4, masses (d/r_c)²). Returns (path, diameters or None, masses or None)."""
    from synthetic import add_sizes

    def make(kind="periodic", sized=True, name=None, **options):
        path = tmp_path / (name or f"{kind}{'_sized' if sized else ''}.h5")
        shutil.copyfile(small_runs[kind], path)
        if not sized:
            return path, None, None
        diameters, masses = add_sizes(path, **options)
        return path, diameters, masses

    return make
