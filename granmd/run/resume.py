"""``--resume``: what it reads from an existing output file, and what it refuses.

Everything here only reads, so a refusal never touches the file: one written by another scene
(other than :data:`granmd.io.checkpoint.RUN_CONTROL_KEYS`), not a granmd file, a fault (resuming
would repeat it), a complete file with more steps than ``run.steps`` asks, a checkpoint beyond
``run.steps``.
"""

from __future__ import annotations

import os
import shlex
from dataclasses import dataclass

import h5py
import numpy as np

from granmd.errors import GranmdError, InputFileError, RunFault
from granmd.io import checkpoint
from granmd.io import layout
from granmd.run.result import RunResult


def text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


def resume_command(scene_file: str, overrides, output) -> str:
    """The ``granmd run`` command that continues a run, for the message after a pause."""
    words = ["granmd", "run", scene_file]
    for item in overrides:
        words += ["--set", item]
    if output:
        words += ["-o", output]
    return shlex.join(words + ["--resume"])


@dataclass
class Standing:
    """Where an existing output file stands: its stored ``/parameters`` and, when there is
    nothing left to run (complete with every step, or stopped), its summary."""

    parameters: dict
    done: dict | None = None


def inspect(path: str, scene) -> Standing:
    """Check that the existing output belongs to this scene; find where it stands."""
    try:
        f = h5py.File(path, "r")
    except OSError as err:
        reason = str(err).split("(")[0].strip()
        raise InputFileError(f"output.path {path!r} cannot be opened as HDF5 ({reason}); "
                             f"remove it or use --force to start again") from None
    with f:
        creator = f.get("/h5md/creator")
        if creator is None or text(creator.attrs.get("name", "")) != "granmd" \
                or layout.PARAMETERS not in f:
            raise InputFileError(f"output.path {path!r} is not a granmd output file; "
                                 f"choose another output.path")
        diff = checkpoint.differences(dict(f[layout.PARAMETERS].attrs), scene)
        if diff:
            more = f"; and {len(diff) - 5} more" if len(diff) > 5 else ""
            raise GranmdError(f"output.path {path!r} was written by another scene: "
                              f"{'; '.join(diff[:5])}{more}; resume it with its own scene, "
                              f"or use --force to start again")
        summary = {k: v for k, v in f[layout.SUMMARY].attrs.items()} \
            if layout.SUMMARY in f else {}
        standing = Standing(dict(f[layout.PARAMETERS].attrs))
    status = text(summary.get("status", "running"))
    steps = int(summary.get("steps", 0))
    total = scene.run.steps
    if status == "fault":
        raise RunFault(f"{path}: the run ended with a fault at step {steps}; resuming would "
                       f"repeat it: {text(summary.get('fault', 'see its summary'))}")
    if status == "stopped" or (status == "complete" and steps == total):
        standing.done = {k: (text(v) if isinstance(v, bytes) else v.item()
                             if isinstance(v, np.generic) else v) for k, v in summary.items()}
    elif status == "complete" and steps > total:
        raise GranmdError(f"output.path {path!r} is complete with {steps} steps; run.steps = "
                          f"{total} is fewer (run.steps may only grow on --resume)")
    return standing


def read_checkpoint(path: str, kernel, total: int) -> checkpoint.Checkpoint | None:
    """The file's checkpoint for ``kernel``; None when it has none yet."""
    try:
        with h5py.File(path, "r") as f:
            ck = checkpoint.read(f, kernel)
    except OSError as err:
        raise InputFileError(f"output.path {path!r}: cannot read its checkpoint "
                             f"({str(err).split('(')[0].strip()})") from None
    if ck is not None and ck.step > total:
        raise GranmdError(f"output.path {path!r} has a checkpoint at step {ck.step}, beyond "
                          f"run.steps = {total}")
    return ck


def already_complete(path: str, summary: dict) -> RunResult:
    """The result of resuming a file with nothing left to run."""
    return RunResult(text(summary.get("status", "complete")), summary,
                     message=f"{path} is already complete ({summary.get('steps')} steps, "
                             f"t = {summary.get('time', 0):.6g}); nothing to do",
                     extra={"already_complete": True})


class Resumption:
    """What ``--resume`` (``asked``) makes of the output file: whether the run continues it
    (:attr:`active`), from which checkpoint, and a note to say before the run starts. A file
    that does not exist, or has no checkpoint yet, starts the run instead."""

    def __init__(self, path: str, scene, asked: bool):
        self.path = path
        self.total = scene.run.steps
        self.active = asked and os.path.exists(path)
        self.note = f"{path} does not exist yet: starting the run" if asked and not self.active \
            else ""
        self.standing = inspect(path, scene) if self.active else None
        self.checkpoint: checkpoint.Checkpoint | None = None

    @property
    def done(self) -> dict | None:
        """The summary of a file with nothing left to run, else None."""
        return self.standing.done if self.standing is not None else None

    def restore(self, sim) -> None:
        """Put the file's checkpoint into ``sim`` (nothing to do unless active)."""
        if not self.active:
            return
        ck = read_checkpoint(self.path, sim.kernel, self.total)
        if ck is None:
            self.note = (f"{self.path} has no checkpoint yet (stopped before its first one): "
                         f"starting the run again")
            self.active = False
            return
        sim.restore(ck.state)
        self.checkpoint = ck
