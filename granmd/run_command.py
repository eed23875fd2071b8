"""``granmd run`` and ``granmd config``."""

from __future__ import annotations

import sys

import click

from granmd import config as _config


@click.command()
@click.argument("scene_file", type=click.Path(dir_okay=False), required=True)
@click.option("--set", "overrides", multiple=True, metavar="SECTION.KEY=VALUE",
              help="Override a scene key (repeatable), e.g. --set dynamics.dt=0.0005.")
@click.option("-o", "--output", default=None, help="Output file (overrides output.path).")
@click.option("--force", is_flag=True, help="Overwrite an existing output file.")
@click.option("-q", "--quiet", is_flag=True, help="Print only errors.")
@click.option("-v", "--verbose", is_flag=True, help="Also print the kernel's effects and memory.")
@click.option("--status-every", default=10.0, show_default=True, metavar="SECONDS",
              help="Seconds between status lines when not on a terminal.")
def run(scene_file, overrides, output, force, quiet, verbose, status_every):
    """Run the scene in SCENE_FILE and write its H5MD output file."""
    from granmd.runner import Run, format_summary

    overrides = list(overrides) + ([f"output.path={output!r}"] if output else [])
    scene = _config.load_scene(scene_file, overrides)
    runner = Run(scene, force=force, quiet=quiet, tty=sys.stdout.isatty(), echo=click.echo,
                 status_every=status_every)
    if verbose:
        click.echo("effects: " + ", ".join(e.name for e in runner.sim.kernel.effects))
        click.echo(f"memory: {runner.sim.memory_bytes() / runner.sim.n:.0f} bytes per particle")
    result = runner.execute()
    if not quiet:
        click.echo(format_summary(result, scene.output.path))
    if result.exit_code:
        click.echo(f"granmd: error: {result.message}", err=True)
        sys.exit(result.exit_code)


@click.command()
@click.option("--markdown", is_flag=True, help="Print the table of keys (as in the README).")
def config(markdown):
    """Print the complete default scene, one comment per key (granmd config > my.toml)."""
    click.echo(_config.keys_markdown() if markdown else _config.default_scene_toml())
