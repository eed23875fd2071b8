"""One sweep point, as run by a Dask worker: run or continue its file, then analyse it.

The point is run with ``granmd run --resume`` semantics (:class:`granmd.run.runner.Run` with
``resume=True``), so what happens to the point's file follows from the file:

* absent — the scene is run into it (action ``ran``);
* ``complete`` with all its steps, or ``stopped`` — nothing is run (``skipped``): a finished sweep
  re-runs as a no-op;
* cut short (``running`` after a kill, ``paused`` by a wall-time limit or a signal) or complete
  with fewer steps than ``run.steps`` now asks — continued from its last checkpoint (``resumed``),
  to the same file an uninterrupted run writes;
* ``fault`` — reported, not run again (the same scene and seed fault the same way); written by
  another scene, or not a granmd file — reported, left alone (``failed``; remove the file to run
  the point again).

Then the file is analysed as ``granmd analyze --json`` would (:func:`analyse_file`), in the worker,
so only the small JSON-ready result travels back to the client.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from granmd.errors import GranmdError, RunFault

FINISHED = ("complete", "stopped")


@dataclass(frozen=True)
class PointTask:
    """What a worker needs: the point's name, its output file and its validated scene."""

    name: str
    path: str
    scene: object  # granmd.config.Scene (pickled to the worker)


@dataclass
class PointOutcome:
    """What a worker sends back about one point."""

    name: str
    path: str
    action: str  # ran, resumed, skipped, failed, invalid
    status: str = ""  # the file's summary status after the action ("" without a file)
    error: str = ""
    exit_code: int = 0
    seconds: float = 0.0
    worker: str = ""  # host:pid of the process that handled the point
    result: dict | None = field(default=None, repr=False)  # granmd analyze --json of the file

    @property
    def ok(self) -> bool:
        return self.exit_code == 0


def run_point(task: PointTask) -> PointOutcome:
    """The Dask task of one point (see the module docstring); never raises a GranmdError."""
    import os
    import socket

    from granmd.run.runner import Run

    t0 = time.monotonic()
    worker = f"{socket.gethostname()}:{os.getpid()}"
    out = PointOutcome(task.name, task.path, "failed", worker=worker)
    existed = os.path.exists(task.path)
    try:
        result = Run(task.scene, quiet=True, resume=True).execute()
        out.status, out.exit_code = result.status, result.exit_code
        if result.exit_code:
            out.error = result.message
        elif result.extra.get("already_complete"):
            out.action = "skipped"
        else:
            out.action = "resumed" if existed else "ran"
        if out.status in FINISHED and out.exit_code == 0:
            from granmd.analysis.report import analyse_file

            out.result = analyse_file(task.path).result
    except GranmdError as err:  # refused before running: another scene, a fault, a foreign file
        out.error, out.exit_code = str(err), err.exit_code
        if isinstance(err, RunFault):
            out.status = "fault"
    out.seconds = time.monotonic() - t0
    return out
