"""``granmd export``: a thin layer over :func:`granmd.io.export.export_file`."""

from __future__ import annotations

from pathlib import Path

import click


@click.command("export")
@click.argument("file", type=click.Path(dir_okay=False, path_type=Path))
@click.argument("out", type=click.Path(dir_okay=False, path_type=Path))
@click.option("--mdanalysis", is_flag=True,
              help="Write OUT.h5md in the H5MD variant MDAnalysis reads (3D box, z = 0).")
@click.option("--force", is_flag=True, help="Overwrite OUT if it exists.")
def export(file, out, mdanalysis, force):
    """Export the frames of a granmd output FILE to OUT.gsd (OVITO, freud, HOOMD) or, with
    --mdanalysis, to OUT.h5md (MDAnalysis)."""
    from granmd.io.export import export_file

    frames, partial = export_file(file, out, mdanalysis, force)
    note = " (partial file: the run did not finish)" if partial else ""
    click.echo(f"wrote {frames} frames to {out}{note}")
