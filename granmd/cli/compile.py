"""``granmd compile SCENE…``: compile (or load from the cache) the kernels of the given scenes.

For cron jobs, sweeps on a fresh cluster and container images: pay the compile once, ahead of
the runs. The work is :mod:`granmd.run.compile`'s; this module reads the scene files and prints.
"""

from __future__ import annotations

import sys

import click

from granmd.errors import GranmdError


def compile_scenes(paths, overrides=(), echo=print, error=None, notice=None) -> int:
    """One line per scene to ``echo`` (compiled or already cached, and the seconds); the exit
    code: 0, or the first bad scene's (2) after one line to ``error`` (default ``echo``)."""
    from granmd import config
    from granmd.run.compile import compile_scene, outcome

    for path in paths:
        try:
            what, compiled, seconds = compile_scene(config.load_scene(path, list(overrides)),
                                                    notice)
        except GranmdError as err:
            (error or echo)(f"granmd: error: {err}")
            return err.exit_code
        echo(f"{path}: {what} {outcome(compiled)} ({seconds:.1f} s)")
    return 0


@click.command("compile")
@click.argument("scene_files", nargs=-1, required=True, type=click.Path(dir_okay=False))
@click.option("--set", "overrides", multiple=True, metavar="SECTION.KEY=VALUE",
              help="Override a scene key in every scene (repeatable), as for granmd run.")
def compile_command(scene_files, overrides):
    """Compile the kernels of the scenes in SCENE_FILES (or load them from the cache) and exit.

    One line per scene. Exit codes: 0 done; 2 a bad scene (one line naming it)."""
    from granmd.engine.compile_notice import Notice

    notice = Notice(tty=True) if sys.stdout.isatty() else None
    code = compile_scenes(scene_files, overrides, echo=click.echo,
                          error=lambda line: click.echo(line, err=True), notice=notice)
    if code:
        sys.exit(code)
