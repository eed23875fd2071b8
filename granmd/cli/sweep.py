"""``granmd sweep``: a thin layer over :func:`granmd.studies.sweep.run_sweep_file`."""

from __future__ import annotations

import sys
from pathlib import Path

import click


@click.command("sweep")
@click.argument("sweep_file", type=click.Path(dir_okay=False))
@click.option("--scheduler", metavar="ADDRESS", default=None,
              help="Run on the Dask scheduler at ADDRESS (e.g. tcp://host:8786, or the file "
                   "of dask scheduler --scheduler-file) instead of a local cluster.")
@click.option("--workers", metavar="N", type=click.IntRange(min=1), default=None,
              help="Worker processes of the local cluster (default: one per core).")
@click.option("--out", "out_dir", metavar="DIR", type=click.Path(file_okay=False, path_type=Path),
              default=None, help="Directory of the point files and tables "
                                 "(default: the sweep file's name, in the current directory).")
def sweep(sweep_file, scheduler, workers, out_dir):
    """Run every point of SWEEP_FILE as one Dask task, then tabulate and fit the results.

    Points whose file is complete are skipped, so running a sweep again only does what is
    missing. At the end the table of every point is printed and written to DIR/sweep.csv; a
    silo sweep over apertures also gets the Beverloo fit across apertures (seeds averaged).
    """
    from granmd.studies.sweep import run_sweep_file

    report = run_sweep_file(sweep_file, out_dir, scheduler=scheduler, workers=workers,
                            echo=click.echo)
    if report.exit_code:
        click.echo(f"granmd: error: {report.failure_line()}", err=True)
        sys.exit(report.exit_code)
