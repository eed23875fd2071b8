"""``granmd render``: a thin layer over :func:`granmd.analysis.render.render_file`."""

from __future__ import annotations

import sys
from pathlib import Path

import click


@click.command("render")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.argument("out", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--dashboard", is_flag=True, help="Write the six-panel dashboard to OUT.png.")
@click.option("--every", metavar="K", type=click.IntRange(min=1), default=1, show_default=True,
              help="Use every K-th stored frame.")
@click.option("--fps", metavar="F", type=click.FloatRange(min=0.1, max=100.0), default=20.0,
              show_default=True, help="Frames per second of the film.")
@click.option("--from", "t_from", metavar="T", type=float, default=None, help="Start at time T.")
@click.option("--to", "t_to", metavar="T", type=float, default=None, help="End at time T.")
@click.option("--force", is_flag=True, help="Overwrite OUT if it exists.")
@click.option("--no-progress", is_flag=True,
              help="No progress bar (there is none when stderr is not a terminal).")
def render(file, out, dashboard, every, fps, t_from, t_to, force, no_progress):
    """Animate FILE into OUT.gif or OUT.mp4, or draw its dashboard into OUT.png (--dashboard)."""
    from granmd.analysis.render import render_file

    written, frames = render_file(file, out, dashboard=dashboard, every=every, fps=fps,
                                  t_from=t_from, t_to=t_to, force=force,
                                  progress=not no_progress and sys.stderr.isatty(),
                                  warn=lambda line: click.echo(line, err=True))
    click.echo(f"wrote {written}" if frames is None else f"wrote {frames} frames to {written}")
