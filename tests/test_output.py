"""The output file: H5MD 1.1 layout, histograms, summary, initial.file."""

import subprocess
import sys

import h5py
import numpy as np
import pytest

from granmd.io import layout
from granmd.errors import InputFileError
from granmd.simulation import Simulation
from conftest import scene


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("out")
    toml = d / "s.toml"
    toml.write_text("[run]\nsteps = 300\n[output]\nsteps_per_display = 50\nobservables_every = 2\n")
    out = d / "o.h5"
    r = subprocess.run([sys.executable, "-m", "granmd", "run", str(toml), "-o", str(out)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    return out, r.stdout


@pytest.mark.slow
def test_h5md_layout(short_run):
    out, _ = short_run
    with h5py.File(out, "r") as f:
        assert list(f["h5md"].attrs["version"]) == [1, 1]
        assert f["h5md/creator"].attrs["name"] == "granmd"
        assert "version" in f["h5md/creator"].attrs and "name" in f["h5md/author"].attrs
        box = f[layout.BOX]
        assert box.attrs["dimension"] == 2
        assert [b.decode() if isinstance(b, bytes) else b for b in box.attrs["boundary"]] == ["periodic"] * 2
        np.testing.assert_array_equal(box["edges"][()], [20.0, 20.0])
        for path in (layout.POSITION, layout.VELOCITY):
            g = f[path]
            assert g["value"].shape == (7, 64, 2)  # steps 0, 50, …, 300
            np.testing.assert_array_equal(g["step"][()], np.arange(0, 301, 50))
            np.testing.assert_allclose(g["time"][()], np.arange(0, 301, 50) * 0.001)
            assert g["value"].chunks is not None and g["value"].maxshape[0] is None
        for name in layout.CORE_OBSERVABLES + ("dissipated_work",):
            g = f[layout.observable(name)]
            assert g["value"].shape == (151,)
            np.testing.assert_array_equal(g["step"][()], np.arange(0, 301, 2))
        assert "silo_count" not in f[layout.OBSERVABLES]
        t = f[layout.observable("temperature")]["value"][()]
        ke = f[layout.observable("kinetic_energy")]["value"][()]
        np.testing.assert_allclose(t, ke / 64)
        assert t[0] == pytest.approx(10.0, rel=1e-12)
        v = f[layout.VELOCITY]["value"][0]
        assert np.abs(v.sum(0)).max() < 1e-12
        for name in layout.HISTOGRAM_NAMES:
            h = f[layout.HISTOGRAMS][name]
            assert len(h["edges"]) == len(h["counts"]) + 1
            assert h.attrs["samples"] == 151 * 64
            assert h["counts"][()].sum() + h.attrs["underflow"] + h.attrs["overflow"] == 151 * 64
        width = np.diff(f[layout.HISTOGRAMS]["vx"]["edges"][()])
        np.testing.assert_allclose(width, 2 * 10.0 / 64)  # the seed's bin width 2·KE0/N
        s = f[layout.SUMMARY].attrs
        assert s["status"] == "complete" and s["steps"] == 300
        assert s["density"] == pytest.approx(64 / 400) and s["time"] == pytest.approx(0.3)
        assert f[layout.NEIGHBORS].attrs["builds_interval"] == 30
        assert f[layout.PARAMETERS].attrs["run.steps"] == 300
        assert "[dynamics]" in f[layout.SCENE_TOML][()].decode()


def test_summary_printed(short_run):
    _, stdout = short_run
    for word in ("status      complete", "density N/(Lx·Ly) = 0.16", "steps       300",
                 "final T", "final E", "restitution:"):
        assert word in stdout


def test_initial_file_round_trip(short_run, tmp_path):
    out, _ = short_run
    sc = scene("run.steps=0", f"initial.file='{out}'", f"output.path='{tmp_path / 'b.h5'}'")
    sim = Simulation(sc)
    with h5py.File(out, "r") as f:
        np.testing.assert_array_equal(sim.x, f[layout.POSITION]["value"][-1])
        np.testing.assert_array_equal(sim.v, f[layout.VELOCITY]["value"][-1])
    with pytest.raises(InputFileError, match="needs \\(65, 2\\)"):
        Simulation(scene("system.n_particles=65", f"initial.file='{out}'"))
    with pytest.raises(InputFileError, match="differs from the scene"):
        Simulation(scene("system.lx=21", f"initial.file='{out}'"))


def test_overlapping_initial_file_refused(tmp_path):
    p = tmp_path / "start.h5"
    x = np.array([[5.0, 5.0], [5.5, 5.0], [10.0, 10.0]])
    with h5py.File(p, "w") as f:
        f[layout.POSITION + "/value"] = x[None]
        f[layout.VELOCITY + "/value"] = np.zeros((1, 3, 2))
    with pytest.raises(InputFileError, match="grains 0 and 1\\) 0.5σ apart"):
        Simulation(scene("system.n_particles=3", f"initial.file='{p}'"))


def test_advancing_without_draining_stops_at_a_full_buffer():
    """A caller that does not take the frames gets FRAMES_FULL again, without a step and
    without writing past the buffer."""
    from granmd.engine import Status
    from granmd.simulation import Simulation

    sim = Simulation(scene("output.steps_per_display=1", "system.n_particles=64"), threads=1)
    sim.start()
    sim.take_frames()
    cap = sim.records.fx.shape[0]
    assert sim.advance(10 * cap) == Status.FRAMES_FULL and sim.step == cap
    assert sim.advance(10 * cap) == Status.FRAMES_FULL and sim.step == cap  # no step taken
    step, _, x, _ = sim.take_frames()
    assert len(step) == cap and step[-1] == cap
    assert sim.advance(sim.step + 5) == Status.END and sim.step == cap + 5


@pytest.mark.slow
def test_a_live_file_is_flushed_by_wall_time_too(tmp_path):
    """output.flush_every is 1000 frames, the run writes a frame every 5000 steps: without the
    wall-time flush a reader sees step 0 only for the first 1000 frames. With FLUSH_SECONDS set to
    0.5 s in the running process, frames appear in the file long before that."""
    import time
    from pathlib import Path

    from granmd.io.reader import RunFile

    repo = Path(__file__).resolve().parents[1]
    path = tmp_path / "live.h5"
    start = ("import sys, granmd.run.output as o; o.FLUSH_SECONDS = 0.5; "
             "from granmd.cli import main; sys.exit(main())")
    run = subprocess.Popen([sys.executable, "-c", start, "run", str(repo / "configs/kicks.toml"),
                            "-o", str(path), "-q", "--set", "run.steps=100000000",
                            "--set", "output.steps_per_display=5000",
                            "--set", "output.observables_every=100"], cwd=tmp_path,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        frames, seen = 0, []
        while frames < 3 and run.poll() is None:
            try:
                with RunFile(path) as live:
                    frames = live.n_frames
                    seen.append(frames)
            except InputFileError:  # not yet published, or met mid-flush
                pass
            time.sleep(0.05)
        assert run.poll() is None, run.stderr.read().decode()
        assert 3 <= frames < 1000, seen
    finally:
        run.kill()
        run.wait(timeout=60)
