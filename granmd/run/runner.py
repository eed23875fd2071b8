"""Drive a run: scene → simulation → kernel chunks → H5MD file, with progress and a summary.

Order of work (the modules named are this package's):

1. Refuse what can be refused before the output file is touched: the output path
   (``output.py``), the lock (one writer per file, ``lock.py``), for ``--resume`` the file's
   scene, status and checkpoint (``resume.py``), and the initial state. Bad input never leaves
   a file behind or damages one.
2. Compute step 0 (compiling or loading the kernel), then create the file and write the step-0
   state and a first checkpoint — or, resuming, restore the checkpoint's state and cut every time
   series of the file back to the rows it counts (``output.py``).
3. Advance in chunks of about ``CHUNK_SECONDS`` of wall time (``schedule.py``); after each
   chunk hand the buffers to the background appender (``appender.py``), report progress
   (``progress.py``), handle the stop conditions, checkpoint when due (``run.checkpoint_every``
   steps, ``run.checkpoint_wall`` seconds) and stop early, with a checkpoint, on SIGTERM/SIGINT
   (``signals.py``) or before the wall-time limit (``status = "paused"``).
4. Write the final state and (complete or stopped) the final checkpoint, flush, close, unlock;
   the result says how the run ended (``result.py``).

A write the system refuses anywhere in 2 to 4 (no space, quota, file size limit, I/O error)
ends the run with one :class:`~granmd.errors.OutputError` (exit 4): the kernel is not stepping
then (it runs in this thread), the appender is stopped and the file closed without another
write, so it keeps its last whole checkpoint, which the message names after reading it back
(``--resume`` continues from it); a file without one (``PATH.new``) is removed.

The trajectory never depends on where chunks end, so a run resumed from a checkpoint writes the
same file as one that was never interrupted (``granmd.io.checkpoint``).
"""

from __future__ import annotations

import errno
import os
import time

from granmd.engine import Status
from granmd.errors import OutputError, RunFault
from granmd.io import checkpoint
from granmd.io.writer import WriteFailed
from granmd.run.lock import OutputLock
from granmd.run.output import RunOutput, check_output_path
from granmd.run.progress import Reporter, compile_notice
from granmd.run.result import RunResult, ending, pause
from granmd.run.resume import Resumption, already_complete
from granmd.run.schedule import Schedule
from granmd.run.signals import StopSignals
from granmd.simulation import Simulation, steps_per_second_guess

#: What to do about a refused write, by errno, before running again.
REMEDY = {errno.ENOSPC: "free space", errno.EDQUOT: "free space or raise the quota",
          errno.EFBIG: "raise the file size limit (or write elsewhere)",
          errno.EROFS: "make the file system writable"}
#: Bytes ``--resume`` wants free (and below the file size limit) before it touches the file:
#: with less it would fail at its first flush, so it refuses with the file untouched.
RESUME_ROOM = 1 << 20


class Run:
    """One ``granmd run``: owns the lock, the simulation, the output file and the checkpoints.

    ``resume``: continue the output file from its last checkpoint (a missing file starts the
    run, a complete one is left alone). ``max_wall`` (seconds; None: ``run.max_wall``) counts
    from ``started`` (a ``time.monotonic()`` reading; None: now). ``resume_hint`` is the command
    that continues the run, for the message after a pause. ``log`` receives every line too.

    Constructing it does step 1 above (refusals); :meth:`execute` does steps 2 to 4."""

    def __init__(self, scene, force: bool = False, quiet: bool = False, tty: bool = False,
                 echo=print, status_every: float = 10.0, resume: bool = False,
                 max_wall: float | None = None, started: float | None = None,
                 resume_hint: str = "", log=None):
        self.scene = scene
        self.path = scene.output.path
        self.quiet, self.tty, self.echo, self.log = quiet, tty, echo, log
        self.status_every = status_every
        self.started = time.monotonic() if started is None else started
        self.max_wall = scene.run.max_wall if max_wall is None else max_wall
        self.resume_hint = resume_hint or "granmd run SCENE --resume"
        self.resuming: Resumption | None = None
        self.sim: Simulation | None = None  # stays None when the file is already complete
        self.schedule: Schedule | None = None
        self.output = RunOutput(scene)
        self.signals = StopSignals()
        self.first_step = 0
        self.loop_seconds = 0.0
        check_output_path(self.path, force, resume)
        self.lock = OutputLock(self.path)
        self.lock.acquire()
        try:
            if self.lock.previous and not quiet:
                pid, host = self.lock.previous
                self._say(f"lock: taking over {self.lock.path}, left by process {pid} on {host}, "
                          f"which has ended")
            self.resuming = Resumption(self.path, scene, resume)  # may refuse the file
            if self.resuming.done is None:
                # may refuse the initial state: no file touched
                self.sim = Simulation(scene, notice=compile_notice(quiet, tty, echo, log))
                self.schedule = Schedule(scene.run, self.max_wall, self.started,
                                         steps_per_second_guess(self.sim.n))
                self.resuming.restore(self.sim)
        except BaseException:
            self.lock.release()
            raise

    def _say(self, line: str) -> None:
        if not self.quiet:
            self.echo(line)
        elif self.log:
            self.log(line)

    def execute(self) -> RunResult:
        try:
            if self.resuming.done is not None:
                return already_complete(self.path, self.resuming.done)
            try:
                with self.signals:
                    result = self._execute()
                self.output.close()
                return result
            except WriteFailed as err:
                raise self._write_failed(err) from None
        finally:
            self.output.release()
            self.lock.release()

    def _write_failed(self, err: WriteFailed) -> OutputError:
        """The one line for a write the system refused, once the appender is stopped and the
        file closed without writing more; it names the checkpoint the file holds now."""
        step = self.sim.step if self.sim is not None else 0
        published = self.output.published
        self.output.abandon()
        where = f"{err.cause} writing {self.path} at step {step}"
        remedy = REMEDY.get(err.errno, "fix the cause")
        if not published:
            return OutputError(f"{where}, before its first checkpoint: nothing was kept "
                               f"({self.path}.new removed); {remedy} and run again")
        return OutputError(f"{where}; {self._kept()}; {remedy} and run with --resume")

    def _kept(self) -> str:
        """What the closed file holds: its checkpoint read back as ``--resume`` reads it."""
        try:
            import h5py

            with h5py.File(self.path, "r") as f:
                ck = checkpoint.read(f, self.sim.kernel)
        except Exception as err:  # the line must come out whatever the file became
            return f"its checkpoint cannot be read back ({' '.join(str(err).split())[:200]})"
        if ck is None:
            return "it holds no whole checkpoint"
        return f"the last checkpoint (step {ck.step}) is intact"

    def _room_to_resume(self) -> None:
        """Refuse ``--resume`` before touching the file when its file system is (nearly) full
        or the file is at the file size limit: the first flush would fail."""
        step = self.resuming.checkpoint.step
        tail = (f"the last checkpoint (step {step}) is untouched; {{remedy}} and run with "
                f"--resume")
        try:
            st = os.statvfs(os.path.dirname(os.path.abspath(self.path)))
            free = st.f_bavail * st.f_frsize
        except (OSError, AttributeError):
            free = None
        if free is not None and free < RESUME_ROOM:
            raise OutputError(f"no space left on device for {self.path} ({free} bytes free); "
                              + tail.format(remedy=REMEDY[errno.ENOSPC]))
        try:
            import resource

            limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
            size = os.path.getsize(self.path)
        except (ImportError, OSError, ValueError):
            return
        if limit != resource.RLIM_INFINITY and size + RESUME_ROOM > limit:
            raise OutputError(f"file too large: {self.path} ({size} bytes) is at the file size "
                              f"limit ({limit} bytes); " + tail.format(remedy=REMEDY[errno.EFBIG]))

    def _execute(self) -> RunResult:
        t_wall = time.monotonic()
        if self.resuming.active:
            self._room_to_resume()
        self._announce()
        self._start_or_restore()
        reporter = Reporter(self.scene.run.steps, self.quiet, self.tty, self.status_every,
                            self.echo, self.log)
        try:
            t_loop = time.perf_counter()
            status, stop = self._loop(reporter)
            self.loop_seconds = time.perf_counter() - t_loop
        finally:
            reporter.close()
        return self._finish(status, stop, time.monotonic() - t_wall)

    def _announce(self) -> None:
        sim, resuming = self.sim, self.resuming
        if not self.quiet:
            from granmd.restitution import describe

            self.echo(describe(self.scene))
            if sim.initial.note and not resuming.active:
                self.echo(f"initial state: {sim.initial.note}")
        if resuming.note:
            self._say(resuming.note)
        if resuming.active:
            self._say(f"resuming {self.path} from its checkpoint at step "
                      f"{resuming.checkpoint.step} (t = {sim.time:.6g}); rows written after it "
                      f"are discarded")

    # -- 2. step 0 and a new file, or the checkpoint's state and the file cut back to it ---------
    def _start_or_restore(self) -> None:
        sim, resuming = self.sim, self.resuming
        if not resuming.active:
            sim.start()  # compiles (or loads) the kernel before the file exists
        self.first_step = sim.step
        self.schedule.restart(sim.step)
        if resuming.active:
            self.output.reopen(sim, resuming.checkpoint, resuming.standing.parameters)
        else:
            self.output.create(sim)
            self._checkpoint()  # step 0: from here on the file can be resumed
            self.output.publish()
        self.output.start_appending()

    # -- 3. chunks: advance, drain, report, checkpoint --------------------------------------------
    def _loop(self, reporter: Reporter):
        """Advance to ``run.steps``; returns (kernel status, early stop or None)."""
        sim, plan = self.sim, self.schedule
        total = self.scene.run.steps
        status = Status.END
        while sim.step < total:
            if self.signals.received is not None:
                return status, self.signals.received
            target = plan.next_target(sim.step, total)
            if target is None:
                return status, "max_wall"
            start, t0 = sim.step, time.perf_counter()
            status = sim.advance(target)
            plan.stepped(sim.step - start, time.perf_counter() - t0)
            self.output.drain(sim)
            reporter.update(sim, plan.rate)
            if status == Status.STOP_TEMPERATURE or status.is_fault:
                break
            if plan.checkpoint_due(sim.step):
                self._checkpoint()
        return status, None

    def _checkpoint(self) -> None:
        began = time.monotonic()
        self.output.checkpoint(self.sim)
        self.schedule.checkpointed(self.sim.step, began)

    # -- 4. the final state and checkpoint ---------------------------------------------------------
    def _finish(self, status: int, stop, wall: float) -> RunResult:
        sim = self.sim
        name = ending(status, stop)
        summary, message = self.output.finish(sim, name, status)
        code = RunFault.exit_code if name == "fault" else 0
        if name == "paused":
            code, message = pause(sim, self.scene.run.steps, stop, self.max_wall,
                                  self.resume_hint)
        return RunResult(name, summary, code, message, wall, self.schedule.stepping,
                         {"counters": sim.counters(), "builds": sim.neighbor_builds(),
                          "memory_bytes": sim.memory_bytes(),
                          "steps_run": sim.step - self.first_step,
                          "loop_seconds": self.loop_seconds})
