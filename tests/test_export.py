"""``granmd export``: GSD read back with the gsd package, MDAnalysis H5MD opened by MDAnalysis.

Positions are compared at float32 precision (GSD stores float32): |Δ| ≤ 2·10⁻⁶·L for L = 20.
Grain sizes (a real run given two sizes, 1 : 1.4, masses (d/r_c)²): GSD's float32 diameter and
mass equal the file's rounded to float32; the MDAnalysis H5MD file holds them as float64, exactly.
"""

from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from granmd.io.reader import RunFile
from synthetic import TWO_SIXTH, write_run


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


@pytest.mark.slow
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


# -- grains of several sizes --------------------------------------------------------------------
@pytest.mark.slow
def test_gsd_frames_carry_each_grains_diameter_and_mass(sized_run, tmp_path):
    gsd_hoomd = pytest.importorskip("gsd.hoomd")
    path, diameters, masses = sized_run("periodic")
    out = tmp_path / "sized.gsd"
    assert _cli("export", path, out).exit_code == 0
    with RunFile(path) as run:
        frames = run.n_frames
    with gsd_hoomd.open(str(out)) as traj:
        assert len(traj) == frames
        for frame in traj:
            np.testing.assert_array_equal(frame.particles.diameter, diameters.astype(np.float32))
            np.testing.assert_array_equal(frame.particles.mass, masses.astype(np.float32))
    assert set(np.unique(diameters)) == {TWO_SIXTH, 1.4 * TWO_SIXTH}


def test_mdanalysis_export_holds_mass_and_diameter_and_a_layer_of_the_largest_grain(sized_run,
                                                                                   tmp_path):
    import h5py

    path, diameters, masses = sized_run("silo")
    out = tmp_path / "sized.h5md"
    assert _cli("export", path, out, "--mdanalysis").exit_code == 0
    with h5py.File(out, "r") as h5:
        traj = h5["particles/trajectory"]
        np.testing.assert_array_equal(traj["mass"][()], masses)
        np.testing.assert_array_equal(traj["diameter"][()], diameters)
        assert np.all(traj["box/edges/value"][:, 2] == 1.4 * TWO_SIXTH)


def test_mdanalysis_reads_the_masses_and_radii_back(sized_run, tmp_path):
    mda = pytest.importorskip("MDAnalysis", reason="MDAnalysis not importable: "
                              "pip install '.[clients]'")
    path, diameters, masses = sized_run("periodic")
    gsd_out, h5md_out = tmp_path / "sized.gsd", tmp_path / "sized.h5md"
    assert _cli("export", path, gsd_out).exit_code == 0
    assert _cli("export", path, h5md_out, "--mdanalysis").exit_code == 0
    # MDAnalysis reads the GSD file whole: topology (masses, radii = d/2) and frames.
    u = mda.Universe(str(gsd_out))
    np.testing.assert_allclose(u.atoms.masses, masses, rtol=1e-7)
    np.testing.assert_allclose(u.atoms.radii, diameters / 2, rtol=1e-7)
    # Its H5MD reader reads coordinates only: the GSD export is the H5MD file's topology.
    with RunFile(path) as run:
        _, _, pos, _ = run.frame(2)
    both = mda.Universe(str(gsd_out), str(h5md_out), format="H5MD", convert_units=False)
    assert both.trajectory.n_frames == u.trajectory.n_frames
    both.trajectory[2]
    np.testing.assert_allclose(both.atoms.positions[:, :2], pos, atol=1e-5)
    np.testing.assert_allclose(both.atoms.masses, masses, rtol=1e-7)
    # Or from the H5MD file's own datasets.
    import h5py

    alone = mda.Universe.empty(len(masses), trajectory=True).load_new(
        str(h5md_out), format="H5MD", convert_units=False)
    with h5py.File(h5md_out, "r") as h5:
        alone.add_TopologyAttr("masses", h5["particles/trajectory/mass"][()])
        alone.add_TopologyAttr("radii", h5["particles/trajectory/diameter"][()] / 2)
    np.testing.assert_array_equal(alone.atoms.masses, masses)
    np.testing.assert_allclose(alone.atoms.radii, diameters / 2, rtol=1e-6)


def test_a_file_of_one_size_exports_r_c_unit_masses_and_an_r_c_layer(run_file, tmp_path):
    import gsd.hoomd
    import h5py

    path, _ = run_file
    assert _cli("export", path, tmp_path / "one.gsd").exit_code == 0
    assert _cli("export", path, tmp_path / "one.h5md", "--mdanalysis").exit_code == 0
    with gsd.hoomd.open(str(tmp_path / "one.gsd")) as traj:
        for frame in traj:
            assert np.all(frame.particles.diameter == np.float32(TWO_SIXTH))
            assert np.all(frame.particles.mass == 1.0)
    with h5py.File(tmp_path / "one.h5md", "r") as h5:
        traj = h5["particles/trajectory"]
        assert np.all(traj["box/edges/value"][()] == [20.0, 12.0, TWO_SIXTH])
        assert np.all(traj["diameter"][()] == TWO_SIXTH) and np.all(traj["mass"][()] == 1.0)


@pytest.mark.parametrize("bad,says", [
    (dict(diameters=np.full(63, TWO_SIXTH)), "/particles/all/diameter holds 63 value(s); it needs "
                                              "one per grain (system.n_particles = 64)"),
    (dict(masses=np.r_[np.ones(63), -1.0]), "/particles/all/mass holds 1 value(s) that are not "
                                            "positive finite numbers (grain 63: -1.0)"),
])
def test_bad_sizes_get_one_line_and_no_export(sized_run, tmp_path, bad, says):
    path, _, _ = sized_run("periodic", **bad)
    for args in (("x.gsd",), ("x.h5md", "--mdanalysis")):
        result = _cli("export", path, tmp_path / args[0], *args[1:])
        assert result.exit_code == 2
        assert result.output.strip().splitlines() == [f"granmd: error: {path}: {says}"]
        assert not (tmp_path / args[0]).exists()
