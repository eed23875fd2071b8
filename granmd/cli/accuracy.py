"""``granmd accuracy``: a thin layer over :class:`granmd.studies.accuracy.AccuracyStudy`."""

from __future__ import annotations

import json
import sys

import click


@click.command("accuracy")
@click.argument("scene_file", type=click.Path(dir_okay=False))
@click.option("--tol", default=0.01, show_default=True, metavar="X", type=float,
              help="Tolerance on each relative error (and on the position error in σ).")
@click.option("--horizon", default=10.0, show_default=True, metavar="T", type=float,
              help="Simulated time of every run (τ).")
@click.option("--repeats", default=3, show_default=True, metavar="K", type=int,
              help="Timed runs per setting (cost = their median).")
@click.option("--dt-only", is_flag=True, help="Skip the neighbour-list grid (dt sweep only).")
@click.option("--set", "overrides", multiple=True, metavar="SECTION.KEY=VALUE",
              help="Override a scene key (repeatable).")
@click.option("--plots", "plots_dir", metavar="DIR", type=click.Path(file_okay=False),
              help="Write accuracy.png (error against cost, Pareto fronts) into DIR.")
@click.option("--json", "as_json", is_flag=True, help="Print the results as JSON.")
def accuracy(scene_file, tol, horizon, repeats, dt_only, overrides, plots_dir, as_json):
    """Show what accuracy costs in time for SCENE_FILE and recommend the cheapest dt and
    neighbour-list settings whose errors are below --tol."""
    from granmd.config import load_scene
    from granmd.studies.accuracy import AccuracyStudy, write_plot

    scene = load_scene(scene_file, list(overrides))
    quiet = as_json or not sys.stderr.isatty()
    study = AccuracyStudy(horizon=horizon, tol=tol, repeats=repeats, neighbors=not dt_only,
                          progress=None if quiet else
                          (lambda text: click.echo(f"  {text}", err=True))).compute(scene)
    if as_json:
        click.echo(json.dumps(study.as_dict(), indent=2, ensure_ascii=False))
    else:
        click.echo(study.table())
    if plots_dir is not None:
        click.echo(f"wrote {write_plot(study, plots_dir)}", err=True)
