"""``granmd sweep``: the sweep file, points on a LocalCluster and on a hand-started scheduler and
worker, failing points, idempotent re-runs, and the Beverloo fit across apertures.

The scenes are tiny (64 grains, 300 steps, one frame): the tests check what the sweep does with
points and files, not physics. A point's file must equal, dataset for dataset, the file of a
direct run of the same scene (granmd is deterministic on one machine, docs/physics.md), which
shows the grid and [set] values reached the scene and nothing else did.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from granmd.io import layout
from granmd.analysis.beverloo import beverloo
from granmd.config import load_scene
from granmd.errors import InputFileError
from granmd.run.runner import Run
from granmd.studies.sweep import SweepFile
from granmd.studies.sweep.cluster import run_sweep
from granmd.studies.sweep.point import PointOutcome, PointTask, run_point
from granmd.studies.sweep.table import beverloo_fits, points_frame

TINY_SCENE = """\
[silo]
enabled = true
[run]
steps = 300
[output]
steps_per_display = 100000
observables_every = 10
"""

TINY_GRID = """\
base = "tiny.toml"
[set]
"system.initial_ke" = 2.0
[grid]
"silo.aperture" = [3, 4]
"run.seed" = [1, 2]
"""

NAMES = ["aperture-3_seed-1", "aperture-3_seed-2", "aperture-4_seed-1", "aperture-4_seed-2"]


def _sweep_file(directory: Path, text: str, name: str = "sweep.toml") -> Path:
    directory.mkdir(parents=True, exist_ok=True)
    (directory / "tiny.toml").write_text(TINY_SCENE)
    path = directory / name
    path.write_text(text)
    return path


def _datasets(path) -> dict:
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, np.asarray(obj[()]))
                     if isinstance(obj, h5py.Dataset) else None)
    return out


def _assert_same_datasets(a, b):
    da, db = _datasets(a), _datasets(b)
    assert sorted(da) == sorted(db)
    for name in da:
        if name == layout.SCENE_TOML.lstrip("/"):
            continue  # it names output.path, which differs
        np.testing.assert_array_equal(da[name], db[name], err_msg=name)


def _stamps(directory: Path) -> dict:
    return {p.name: (p.stat().st_mtime_ns, p.stat().st_size) for p in directory.glob("*.h5")}


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """The tiny grid run on a LocalCluster of 2 workers, and a direct run of one of its points.

    The direct run also puts the kernel into the on-disk cache the workers then load.
    """
    root = tmp_path_factory.mktemp("local")
    spec = SweepFile.load(_sweep_file(root, TINY_GRID))
    reference = root / "reference.h5"
    scene = load_scene(root / "tiny.toml", ["system.initial_ke=2.0", "silo.aperture=4",
                                            "run.seed=2", f"output.path={str(reference)!r}"])
    assert Run(scene, quiet=True).execute().status == "complete"
    lines = []
    report = run_sweep(spec, root / "out", workers=2, echo=lines.append)
    return root, spec, report, lines, reference


# -- the sweep file ----------------------------------------------------------------------------
def test_grid_is_the_product_of_its_lists_first_key_slowest(tmp_path):
    spec = SweepFile.load(_sweep_file(tmp_path, TINY_GRID))
    assert [p.name for p in spec.points] == NAMES
    assert [p.file_name for p in spec.points][0] == "aperture-3_seed-1.h5"
    assert spec.keys == ["silo.aperture", "run.seed"]
    assert spec.points[3].overrides == ("system.initial_ke=2.0", "silo.aperture=4", "run.seed=2")
    assert spec.base == tmp_path / "tiny.toml"


def test_explicit_points_and_toml_dotted_keys(tmp_path):
    text = ('base = "tiny.toml"\n[set]\nsystem.initial_ke = 2.0\n'
            '[[points]]\nsilo.aperture = 3.5\n'
            '[[points]]\n"silo.aperture" = 4\n"kicks.enabled" = true\n')
    spec = SweepFile.load(_sweep_file(tmp_path, text))
    assert [p.name for p in spec.points] == ["aperture-3.5", "aperture-4_enabled-true"]
    assert spec.points[1].overrides == ("system.initial_ke=2.0", "silo.aperture=4",
                                        "kicks.enabled=true")


def test_same_bare_key_in_two_sections_names_files_by_the_full_key(tmp_path):
    text = 'base = "tiny.toml"\n[grid]\n"silo.enabled" = [true]\n"kicks.enabled" = [false, true]\n'
    spec = SweepFile.load(_sweep_file(tmp_path, text))
    assert [p.name for p in spec.points] == ["silo.enabled-true_kicks.enabled-false",
                                             "silo.enabled-true_kicks.enabled-true"]


@pytest.mark.parametrize("text, message", [
    ('[grid]\n"silo.aperture" = [3]\n', "'base' must name the base scene file"),
    ('base = "nope.toml"\n[grid]\n"silo.aperture" = [3]\n', "no such scene file"),
    ('base = "tiny.toml"\n', "give either a [grid] of lists or a list of [[points]], none"),
    ('base = "tiny.toml"\n[grid]\n"silo.aperture" = [3]\n[[points]]\n"run.seed" = 1\n', "not both"),
    ('base = "tiny.toml"\n[grid]\n"silo.apperture" = [3]\n', "did you mean 'silo.aperture'"),
    ('base = "tiny.toml"\n[grid]\n"silo.aperture" = 3\n', "must be a non-empty list"),
    ('base = "tiny.toml"\n[grid]\n"silo.aperture" = []\n', "must be a non-empty list"),
    ('base = "tiny.toml"\n[grid]\n"output.path" = ["a.h5"]\n', "is set by the sweep"),
    ('base = "tiny.toml"\n[set]\n"run.seed" = 1\n[grid]\n"run.seed" = [1, 2]\n',
     "'run.seed' is both in [set] and in the points"),
    ('base = "tiny.toml"\n[grid]\n"run.seed" = [1, 1]\n', "two points have the same values"),
    ('base = "tiny.toml"\nbasis = 1\n[grid]\n"run.seed" = [1]\n', "unknown entry 'basis'"),
    ('base = "tiny.toml"\n[grid\n', "not valid TOML"),
])
def test_sweep_file_errors_are_one_line(tmp_path, text, message):
    with pytest.raises(InputFileError) as err:
        SweepFile.load(_sweep_file(tmp_path, text))
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_cli_refuses_a_bad_sweep_file_before_starting_a_cluster(tmp_path):
    from granmd.cli import main

    path = _sweep_file(tmp_path, 'base = "tiny.toml"\n[grid]\n"silo.aperture" = 3\n')
    result = CliRunner().invoke(main, ["sweep", str(path), "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    assert result.output.startswith("granmd: error: ") and result.output.count("\n") == 1
    assert not (tmp_path / "out").exists()


# -- running on Dask -----------------------------------------------------------------------------
@pytest.mark.slow
def test_local_cluster_of_two_workers_runs_every_point(local_sweep):
    root, spec, report, lines, reference = local_sweep
    out = root / "out"
    assert [o.name for o in report.outcomes] == NAMES
    assert all(o.action == "ran" and o.status == "complete" and o.ok for o in report.outcomes)
    assert report.exit_code == 0
    # One kind of scene (the grid varies numbers only): compiled, or found cached, once, here,
    # before the points fan out.
    first = lines.index("compiling the kernels of the sweep's kinds of scene first (the workers "
                        "load them from the cache):")
    kinds = [ln for ln in lines[first + 1:] if ln.startswith("  the step kernel")]
    assert len(kinds) == 1 and "(lj, damping, gravity, walls, refeed; closed box, serial)" in kinds[0]
    assert lines[first + 2].startswith("sweep ")
    # Each point ran in a worker process, not in the client.
    assert all(not o.worker.endswith(f":{os.getpid()}") for o in report.outcomes)
    assert sorted(_stamps(out)) == sorted(f"{n}.h5" for n in NAMES)
    _assert_same_datasets(out / "aperture-4_seed-2.h5", reference)
    with h5py.File(out / "aperture-3_seed-1.h5", "r") as f:
        assert f[layout.PARAMETERS].attrs["silo.aperture"] == 3.0
        assert f[layout.PARAMETERS].attrs["run.seed"] == 1
    # Progress: one line per point, numbered.
    progress = [line for line in lines if line.startswith("[")]
    assert sorted(line.split()[1] for line in progress) == NAMES
    assert {line.split("]")[0] for line in progress} == {"[1/4", "[2/4", "[3/4", "[4/4"}
    # The table: grid values first, then the analysed results of granmd analyze --json.
    table = report.table
    assert list(table.columns[:2]) == ["silo.aperture", "run.seed"]
    assert table["silo.aperture"].tolist() == [3, 3, 4, 4]
    assert table["summary.steps"].tolist() == [300] * 4
    assert {"silo.flow_rate", "silo.drained", "velocity.vx.sigma"} <= set(table.columns)
    csv = (out / "sweep.csv").read_text().splitlines()
    assert csv[0].startswith("silo.aperture,run.seed,file,action,status") and len(csv) == 5
    # Two apertures: the Beverloo group is there, its fits are not (they need 3 and 4).
    (group,) = report.fits
    assert group.table["seeds"].tolist() == [2, 2] and group.fit["C"] is None


@pytest.mark.slow
def test_rerunning_a_finished_sweep_does_no_work(local_sweep, monkeypatch):
    """Nothing to run: the finished points are read in this process, no cluster is started and
    no kernel compiled or loaded."""
    from granmd.studies.sweep import cluster

    def no_cluster(*args):
        raise AssertionError("a cluster was started for a finished sweep")

    root, spec, report, _, _ = local_sweep
    out = root / "out"
    before = _stamps(out)
    monkeypatch.setattr(cluster, "_Cluster", no_cluster)
    monkeypatch.setattr(cluster, "_compile_first", no_cluster)
    lines = []
    again = run_sweep(spec, out, workers=2, echo=lines.append)
    assert [o.action for o in again.outcomes] == ["skipped"] * 4
    assert all(o.worker.endswith(f":{os.getpid()}") for o in again.outcomes)
    assert lines[0].endswith(": 4 of 4 point(s) need no run; read here")
    assert _stamps(out) == before
    flow = "silo.flow_rate"
    assert again.table[flow].tolist() == report.table[flow].tolist()


@pytest.mark.slow
def test_a_paused_file_is_resumed_and_the_others_are_skipped(local_sweep, tmp_path):
    root, spec, _, _, reference = local_sweep
    out = tmp_path / "out"
    out.mkdir()
    for name in NAMES[:3]:
        (out / f"{name}.h5").write_bytes((root / "out" / f"{name}.h5").read_bytes())
    # The last point stopped by a wall-time limit, as a preempted job leaves it.
    path = out / f"{NAMES[3]}.h5"
    scene = load_scene(root / "tiny.toml", ["system.initial_ke=2.0", "silo.aperture=4",
                                            "run.seed=2", f"output.path={str(path)!r}"])
    paused = Run(scene, quiet=True, max_wall=1e-9).execute()
    assert paused.status == "paused" and paused.summary["steps"] < 300
    before = _stamps(out)
    again = run_sweep(spec, out, workers=1, echo=lambda line: None)
    assert [o.action for o in again.outcomes] == ["skipped"] * 3 + ["resumed"]
    assert again.outcomes[3].status == "complete"
    after = _stamps(out)
    assert {k for k in before if before[k] != after[k]} == {"aperture-4_seed-2.h5"}
    _assert_same_datasets(out / "aperture-4_seed-2.h5", reference)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _stop(proc: subprocess.Popen) -> None:
    """Stop a process started in its own session, and its children, by its PID."""
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)


@pytest.mark.slow
def test_same_grid_on_a_hand_started_dask_scheduler_and_worker(local_sweep, tmp_path):
    from distributed import Client

    from granmd.cli import main

    root, _, report, _, _ = local_sweep
    address = f"tcp://127.0.0.1:{_free_port()}"
    logs = {name: open(tmp_path / f"{name}.log", "w") for name in ("scheduler", "worker")}
    common = dict(cwd=tmp_path, start_new_session=True, stderr=subprocess.STDOUT)
    scheduler = subprocess.Popen(
        [sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1",
         "--port", address.rsplit(":", 1)[1], "--no-dashboard",
         "--scheduler-file", str(tmp_path / "scheduler.json")], stdout=logs["scheduler"], **common)
    worker = None
    try:
        worker = subprocess.Popen(
            [sys.executable, "-m", "dask", "worker", address, "--nthreads", "1", "--nworkers", "1",
             "--no-dashboard", "--local-directory", str(tmp_path / "dask-worker")],
            stdout=logs["worker"], **common)
        deadline = time.monotonic() + 60
        while True:  # the scheduler needs a moment to listen
            try:
                with Client(address, timeout="5s") as client:
                    client.wait_for_workers(1, timeout=60)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        path = _sweep_file(tmp_path, TINY_GRID)
        result = CliRunner().invoke(main, ["sweep", str(path), "--scheduler", address,
                                           "--out", str(tmp_path / "out")])
        assert result.exit_code == 0, result.output
        assert f"on the scheduler at {address} (1 worker(s) attached now)" in result.output
        for name in NAMES:
            _assert_same_datasets(tmp_path / "out" / f"{name}.h5", root / "out" / f"{name}.h5")
        # The scheduler file names the same scheduler; everything is done, so all is skipped.
        again = CliRunner().invoke(main, ["sweep", str(path), "--scheduler",
                                          str(tmp_path / "scheduler.json"),
                                          "--out", str(tmp_path / "out")])
        assert again.exit_code == 0, again.output
        assert again.output.count("skipped (complete)") == 4
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                _stop(proc)
        for log in logs.values():
            log.close()
    assert scheduler.poll() is not None and worker.poll() is not None


def test_unreachable_scheduler_is_one_line(tmp_path, monkeypatch):
    from granmd.studies.sweep import cluster as sweep_cluster
    from granmd.cli import main

    monkeypatch.setattr(sweep_cluster, "CONNECT_TIMEOUT", "1s")

    path = _sweep_file(tmp_path, TINY_GRID)
    address = f"tcp://127.0.0.1:{_free_port()}"
    result = CliRunner().invoke(main, ["sweep", str(path), "--scheduler", address,
                                       "--out", str(tmp_path / "out")])
    assert result.exit_code == 2
    assert result.output.startswith(f"granmd: error: --scheduler {address}: cannot connect")
    assert result.output.count("\n") == 1


@pytest.mark.slow
def test_failing_points_are_reported_and_the_others_finish(tmp_path, local_sweep):
    import pandas as pd

    from granmd.cli import main

    # One good point, one that does not validate, one that faults at run time: grains with
    # KE 10⁴ (speed ≈ 141) and dt = 0.01 cross the 20σ box in one step (the resolution check,
    # which would refuse that dt before the run, is off for it).
    text = ('base = "tiny.toml"\n'
            '[[points]]\n"silo.aperture" = 3\n"system.initial_ke" = 2.0\n'
            '[[points]]\n"silo.aperture" = 100\n"system.initial_ke" = 2.0\n'
            '[[points]]\n"silo.aperture" = 4\n"system.initial_ke" = 1e4\n'
            '"dynamics.dt" = 0.01\n"dynamics.damping" = 1.0\n"guards.collision_resolution" = 0.0\n')
    path = _sweep_file(tmp_path, text)
    out = tmp_path / "out"
    good, invalid, fault = ("aperture-3_initial_ke-2", "aperture-100_initial_ke-2",
                            "aperture-4_initial_ke-10000_dt-0.01_damping-1_collision_resolution-0")
    result = CliRunner().invoke(main, ["sweep", str(path), "--workers", "2", "--out", str(out)])
    assert result.exit_code == 3, result.output  # the worst of the points: a runtime fault
    lines = result.output.splitlines()
    assert [line for line in lines if line.startswith(f"{invalid}: invalid point: ")
            and "silo.aperture = 100 grain diameters" in line]
    (faulted,) = [line for line in lines if line.startswith("[") and fault in line]
    assert "failed (fault)" in faulted and "grain outside the box" in faulted
    assert lines[-1] == (f"granmd: error: 2 of 3 points failed ({invalid}, {fault}); "
                         f"their errors are above and in the table")
    table = pd.read_csv(out / "sweep.csv")
    assert table["action"].tolist() == ["ran", "invalid", "failed"]
    assert table["status"].fillna("").tolist() == ["complete", "", "fault"]
    assert "silo.aperture = 100 grain diameters" in table["error"][1]
    _assert_same_datasets(out / f"{good}.h5", root_file(local_sweep, "aperture-3_seed-1"))
    assert not (out / f"{invalid}.h5").exists()
    # The faulted file is kept and not run again: the same scene faults the same way.
    before = _stamps(out)
    again = CliRunner().invoke(main, ["sweep", str(path), "--workers", "1", "--out", str(out)])
    assert again.exit_code == 3
    assert "resuming would repeat it: run stopped at step 1" in again.output
    assert _stamps(out) == before


def root_file(local_sweep, name: str) -> Path:
    return local_sweep[0] / "out" / f"{name}.h5"


# -- one point, in this process ----------------------------------------------------------------
@pytest.mark.slow
def test_a_file_of_another_scene_is_reported_and_left_alone(local_sweep, tmp_path):
    path = tmp_path / "aperture-3_seed-1.h5"
    path.write_bytes(root_file(local_sweep, "aperture-3_seed-1").read_bytes())
    scene = load_scene(local_sweep[0] / "tiny.toml", ["system.initial_ke=2.0", "silo.aperture=3",
                                                      "run.seed=1", "dynamics.dt=0.0005",
                                                      f"output.path={str(path)!r}"])
    before = path.stat().st_mtime_ns
    out = run_point(PointTask("aperture-3_seed-1", str(path), scene))
    assert out.action == "failed" and out.exit_code == 2
    assert "was written by another scene: dynamics.dt = 0.001 in the file, 0.0005 here" in out.error
    assert path.stat().st_mtime_ns == before


@pytest.mark.slow
def test_a_foreign_file_at_a_point_path_is_reported_and_left_alone(local_sweep, tmp_path):
    path = tmp_path / "aperture-3_seed-1.h5"
    path.write_text("not a granmd file")
    scene = load_scene(local_sweep[0] / "tiny.toml", [f"output.path={str(path)!r}"])
    out = run_point(PointTask("aperture-3_seed-1", str(path), scene))
    assert out.action == "failed" and "cannot be opened as HDF5" in out.error
    assert path.read_text() == "not a granmd file"


# -- the Beverloo fit across a sweep -------------------------------------------------------------
class _P:
    def __init__(self, aperture, seed):
        self.values = {"silo.aperture": aperture, "run.seed": seed}
        self.file_name = f"aperture-{aperture}_seed-{seed}.h5"


def test_beverloo_across_apertures_averages_seeds_with_errors_from_their_spread():
    # Exact W = C(D − k)^(3/2) with C = 0.9, k = 1.2, each seed off by a known ±δ: the means are
    # exact, so the fit must return C and k to fit precision, and the errors are δ-spreads.
    c, k = 0.9, 1.2
    apertures = [3, 4, 5, 6, 8]
    offsets = {1: -0.1, 2: 0.0, 3: 0.1}
    points, outcomes = [], []
    for d in apertures:
        for seed, off in offsets.items():
            points.append(_P(d, seed))
            w = float(beverloo(d, c, k)) * (1 + off)
            outcomes.append(PointOutcome(f"{d}-{seed}", "", "ran", "complete", result={
                "summary": {"steps": 1}, "silo": {"flow_rate": w, "flow_rate_err": 0.01}}))
    points.append(_P(10, 1))  # a failed point takes no part
    outcomes.append(PointOutcome("10-1", "", "failed", "fault", error="x", exit_code=3))
    frame = points_frame(["silo.aperture", "run.seed"], points, outcomes)
    (group,) = beverloo_fits(frame, ["silo.aperture", "run.seed"])
    assert group.group == {}
    assert group.table["aperture"].tolist() == apertures
    assert group.table["seeds"].tolist() == [3] * 5
    exact = np.array([beverloo(d, c, k) for d in apertures])
    np.testing.assert_allclose(group.table["flow_rate"], exact, rtol=1e-12)
    # std of (−0.1, 0, 0.1)·W is 0.1·W; over √3 for the standard error of the mean.
    np.testing.assert_allclose(group.table["flow_rate_err"], 0.1 * exact / np.sqrt(3), rtol=1e-12)
    assert group.fit["C"] == pytest.approx(c, rel=1e-6)
    assert group.fit["k"] == pytest.approx(k, rel=1e-6)
    assert group.fit["beta"] == pytest.approx(1.5, rel=1e-6)


def test_beverloo_groups_by_the_other_grid_keys():
    points, outcomes = [], []
    for gamma, c in ((10.0, 0.5), (100.0, 0.9)):
        for d in (3, 4, 5):
            p = _P(d, 1)
            p.values["dynamics.damping"] = gamma
            points.append(p)
            outcomes.append(PointOutcome("", "", "ran", "complete", result={
                "silo": {"flow_rate": float(beverloo(d, c, 1.0)), "flow_rate_err": 0.01}}))
    keys = ["silo.aperture", "run.seed", "dynamics.damping"]
    groups = beverloo_fits(points_frame(keys, points, outcomes), keys)
    assert [g.group for g in groups] == [{"dynamics.damping": 10.0}, {"dynamics.damping": 100.0}]
    assert [g.fit["C"] for g in groups] == [pytest.approx(0.5, rel=1e-6),
                                            pytest.approx(0.9, rel=1e-6)]
    assert groups[0].table["seeds"].tolist() == [1, 1, 1]


def test_beverloo_over_points_of_several_sizes_says_what_d_is_counted_in():
    """Points whose analysis has ``summary.sizes`` (grains of several sizes) fit D in ⟨d⟩, and the
    fit says so (printed and in beverloo.json); points of one size get no note."""
    from granmd.studies.sweep.table import beverloo_text

    keys = ["silo.aperture", "run.seed"]

    def groups(sizes):
        points, outcomes = [], []
        for d in (3, 4, 5):
            points.append(_P(d, 1))
            summary = {"steps": 1} if sizes is None else {"steps": 1, "sizes": sizes(d)}
            outcomes.append(PointOutcome("", "", "ran", "complete", result={
                "summary": summary, "silo": {"flow_rate": float(beverloo(d, 0.9, 1.0)),
                                             "flow_rate_err": 0.01}}))
        (group,) = beverloo_fits(points_frame(keys, points, outcomes), keys)
        return group

    assert "notes" not in groups(None).fit
    mixture = groups(lambda d: {"sizes": 2, "diameter_mean": 1.2})
    assert mixture.fit["notes"] == ["the grains are of several sizes: the apertures D and k are "
                                    "counted in number-mean diameters ⟨d⟩"]
    assert "  note: the grains are of several sizes" in beverloo_text(mixture)
    assert mixture.as_dict()["beverloo"]["notes"] == mixture.fit["notes"]
    varied = groups(lambda d: {"sizes": 2, "diameter_mean": 1.0 + 0.1 * d})
    assert varied.fit["notes"][1] == ("the unit of D differs between the runs (1.3 … 1.5 σ): "
                                      "each D is in its own run's grain diameters")


def test_clogging_across_apertures_pools_the_avalanches_of_the_seeds_and_fits_dc():
    """Two seeds an aperture, each with its avalanches' count, mean and spread: the pooled ⟨s⟩
    is the mean of their union and its error the union's std/√n — checked against the union of
    explicit size lists; means on A(D_c − D)^(−γ) give D_c and γ back (to 1e-4: the pooling
    shifts each mean by nothing, but the errors weight the fit)."""
    from granmd.studies.sweep.table import clogging_fits, clogging_text

    rng = np.random.default_rng(5)
    apertures = [2.0, 2.25, 2.5, 2.75, 3.0]
    points, outcomes, union = [], [], {}
    for d in apertures:
        target = 3.0 * (3.5 - d) ** -2.0
        for seed in (1, 2):
            s = rng.geometric(1.0 / target, 40 + 10 * seed).astype(float)
            s *= target / s.mean() if seed == 1 else 1.0  # seed 1 exactly on the curve
            union.setdefault(d, []).append(s)
            points.append(_P(d, seed))
            outcomes.append(PointOutcome("", "", "ran", "complete", result={
                "silo": {"flow_rate": 1.0, "flow_rate_err": 0.1},
                "clogging": {"avalanches": s.size, "mean_size": float(s.mean()),
                             "mean_size_err": float(s.std(ddof=1) / np.sqrt(s.size)),
                             "size_std": float(s.std(ddof=1)), "clogs": s.size + 1}}))
    keys = ["silo.aperture", "run.seed"]
    (group,) = clogging_fits(points_frame(keys, points, outcomes), keys)
    for row in group.table.to_dict(orient="records"):
        s = np.concatenate(union[row["aperture"]])
        assert row["avalanches"] == s.size and row["seeds"] == 2
        assert row["mean_size"] == pytest.approx(s.mean(), rel=1e-12)
        assert row["mean_size_err"] == pytest.approx(s.std(ddof=1) / np.sqrt(s.size), rel=1e-12)
    assert group.fit["d_c"] > 3.0 and group.fit["gamma"] > 0
    assert "⟨s⟩ = A(D_c − D)^(−γ): D_c" in clogging_text(group)
    # exact means (one seed each): the fit returns D_c and γ
    exact = [PointOutcome("", "", "ran", "complete", result={"clogging": {
        "avalanches": 50, "mean_size": 3.0 * (3.5 - d) ** -2.0, "size_std": 1.0,
        "mean_size_err": 0.05 * 3.0 * (3.5 - d) ** -2.0}}) for d in apertures]
    (group,) = clogging_fits(points_frame(keys, [_P(d, 1) for d in apertures], exact), keys)
    assert group.fit["d_c"] == pytest.approx(3.5, rel=1e-4)
    assert group.fit["gamma"] == pytest.approx(2.0, rel=1e-4)
