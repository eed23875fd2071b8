"""``granmd export``: GSD read back with the gsd package, MDAnalysis H5MD opened by MDAnalysis.

Positions are compared at float32 precision (GSD stores float32): |Δ| ≤ 2·10⁻⁶·L for L = 20.
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from synthetic import write_run


def _cli(*args):
    from granmd.cli import main

    return CliRunner().invoke(main, [str(a) for a in args])


@pytest.fixture
def run_file(tmp_path):
    path = tmp_path / "run.h5"
    made = write_run(path, frames=7, lx=20.0, ly=12.0)
    return path, made


def test_gsd_export_reads_back_with_the_same_positions_in_a_2d_box(run_file, tmp_path):
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    path, made = run_file
    out = tmp_path / "run.gsd"
    result = _cli("export", path, out)
    assert result.exit_code == 0, result.output
    with gsd_hoomd.open(str(out)) as traj:
        assert len(traj) == 7
        for frame, pos, vel in zip(traj, made["positions"], made["velocities"]):
            assert frame.configuration.dimensions == 2
            assert list(frame.configuration.box) == [20.0, 12.0, 0.0, 0.0, 0.0, 0.0]
            back = frame.particles.position[:, :2] + np.array([10.0, 6.0])
            np.testing.assert_allclose(back, pos, atol=4e-5)
            assert np.all(frame.particles.position[:, 2] == 0.0)
            assert np.all(np.abs(frame.particles.position[:, :2]) <= [10.0, 6.0])
            np.testing.assert_allclose(frame.particles.velocity[:, :2], vel, rtol=1e-6, atol=1e-6)
            assert frame.particles.diameter[0] == pytest.approx(2 ** (1 / 6), rel=1e-6)


def test_export_never_overwrites_without_force(run_file, tmp_path):
    path, _ = run_file
    out = tmp_path / "run.gsd"
    out.write_text("keep me")
    result = _cli("export", path, out)
    assert result.exit_code == 2
    assert "exists; use --force" in result.output
    assert out.read_text() == "keep me"
    assert _cli("export", path, out, "--force").exit_code == 0
    assert out.read_bytes()[:3] != b"kee"
    unknown = _cli("export", path, tmp_path / "run.xyz")
    assert unknown.exit_code == 2 and "unknown export format" in unknown.output
    plain_h5md = _cli("export", path, tmp_path / "run.h5md")
    assert plain_h5md.exit_code == 2 and "--mdanalysis" in plain_h5md.output


def test_mdanalysis_export_layout(run_file, tmp_path):
    import h5py

    path, made = run_file
    out = tmp_path / "run.h5md"
    assert _cli("export", path, out, "--mdanalysis").exit_code == 0
    with h5py.File(out, "r") as h5:
        traj = h5["particles/trajectory"]
        assert traj["box"].attrs["dimension"] == 3
        assert traj["box/edges/value"].shape == (7, 3)
        assert traj["position/value"].shape == (7, 64, 3)
        np.testing.assert_array_equal(traj["position/value"][3, :, :2], made["positions"][3])
        assert np.all(traj["position/value"][:, :, 2] == 0.0)


def test_mdanalysis_opens_the_export(run_file, tmp_path):
    mda = pytest.importorskip("MDAnalysis", reason="MDAnalysis not importable: "
                              "pip install '.[clients]'")
    path, made = run_file
    out = tmp_path / "run.h5md"
    assert _cli("export", path, out, "--mdanalysis").exit_code == 0
    u = mda.Universe.empty(64, trajectory=True).load_new(str(out), format="H5MD",
                                                         convert_units=False)
    assert u.trajectory.n_frames == 7
    u.trajectory[2]
    np.testing.assert_allclose(u.atoms.positions[:, :2], made["positions"][2], atol=1e-5)
    np.testing.assert_allclose(u.dimensions[:2], [20.0, 12.0])


def test_freud_reads_the_gsd_box_as_2d(run_file, tmp_path):
    freud = pytest.importorskip("freud", reason="freud not importable: "
                                "pip install '.[clients]' (freud-analysis)")
    import gsd.hoomd

    path, made = run_file
    out = tmp_path / "run.gsd"
    assert _cli("export", path, out).exit_code == 0
    with gsd.hoomd.open(str(out)) as traj:
        frame = traj[-1]
    box = freud.box.Box.from_box(frame.configuration.box, dimensions=2)
    assert box.is2D and (box.Lx, box.Ly) == (20.0, 12.0)
    # Wrapping into freud's box leaves the exported (already centred) positions unchanged, to a
    # few float32 ulps (1 ulp = 9.5e-7 at |x| = 10).
    np.testing.assert_allclose(box.wrap(frame.particles.position), frame.particles.position,
                               atol=1e-5)
