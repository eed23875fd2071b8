"""Compile (or load from numba's disk cache) the kernel a scene runs on, ahead of its run: for
``granmd compile`` (cron jobs, container images, a fresh cluster) and for a sweep, which compiles
each kind of scene once before its points fan out to the workers."""

from __future__ import annotations

import time


def compile_scene(scene, notice=None) -> tuple[str, bool | None, float]:
    """Compile (or load) the kernel ``granmd run`` would use for ``scene``; returns (what,
    compiled, seconds). The scene's own Simulation is started — same N, threads and boundary, so
    the same structure (sorting depends on N) — but no step is taken and no file is written."""
    from granmd.engine.compile_notice import describe
    from granmd.simulation import Simulation

    t0 = time.perf_counter()
    sim = Simulation(scene, notice=notice)
    sim.start()
    sim.energies()  # compiles the one-body potentials a silo's status lines call
    return describe(sim.kernel), sim.compiled, time.perf_counter() - t0


def outcome(compiled: bool | None) -> str:
    return {True: "compiled", False: "already cached", None: "compiled or loaded"}[compiled]


def compile_kinds(scenes, echo=print, notice=None, refused: dict | None = None) -> int:
    """Compile each distinct kind of scene among ``scenes`` once (one line each to ``echo``);
    returns how many kinds there were. With ``refused`` (a dict), a scene whose start is
    refused (a GranmdError: a missing initial file, a restitution no γ gives) is recorded
    there under its index, and the next scene of its kind compiles it instead."""
    from granmd.errors import GranmdError
    from granmd.simulation import kernel_key

    kinds: dict = {}
    for i, scene in enumerate(scenes):
        try:
            kinds.setdefault(kernel_key(scene), []).append(i)
        except GranmdError as err:
            if refused is None:
                raise
            refused[i] = err
    for members in kinds.values():
        for i in members:
            try:
                what, compiled, seconds = compile_scene(scenes[i], notice)
            except GranmdError as err:
                if refused is None:
                    raise
                refused[i] = err
                continue
            echo(f"{what} {outcome(compiled)} ({seconds:.1f} s)")
            break
    return len(kinds)
