"""One sweep point, as run by a Dask worker: run (or skip, or redo) its file, then analyse it.

What happens to the point's file ``path``:

* absent — the scene is run into it;
* status ``complete`` or ``stopped`` — nothing is run (a finished sweep re-runs as a no-op);
* status ``running`` (a run that was killed) or ``paused`` — the run is done again from step 0
  (``granmd run --resume`` of the unattended-runs work is not there yet to continue it);
* status ``fault`` — reported with the fault stored in the file, not run again: the same scene and
  seed fault the same way; remove the file to run the point again;
* written by another scene (a scene key differs), or not a granmd file — reported, left alone.

Then the file is analysed as ``granmd analyze --json`` would (:func:`analyse_file`), in the worker,
so only the small JSON-ready result travels back to the client.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from granmd.errors import GranmdError, RunFault

FINISHED = ("complete", "stopped")
UNFINISHED = ("running", "paused")

#: Scene keys that do not change what a run computes, so a file may differ in them.
NOT_COMPARED = ("output.path",)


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
    action: str  # ran, re-ran, skipped, failed, invalid
    status: str = ""  # the file's summary status after the action ("" without a file)
    error: str = ""
    exit_code: int = 0
    seconds: float = 0.0
    worker: str = ""  # host:pid of the process that handled the point
    result: dict | None = field(default=None, repr=False)  # granmd analyze --json of the file

    @property
    def ok(self) -> bool:
        return self.exit_code == 0


def _differences(stored: dict, scene) -> list[str]:
    out = []
    for key, value in scene.flat().items():
        if key in NOT_COMPARED or key not in stored:
            continue
        if stored[key] != value:
            out.append(f"{key} = {stored[key]!r} in the file, {value!r} in the sweep")
    return out


def _existing(task: PointTask) -> tuple[str, str]:
    """(status, error) of the file already at ``task.path``."""
    from granmd import layout
    from granmd.analysis.reader import RunFile

    with RunFile(task.path) as run:
        status = run.status
        differs = _differences(run.parameters, task.scene)
        fault = run.group_attrs(layout.SUMMARY).get("fault", "")
    if differs:
        return status, (f"{task.path} was written by another scene ({differs[0]}"
                        f"{f' and {len(differs) - 1} more' if len(differs) > 1 else ''}); "
                        f"remove it to run this point again")
    if status == "fault":
        return status, (f"{task.path}: the run faulted earlier: {fault or 'no message stored'}; "
                        f"remove the file to run this point again")
    return status, ""


def _run(task: PointTask, force: bool) -> tuple[str, str, int]:
    """Run the scene into ``task.path``; (status, error, exit code)."""
    from granmd.runner import Run

    result = Run(task.scene, force=force, quiet=True).execute()
    return result.status, result.message, result.exit_code


def run_point(task: PointTask) -> PointOutcome:
    """The Dask task of one point (see the module docstring); never raises a GranmdError."""
    import os
    import socket

    t0 = time.monotonic()
    out = PointOutcome(task.name, task.path, "failed", worker=f"{socket.gethostname()}:{os.getpid()}")
    try:
        if os.path.exists(task.path):
            out.status, out.error = _existing(task)
            if out.error:
                out.exit_code = RunFault.exit_code if out.status == "fault" else GranmdError.exit_code
            elif out.status in FINISHED:
                out.action = "skipped"
            else:
                out.action = "re-ran"
                out.status, out.error, out.exit_code = _run(task, force=True)
        else:
            out.action = "ran"
            out.status, out.error, out.exit_code = _run(task, force=False)
        if out.exit_code:
            out.action = "failed"
        if out.status in FINISHED and out.exit_code == 0:
            from granmd.analysis.report import analyse_file

            out.result = analyse_file(task.path).result
    except GranmdError as err:
        out.action, out.error, out.exit_code = "failed", str(err), err.exit_code
    out.seconds = time.monotonic() - t0
    return out
