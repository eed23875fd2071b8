"""``granmd render``: a GIF and a dashboard of the right size with content, a file rendered while
another process appends to it, grains drawn at their own diameters (and a file of one size drawn
as before), and bad input.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from PIL import Image

from granmd.analysis.film import GifStream
from granmd.analysis.frame_picture import FramePicture
from granmd.analysis.render import DASHBOARD_PIXELS
from granmd.io.reader import RunFile
from granmd.errors import InputFileError
from synthetic import TWO_SIXTH, real_run, write_run


def _cli(*args):
    from granmd.cli import main

    return CliRunner().invoke(main, [str(a) for a in args])


def _is_drawn(image: Image.Image) -> bool:
    """Not blank: many distinct colours and a spread of values."""
    pixels = np.asarray(image.convert("RGB")).astype(np.int64)
    colours = np.unique(pixels[..., 0] << 16 | pixels[..., 1] << 8 | pixels[..., 2])
    return pixels.std() > 20 and colours.size > 20


def test_gif_of_a_silo_has_every_frame_and_content(tmp_path):
    path = tmp_path / "silo.h5"
    write_run(path, silo=True, frames=6)
    out = tmp_path / "silo.gif"
    result = _cli("render", path, out, "--fps", 10, "--no-progress")
    assert result.exit_code == 0, result.output
    with Image.open(out) as gif:
        assert gif.n_frames == 6
        width, height = gif.size
        assert width % 2 == 0 and height % 2 == 0
        gif.seek(3)
        assert _is_drawn(gif)
        assert gif.info["duration"] == 100


def test_every_and_window_select_frames(tmp_path):
    path = tmp_path / "run.h5"
    write_run(path, frames=10, samples=100, dt=0.01)     # frames at t = 0 … 9.9
    out = tmp_path / "part.gif"
    result = _cli("render", path, out, "--every", 2, "--from", 2.0, "--to", 8.0, "--no-progress")
    assert result.exit_code == 0, result.output
    assert "wrote 3 frames" in result.output        # t = 2.2, 4.4, 6.6 of 2.2, 3.3, … 7.7
    with Image.open(out) as gif:
        assert gif.n_frames == 3


@pytest.mark.slow
def test_dashboard_png_size_and_content(tmp_path):
    for silo in (False, True):
        path = tmp_path / f"run_{silo}.h5"
        write_run(path, silo=silo, haff_tau=None if silo else 1.0)
        out = tmp_path / f"dash_{silo}.png"
        result = _cli("render", path, out, "--dashboard")
        assert result.exit_code == 0, result.output
        with Image.open(out) as png:
            assert png.size == DASHBOARD_PIXELS
            assert _is_drawn(png)


def test_gif_stream_writes_as_it_goes(tmp_path):
    out = tmp_path / "stream.gif"
    rng = np.random.default_rng(1)
    sizes = []
    with GifStream(out, 5) as gif:
        for _ in range(4):
            gif.add(rng.integers(0, 255, (40, 60, 3), dtype=np.uint8))
            gif._fh.flush()
            sizes.append(out.stat().st_size)
    assert all(b > a for a, b in zip(sizes, sizes[1:]))
    with Image.open(out) as back:
        assert back.n_frames == 4 and back.size == (60, 40)


@pytest.mark.slow
def test_real_run_renders_to_gif_and_dashboard(tmp_path):
    path = real_run(tmp_path, "default", "run.steps=2000", "output.steps_per_display=100")
    gif, png = tmp_path / "default.gif", tmp_path / "default.png"
    assert _cli("render", path, gif, "--no-progress").exit_code == 0
    with Image.open(gif) as film:
        assert film.n_frames == 21
        film.seek(20)
        assert _is_drawn(film)
    assert _cli("render", path, png, "--dashboard").exit_code == 0
    with Image.open(png) as dash:
        assert dash.size == DASHBOARD_PIXELS and _is_drawn(dash)


@pytest.mark.slow
def test_render_while_granmd_run_writes_then_is_killed(tmp_path):
    """A long run flushing every two frames is rendered mid-run, then killed: the partial file
    still renders and analyses, with the note that it is partial."""
    repo = Path(__file__).resolve().parents[1]
    path = tmp_path / "live.h5"
    run = subprocess.Popen([sys.executable, "-m", "granmd", "run", str(repo / "configs/kicks.toml"),
                            "-o", str(path), "-q", "--set", "run.steps=100000000",
                            "--set", "output.steps_per_display=5000", "--set", "output.flush_every=2",
                            "--set", "output.observables_every=100"], cwd=repo,
                           stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        frames = 0
        while frames < 6 and time.monotonic() < deadline and run.poll() is None:
            time.sleep(0.2)
            try:
                with RunFile(path) as live:
                    frames = live.n_frames
            except InputFileError:
                pass
        assert frames >= 6, run.stderr.read().decode() if run.poll() is not None else "too slow"
        result = _cli("render", path, tmp_path / "live.gif", "--no-progress")
        assert result.exit_code == 0, result.output
        dash = _cli("render", path, tmp_path / "live.png", "--dashboard")
        assert dash.exit_code == 0, dash.output
        assert run.poll() is None          # the run was still writing throughout
    finally:
        run.kill()
        run.wait(timeout=60)
    killed = _cli("analyze", path)
    assert killed.exit_code == 0, killed.output
    assert "partial file" in killed.output
    assert _cli("render", path, tmp_path / "after.gif", "--no-progress").exit_code == 0


@pytest.mark.slow
def test_no_progress_bar_off_a_terminal(small_runs, tmp_path):
    """stderr to a file or a pipe (a log): no bar, no carriage returns; the line saying what was
    written stays."""
    done = subprocess.run([sys.executable, "-m", "granmd", "render", str(small_runs["periodic"]),
                           str(tmp_path / "film.gif")], capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    assert "\r" not in done.stderr and "frame/s" not in done.stderr, done.stderr
    assert done.stdout.startswith("wrote 6 frames to"), done.stdout


@pytest.mark.parametrize("content", [b"", b"GIF89a not hdf5"])
def test_bad_file_gets_one_line(tmp_path, content):
    bad = tmp_path / "bad.h5"
    bad.write_bytes(content)
    result = _cli("render", bad, tmp_path / "x.gif")
    assert result.exit_code == 2
    assert result.output.strip().splitlines() == [f"granmd: error: {bad}: not an HDF5 file"]
    assert not (tmp_path / "x.gif").exists()
    wrong = _cli("render", bad, tmp_path / "x.png")
    assert wrong.exit_code == 2 and "--dashboard" in wrong.output


# -- grains of several sizes --------------------------------------------------------------------
def _picture(path):
    """The FramePicture of ``path``'s last frame on a fresh figure; (picture, figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots()
    with RunFile(path) as run:
        time_, _, pos, vel = run.frame(run.n_frames - 1)
        picture = FramePicture(ax, run, 1.0)
        picture.update(time_, pos, vel)
    return picture, fig


def _aperture(ax):
    """The red aperture line's x extent and the label under it."""
    from granmd.analysis.frame_picture import APERTURE_COLOUR

    (line,) = [ln for ln in ax.lines if ln.get_color() == APERTURE_COLOUR]
    (label,) = [t for t in ax.texts if t.get_text().startswith("aperture")]
    return np.ptp(line.get_xdata()), label.get_text()


def test_each_grain_is_drawn_at_its_own_diameter(sized_run):
    import matplotlib.pyplot as plt

    path, diameters, _ = sized_run("silo")
    picture, fig = _picture(path)
    # The disks are EllipseCollection ellipses in data units: width = height = diameter.
    radii = picture.disks.get_widths() / 2
    np.testing.assert_array_equal(radii, diameters / 2)
    np.testing.assert_array_equal(picture.disks.get_heights(), diameters)
    assert sorted(set(radii)) == [TWO_SIXTH / 2, 0.7 * TWO_SIXTH]
    # A mixture's aperture D is counted in ⟨d⟩ = 1.2 r_c (half the grains 1.4 r_c).
    width, label = _aperture(picture.ax)
    assert width == pytest.approx(5.0 * 1.2 * TWO_SIXTH, rel=1e-12)
    assert label == "aperture D = 5 ⟨d⟩"
    plt.close(fig)


def test_a_file_of_one_size_is_drawn_as_before(sized_run):
    """Grains of r_c, the aperture D·r_c, the axes padded by r_c: what was drawn before sizes;
    the datasets holding one size (r_c, mass 1) draw the same picture as no datasets."""
    import matplotlib.pyplot as plt

    plain, _, _ = sized_run("silo", sized=False)
    same, _, _ = sized_run("silo", name="one_size.h5", diameters=np.full(64, TWO_SIXTH),
                           masses=np.ones(64))
    pictures = []
    for path in (plain, same):
        picture, fig = _picture(path)
        assert np.all(picture.disks.get_widths() == TWO_SIXTH)
        width, label = _aperture(picture.ax)
        assert width == 5.0 * TWO_SIXTH and label == "aperture D = 5 r_c"
        assert picture.ax.get_xlim() == (-TWO_SIXTH, 20.0 + TWO_SIXTH)
        fig.canvas.draw()
        pictures.append(np.asarray(fig.canvas.buffer_rgba()).copy())
        plt.close(fig)
    np.testing.assert_array_equal(pictures[0], pictures[1])


@pytest.mark.slow
def test_a_mixture_renders_to_gif_and_dashboard(sized_run, tmp_path):
    path, _, _ = sized_run("silo")
    gif, png = tmp_path / "sized.gif", tmp_path / "sized.png"
    result = _cli("render", path, gif, "--no-progress")
    assert result.exit_code == 0, result.output
    with Image.open(gif) as film:
        assert film.n_frames == 7
        film.seek(6)
        assert _is_drawn(film)
    assert _cli("render", path, png, "--dashboard").exit_code == 0
    with Image.open(png) as dash:
        assert dash.size == DASHBOARD_PIXELS and _is_drawn(dash)


def test_sizes_of_the_wrong_length_get_one_line(sized_run, tmp_path):
    path, _, _ = sized_run("periodic", diameters=np.full(65, TWO_SIXTH))
    for out, extra in (("x.gif", ()), ("x.png", ("--dashboard",))):
        result = _cli("render", path, tmp_path / out, *extra)
        assert result.exit_code == 2
        assert result.output.strip().splitlines() == [
            f"granmd: error: {path}: /particles/all/diameter holds 65 value(s); it needs one per "
            f"grain (system.n_particles = 64)"]
        assert not (tmp_path / out).exists()
