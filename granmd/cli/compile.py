"""``granmd compile SCENE…``: compile (or load from the cache) the kernels of the given scenes.

For cron jobs, sweeps on a fresh cluster and container images: pay the compile once, ahead of
the runs. The logic is :func:`compile_scenes`; the click command only wraps it.
"""

from __future__ import annotations

import sys
import time

import click

from granmd.errors import GranmdError


def compile_scene(path: str, overrides=(), notice=None) -> tuple[str, bool | None, float]:
    """Compile (or load) the kernel ``granmd run path`` would use; returns (what, compiled,
    seconds). The scene's own Simulation is started — same N, threads and boundary, so the same
    structure (sorting depends on N) — but no step is taken and no file is written."""
    from granmd import config
    from granmd.engine.compile_notice import describe
    from granmd.simulation import Simulation

    t0 = time.perf_counter()
    scene = config.load_scene(path, list(overrides))
    sim = Simulation(scene, notice=notice)
    sim.start()
    sim.energies()  # compiles the one-body potentials a silo's status lines call
    return describe(sim.kernel), sim.compiled, time.perf_counter() - t0


def compile_scenes(paths, overrides=(), echo=print, error=None, notice=None) -> int:
    """One line per scene to ``echo`` (compiled or already cached, and the seconds); the exit
    code: 0, or the first bad scene's (2) after one line to ``error`` (default ``echo``)."""
    for path in paths:
        try:
            what, compiled, seconds = compile_scene(path, overrides, notice)
        except GranmdError as err:
            (error or echo)(f"granmd: error: {err}")
            return err.exit_code
        done = {True: "compiled", False: "already cached", None: "compiled or loaded"}[compiled]
        echo(f"{path}: {what} {done} ({seconds:.1f} s)")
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
