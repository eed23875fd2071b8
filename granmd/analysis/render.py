"""Watch a run from its output file, after the run or while it still writes (``granmd render``).

``granmd render FILE OUT.gif|OUT.mp4 [--every K] [--fps F] [--from T] [--to T]`` animates the
stored frames: each grain a disk of its own diameter (r_c for a file of one size) coloured by
speed (colour bar), the box or the silo walls and its aperture, the time and temperature
T = ½⟨|v|²⟩ of the frame in a corner. Frames are read, drawn and written one at a time
(:mod:`granmd.analysis.film` pipes MP4 frames to ffmpeg and appends GIF frames to the file), so
memory stays flat however long the file. MP4 needs ffmpeg (``apt-get install ffmpeg`` or
``conda install -c conda-forge ffmpeg``); without it the film is written as a GIF next to OUT.

``granmd render FILE OUT.png --dashboard`` draws the seed's six live panels on one PNG of
:data:`DASHBOARD_PIXELS`: the last frame, T(t) with the Haff fit, the vx and vy histograms with
their Gaussian fits, the speed histogram with the 2D Maxwell–Boltzmann law, and the silo count
with its flow-rate line (the energy budget for a periodic scene).

The file is opened read-only without locking, so a running ``granmd run`` may keep writing;
what it has flushed is drawn. A partial file from a killed run is drawn with a note.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from granmd.errors import InputFileError

#: Size of the dashboard PNG in pixels (width, height).
DASHBOARD_PIXELS = (1800, 1000)
DPI = 100
FILM_HEIGHT_INCHES = 6.0


def _film_size(lx: float, ly: float) -> tuple[float, float]:
    """Figure size (inches) for a box of aspect Lx/Ly plus a colour bar, even pixel counts."""
    width = min(max(FILM_HEIGHT_INCHES * lx / ly + 1.6, 4.0), 14.0)
    return 2 * round(width * DPI / 2) / DPI, FILM_HEIGHT_INCHES


def _check_out(out: Path, force: bool) -> None:
    if out.exists() and not force:
        raise InputFileError(f"{out}: exists; use --force to overwrite it")
    if not out.parent.is_dir():
        raise InputFileError(f"{out}: directory {out.parent} does not exist")


def _part(out: Path) -> Path:
    """Where ``out`` is written before it is renamed into place (no damaged OUT on failure)."""
    return out.with_name(f".{out.stem}.part{out.suffix}")


def render_film(path: Path, out: Path, every: int = 1, fps: float = 20.0,
                t_from: float | None = None, t_to: float | None = None,
                progress: bool = True) -> tuple[Path, int]:
    """Animate the frames of ``path`` into ``out`` (.gif or .mp4); returns (file, frames)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from tqdm import tqdm

    from granmd.analysis.film import GifStream, Mp4Stream
    from granmd.analysis.frame_picture import FramePicture, film_speed_scale
    from granmd.io.reader import RunFile

    with RunFile(path) as run:
        indices = run.frame_indices(t_from, t_to, every)
        if indices.size == 0:
            raise InputFileError(f"{path}: no frames to render"
                                 + ("" if t_from is None and t_to is None
                                    else f" between t = {t_from} and t = {t_to}"))
        fig = plt.figure(figsize=_film_size(*run.box), dpi=DPI)
        ax = fig.add_subplot()
        picture = FramePicture(ax, run, film_speed_scale(run, indices))
        title = f"{path.name}" + ("  (partial file)" if run.partial else "")
        ax.set_title(title, fontsize="small")
        fig.tight_layout()
        bar = tqdm(total=indices.size, unit="frame", disable=not progress, leave=False)
        part = _part(out)
        stream = Mp4Stream if out.suffix.lower() == ".mp4" else GifStream
        try:
            # Blitting: the axes, walls and colour bar are drawn once; each frame redraws only
            # the disks and the label onto a copy of that background.
            picture.set_animated(True)
            fig.canvas.draw()
            background = fig.canvas.copy_from_bbox(fig.bbox)
            with stream(part, fps) as film:
                for time, _, pos, vel in run.frames(indices):
                    fig.canvas.restore_region(background)
                    picture.update(time, pos, vel)
                    picture.draw_animated()
                    film.add(np.asarray(fig.canvas.buffer_rgba()))
                    bar.update()
            os.replace(part, out)
        finally:
            bar.close()
            plt.close(fig)
            part.unlink(missing_ok=True)
    return out, int(indices.size)


def render_dashboard(path: Path, out: Path, t_from: float | None = None,
                     t_to: float | None = None) -> Path:
    """The six-panel dashboard PNG of ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from granmd.analysis import plots
    from granmd.io.reader import RunFile
    from granmd.analysis.report import analyse_file

    analysis = analyse_file(path, t_from, t_to)
    width, height = DASHBOARD_PIXELS
    fig, axes = plt.subplots(2, 3, figsize=(width / DPI, height / DPI), dpi=DPI)
    with RunFile(path) as run:
        plots.draw_last_frame(axes[0, 0], run, t_to)
        plots.draw_temperature(axes[0, 1], analysis, run, t_from, t_to)
        if run.is_silo and run.has_observable("silo_count"):
            plots.draw_silo(axes[0, 2], analysis, run, t_from, t_to)
        else:
            plots.draw_budget(axes[0, 2], analysis)
        plots.draw_component(axes[1, 0], analysis, "vx")
        plots.draw_component(axes[1, 1], analysis, "vy")
        plots.draw_speed(axes[1, 2], analysis)
        status = "partial file: the run did not finish" if run.partial else run.status
        fig.suptitle(f"{path.name}  ({status}, t = {analysis.result['summary']['time']:.4g}, "
                     f"N = {run.n_particles})")
    fig.tight_layout()
    part = _part(out)
    try:
        fig.savefig(part, dpi=DPI, format="png")
        os.replace(part, out)
    finally:
        plt.close(fig)
        part.unlink(missing_ok=True)
    return out


def render_file(file: Path, out: Path, *, dashboard: bool = False, every: int = 1,
                fps: float = 20.0, t_from: float | None = None, t_to: float | None = None,
                force: bool = False, progress: bool = True, warn=None) -> tuple[Path, int | None]:
    """The film (OUT.gif or OUT.mp4) or, with ``dashboard``, the dashboard (OUT.png) of
    ``file``; returns the file written and its frame count (None for the dashboard). Without
    ffmpeg an MP4 becomes a GIF beside it, which ``warn`` (a callable taking a line; default:
    stderr) is told."""
    file, out = Path(file), Path(out)
    suffix = out.suffix.lower()
    if t_from is not None and t_to is not None and t_to <= t_from:
        raise InputFileError(f"--to {t_to:g} must be later than --from {t_from:g}")
    if dashboard:
        if suffix != ".png":
            raise InputFileError(f"{out}: the dashboard is a PNG; name the output *.png")
        _check_out(out, force)
        return render_dashboard(file, out, t_from, t_to), None
    if suffix not in (".gif", ".mp4"):
        hint = " (add --dashboard for the PNG dashboard)" if suffix == ".png" else ""
        raise InputFileError(f"{out}: a film is OUT.gif or OUT.mp4{hint}")
    if suffix == ".mp4":
        from granmd.analysis.film import ffmpeg_path

        if ffmpeg_path() is None:
            out = out.with_suffix(".gif")
            (warn or _stderr)("granmd: ffmpeg not found (install it with `apt-get install "
                              f"ffmpeg` or `conda install -c conda-forge ffmpeg`); writing {out} "
                              f"instead")
    _check_out(out, force)
    return render_film(file, out, every, fps, t_from, t_to, progress=progress)


def _stderr(line: str) -> None:
    print(line, file=sys.stderr)
