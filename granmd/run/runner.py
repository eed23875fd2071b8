"""Drive a run: scene → simulation → kernel chunks → H5MD file, with progress and a summary.

Order of work:

1. Refuse what can be refused before the output file is touched: the output path, the lock
   (one writer per file), for ``--resume`` the file's scene, status and checkpoint, and the
   initial state. Bad input never leaves a file behind or damages one.
2. Compute step 0 (compiling or loading the kernel), then create the file and write the step-0
   state and a first checkpoint — or, resuming, restore the checkpoint's state and cut every time
   series of the file back to the rows it counts.
3. Advance in chunks of about ``CHUNK_SECONDS`` of wall time; after each chunk write the
   buffers, report progress, handle the stop conditions, checkpoint when due
   (``run.checkpoint_every`` steps, ``run.checkpoint_wall`` seconds) and stop early, with a
   checkpoint, on SIGTERM/SIGINT or before the wall-time limit (``status = "paused"``).
4. Write the final state and (complete or stopped) the final checkpoint, flush, close, unlock.

The trajectory never depends on where chunks end, so a run resumed from a checkpoint writes the
same file as one that was never interrupted (``granmd.io.checkpoint``).
"""

from __future__ import annotations

import errno
import fcntl
import math
import os
import queue
import shlex
import signal
import socket
import threading
import time
from dataclasses import dataclass, field

import h5py
import numpy as np

from granmd.engine import Status
from granmd.engine.compile_notice import Notice
from granmd.io import checkpoint
from granmd.io import layout
from granmd.errors import GranmdError, InputFileError, RunFault
from granmd.simulation import Simulation, steps_per_second_guess
from granmd.io.writer import H5MDWriter

CHUNK_SECONDS = 0.5
#: The first chunk is this fraction of a chunk at the guessed speed; it measures the real one.
FIRST_CHUNK_FRACTION = 0.1
#: Wall time kept free before ``max_wall`` beyond two checkpoint writes: this fraction of the
#: limit, at least MIN_WALL_MARGIN and at most MAX_WALL_MARGIN seconds (for closing the file
#: and leaving the interpreter).
WALL_MARGIN_FRACTION = 0.01
MIN_WALL_MARGIN, MAX_WALL_MARGIN = 1.0, 60.0
#: Exit codes of a run stopped by a signal: 128 + the signal number, as a shell reports it.
SIGNAL_EXIT = {signal.SIGTERM: 128 + signal.SIGTERM, signal.SIGINT: 128 + signal.SIGINT}



@dataclass
class RunResult:
    status: str
    summary: dict
    exit_code: int = 0
    message: str = ""
    wall_seconds: float = 0.0
    stepping_seconds: float = 0.0
    extra: dict = field(default_factory=dict)


def check_output_path(path: str, force: bool, resume: bool = False) -> None:
    if force and resume:
        raise GranmdError("--force and --resume exclude each other: --force starts the run "
                          "again, --resume continues it")
    if os.path.isdir(path):
        raise GranmdError(f"output.path {path!r} is a directory")
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise GranmdError(f"output.path {path!r}: directory {parent!r} does not exist")
    if os.path.exists(path) and not (force or resume):
        raise GranmdError(f"output.path {path!r} exists; use --force to overwrite it "
                          f"(or --resume to continue it)")


def process_start() -> float:
    """The ``time.monotonic()`` reading at which this process started (Linux ``/proc``), or the
    present reading where that is not known; ``max_wall`` counts from it."""
    now = time.monotonic()
    try:
        with open("/proc/self/stat") as fh:
            fields = fh.read().rsplit(")", 1)[1].split()
        with open("/proc/uptime") as fh:
            uptime = float(fh.read().split()[0])
        age = uptime - int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22: starttime
    except (OSError, ValueError, IndexError):
        return now
    return now - min(max(age, 0.0), 3600.0 * 24 * 365)


# --- one writer per file ----------------------------------------------------------------------
def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


class OutputLock:
    """One writer per output file: an exclusive ``flock`` on ``PATH.lock``, which holds the
    writer's ``PID HOST``.

    The kernel drops a flock when its process ends, even by kill -9, so a lock file left by a
    dead process is simply taken over (:attr:`previous` then names it). Where the file system
    has no flock, the PID is checked instead (possible on the same host only)."""

    def __init__(self, output: str):
        self.output = output
        self.path = output + ".lock"
        self.fd: int | None = None
        self.previous: tuple[int, str] | None = None

    @staticmethod
    def _holder(fd: int) -> tuple[int, str] | None:
        try:
            words = os.pread(fd, 4096, 0).decode("utf-8", "replace").split()
            return int(words[0]), words[1] if len(words) > 1 else "?"
        except (OSError, ValueError, IndexError):
            return None

    def _refuse(self, holder) -> GranmdError:
        who = f"process {holder[0]} on {holder[1]}" if holder else "another process"
        return GranmdError(f"output.path {self.output!r} is being written by {who} (lock "
                           f"{self.path}); wait until it ends, or stop it (it checkpoints on "
                           f"SIGTERM) and use --resume")

    def acquire(self) -> None:
        me = (os.getpid(), socket.gethostname())
        for _ in range(20):
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as err:
                raise GranmdError(f"cannot create the lock file {self.path}: "
                                  f"{err.strerror}") from None
            holder = self._holder(fd)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                raise self._refuse(holder) from None
            except OSError as err:
                if err.errno not in (errno.ENOLCK, errno.EOPNOTSUPP, errno.ENOSYS, errno.EINVAL):
                    os.close(fd)
                    raise GranmdError(f"cannot lock {self.path}: {err.strerror}") from None
                if holder and holder != me and (holder[1] != me[1] or _pid_alive(holder[0])):
                    os.close(fd)
                    raise self._refuse(holder) from None
            try:  # the previous holder may have removed the file between our open and flock
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if not same:
                os.close(fd)
                continue
            holder = self._holder(fd)
            self.previous = holder if holder and holder[0] != me[0] else None
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{me[0]} {me[1]}\n".encode(), 0)
            self.fd = fd
            return
        raise GranmdError(f"cannot lock {self.path}: it keeps being replaced by another process")

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(self.path)
        except FileNotFoundError:
            pass
        os.close(self.fd)
        self.fd = None


# --- signals -----------------------------------------------------------------------------------
class StopSignals:
    """SIGTERM and SIGINT while a run steps: the first one asks the loop to stop after the
    current chunk, with a checkpoint. After a SIGINT the default action is back, so a second
    SIGINT ends the process at once (the file opens, up to its last flush, as after kill -9).
    Signals can only be caught in the main thread; elsewhere nothing is installed."""

    def __init__(self):
        self.received: int | None = None
        self.saved: dict = {}

    def _handle(self, signum, frame) -> None:
        if self.received is None:
            self.received = signum
        if signum == signal.SIGINT:
            signal.signal(signal.SIGINT, signal.SIG_DFL)

    def __enter__(self) -> StopSignals:
        if threading.current_thread() is threading.main_thread():
            for sig in SIGNAL_EXIT:
                self.saved[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc) -> None:
        for sig, handler in self.saved.items():
            signal.signal(sig, handler)
        self.saved = {}


# --- reporting ---------------------------------------------------------------------------------
class Reporter:
    """Progress on a terminal (tqdm) or a status line every ``every`` seconds (cron, logs).

    ``log`` (a callable taking a line) receives the status lines even on a terminal."""

    def __init__(self, total: int, quiet: bool, tty: bool, every: float = 10.0, echo=print,
                 log=None):
        self.total, self.quiet, self.tty, self.every, self.echo = total, quiet, tty, every, echo
        self.log = log
        self.bar = None
        self.last = time.monotonic() - every  # the first update prints at once
        if tty and not quiet:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="step", unit_scale=True, leave=False)

    def update(self, sim: Simulation, rate: float) -> None:
        if self.bar is not None:
            self.bar.n = sim.step
            e = sim.energies()
            self.bar.set_postfix_str(f"t={sim.time:.4g} T={e['temperature']:.4g}", refresh=False)
            self.bar.refresh()
        sinks = [s for s in (None if self.quiet or self.tty else self.echo, self.log) if s]
        now = time.monotonic()
        if sinks and now - self.last >= self.every:
            self.last = now
            e = sim.energies()
            line = (f"step {sim.step}/{self.total} t={sim.time:.6g} T={e['temperature']:.6g} "
                    f"E={e['total_energy']:.8g} {rate:.4g} steps/s")
            for sink in sinks:
                sink(line)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def summary_of(sim: Simulation, status: str) -> dict:
    s = sim.scene.system
    e = sim.energies()
    out = {
        "status": status,
        "n_particles": s.n_particles,
        "density": s.n_particles / (s.lx * s.ly),
        "area_fraction": sim.scene.area_fraction,
        "steps": sim.step,
        "time": sim.time,
        "initial_temperature": sim.initial_temperature,
        "final_temperature": e["temperature"],
        "final_kinetic_energy": e["kinetic_energy"],
        "final_potential_energy": e["potential_energy"],
        "final_total_energy": e["total_energy"],
        "placement": sim.initial.placement,
    }
    for o in sim.observables():
        if o.source == "external_potential":
            out["final_" + o.name] = e[o.name]
    return out


def last_recorded(file) -> dict:
    """The final_* of a summary as of the file's last observation row (after a fault: the last
    state that passed the guards), with its step and time."""
    obs = file[layout.OBSERVABLES]
    out = {"final_step": int(obs["total_energy/step"][-1]),
           "final_time": float(obs["total_energy/time"][-1])}
    for name in ("temperature", "kinetic_energy", "potential_energy", "total_energy",
                 "gravitational_energy"):
        if name in obs:
            out["final_" + name] = float(obs[name + "/value"][-1])
    return out


def _text(value) -> str:
    return value.decode() if isinstance(value, bytes) else str(value)


# --- the run -----------------------------------------------------------------------------------
class Appender:
    """Appends the drained buffers to the file in a background thread while the kernel steps.

    The kernel releases the GIL (``nogil``), so HDF5 writes of one chunk's rows and frames run on
    the second core during the next chunk. Only appends go through the thread, in the order they
    were posted; everything else that touches the file (state, flush, checkpoint, close) first
    calls :meth:`sync`, which waits until every posted append is written (and raises the error
    of one that failed). At most ``DEPTH`` chunks wait, so a slow disk slows the run instead of
    filling the memory."""

    DEPTH = 2

    def __init__(self):
        self.jobs: queue.Queue = queue.Queue(maxsize=self.DEPTH)
        self.error: BaseException | None = None
        self.thread = threading.Thread(target=self._work, name="granmd-appender", daemon=True)
        self.thread.start()

    def _work(self) -> None:
        while True:
            job = self.jobs.get()
            try:
                if job is None:
                    return
                if self.error is None:
                    job()
            except BaseException as err:  # kept and raised in the main thread by sync()
                self.error = err
            finally:
                self.jobs.task_done()

    def post(self, job) -> None:
        self._raise()
        self.jobs.put(job)

    def sync(self) -> None:
        self.jobs.join()
        self._raise()

    def close(self) -> None:
        if self.thread.is_alive():
            self.jobs.put(None)
            self.thread.join()

    def _raise(self) -> None:
        if self.error is not None:
            err, self.error = self.error, None
            raise err


class Run:
    """One ``granmd run``: owns the lock, the simulation, the writer and the checkpoints.

    ``resume``: continue the output file from its last checkpoint (a missing file starts the
    run, a complete one is left alone). ``max_wall`` (seconds; None: ``run.max_wall``) counts
    from ``started`` (a ``time.monotonic()`` reading; None: now). ``resume_hint`` is the command
    that continues the run, for the message after a pause. ``log`` receives every line too."""

    def __init__(self, scene, force: bool = False, quiet: bool = False, tty: bool = False,
                 echo=print, status_every: float = 10.0, resume: bool = False,
                 max_wall: float | None = None, started: float | None = None,
                 resume_hint: str = "", log=None):
        self.scene = scene
        self.path = scene.output.path
        self.quiet, self.tty, self.echo = quiet, tty, echo
        self.status_every = status_every
        self.force = force
        self.started = time.monotonic() if started is None else started
        self.max_wall = scene.run.max_wall if max_wall is None else max_wall
        self.resume_hint = resume_hint or "granmd run SCENE --resume"
        self.log = log
        self.writer: H5MDWriter | None = None
        self.appender: Appender | None = None
        self.frames_posted = 0  # frames handed to the writer since its last flush
        self.checkpoints: checkpoint.CheckpointWriter | None = None
        self.resume_from: checkpoint.Checkpoint | None = None
        self.done: dict | None = None  # the summary of a file that is already complete
        self.note = ""
        self.sim: Simulation | None = None
        check_output_path(self.path, force, resume)
        self.lock = OutputLock(self.path)
        self.lock.acquire()
        try:
            if self.lock.previous and not quiet:
                pid, host = self.lock.previous
                self._say(f"lock: taking over {self.lock.path}, left by process {pid} on {host}, "
                          f"which has ended")
            self.resume = resume and os.path.exists(self.path)
            if resume and not self.resume:
                self.note = f"{self.path} does not exist yet: starting the run"
            if self.resume:
                self._inspect()
            if self.done is None:
                self.sim = Simulation(scene, notice=self._notice())  # may refuse the
                # initial state: no file touched
                if self.resume:
                    self._read_checkpoint()
        except BaseException:
            self.lock.release()
            raise

    def _notice(self) -> Notice:
        """The compile line: a spinner on a terminal (and the line in the log), a plain line
        otherwise, the log only under quiet."""
        if self.quiet:
            return Notice(say=self.log)
        if self.tty:
            return Notice(tty=True, log=self.log)
        return Notice(say=self.echo)

    def _say(self, line: str) -> None:
        if not self.quiet:
            self.echo(line)
        elif self.log:
            self.log(line)

    # -- resuming ------------------------------------------------------------------------------
    def _inspect(self) -> None:
        """Check that the existing output belongs to this scene; find where it stands."""
        path, scene = self.path, self.scene
        try:
            f = h5py.File(path, "r")
        except OSError as err:
            reason = str(err).split("(")[0].strip()
            raise InputFileError(f"output.path {path!r} cannot be opened as HDF5 ({reason}); "
                                 f"remove it or use --force to start again") from None
        with f:
            creator = f.get("/h5md/creator")
            if creator is None or _text(creator.attrs.get("name", "")) != "granmd" \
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
            self.stored_parameters = dict(f[layout.PARAMETERS].attrs)
        status = _text(summary.get("status", "running"))
        steps = int(summary.get("steps", 0))
        total = scene.run.steps
        if status == "fault":
            raise RunFault(f"{path}: the run ended with a fault at step {steps}; resuming would "
                           f"repeat it: {_text(summary.get('fault', 'see its summary'))}")
        if status == "stopped" or (status == "complete" and steps == total):
            self.done = {k: (_text(v) if isinstance(v, bytes) else v.item()
                             if isinstance(v, np.generic) else v) for k, v in summary.items()}
        elif status == "complete" and steps > total:
            raise GranmdError(f"output.path {path!r} is complete with {steps} steps; run.steps = "
                              f"{total} is fewer (run.steps may only grow on --resume)")

    def _read_checkpoint(self) -> None:
        path = self.path
        try:
            with h5py.File(path, "r") as f:
                ck = checkpoint.read(f, self.sim.kernel)
        except OSError as err:
            raise InputFileError(f"output.path {path!r}: cannot read its checkpoint "
                                 f"({str(err).split('(')[0].strip()})") from None
        if ck is None:
            self.note = (f"{path} has no checkpoint yet (stopped before its first one): "
                         f"starting the run again")
            self.resume = False
            self.force = True
            return
        if ck.step > self.scene.run.steps:
            raise GranmdError(f"output.path {path!r} has a checkpoint at step {ck.step}, beyond "
                              f"run.steps = {self.scene.run.steps}")
        self.sim.restore(ck.state)
        self.resume_from = ck

    # -- the file ------------------------------------------------------------------------------
    def _open_writer(self) -> None:
        sim = self.sim
        if self.resume:
            self.writer = H5MDWriter.reopen(self.path, sim.observable_names(), sim.event_logs())
            self.writer.truncate(self.resume_from.sizes)
            if checkpoint.run_control_changed(self.stored_parameters, self.scene):
                self.writer.write_parameters(self.scene)
            self.checkpoints = checkpoint.CheckpointWriter(self.writer.file, sim.kernel)
            return
        # A new file is written as PATH.new up to its step-0 checkpoint, then renamed: PATH
        # is always either absent (or the file --force replaces) or a file that can be resumed.
        new = self.path + ".new"
        self.writer = H5MDWriter(new, self.scene, sim.series(), self.scene.silo.enabled,
                                 sim.n, sim.hist_edges, sim.speed_edges, sim.event_logs(), mode="w")
        self.checkpoints = checkpoint.CheckpointWriter(self.writer.file, sim.kernel)
        self._drain()
        self._checkpoint()  # step 0: from here on the file can be resumed
        os.replace(new, self.path)
        self.writer.path = self.path

    def _drain(self, final: bool = False) -> None:
        """Hand what the kernel's buffers hold to the appender; flush every ``flush_every``
        frames and at the end, after the appends before it are written."""
        sim, w = self.sim, self.writer
        rows = sim.take_observables()
        frames = sim.take_frames()
        ev = sim.take_events()

        def append():
            if len(rows):
                cols = {name: rows[:, i] for i, name in enumerate(sim.observable_columns)}
                w.append_observables(cols, rows[:, 0].astype(np.int64), rows[:, 1])
            if len(frames[0]):
                w.append_frames(*frames)
            if len(ev):
                w.append_events(ev)

        if self.appender is None:
            append()
        else:
            self.appender.post(append)
        self.frames_posted += len(frames[0])
        if final or self.frames_posted >= self.scene.output.flush_every:
            self._write_state("running")  # after every posted append (it syncs)
            w.flush()
            self.frames_posted = 0

    def _sync(self) -> None:
        if self.appender is not None:
            self.appender.sync()

    def _write_state(self, status: str) -> None:
        self._sync()
        sim = self.sim
        summary = summary_of(sim, status)
        self.writer.write_histograms(sim.hist)
        self.writer.write_state(summary, sim.neighbor_builds(), sim.counters())

    def _checkpoint(self, status: str = "running", final: bool = False) -> None:
        """Write the state (summary with ``status``), flush, and save a checkpoint."""
        t0 = time.monotonic()
        self._write_state(status)  # after the pending appends: the checkpoint counts their rows
        self.writer.flush()
        self.checkpoints.write(self.sim.state(), self.writer.sizes(), final=final)
        now = time.monotonic()
        self.ckpt_seconds = max(now - t0, 0.5 * self.ckpt_seconds)
        self.ckpt_step, self.ckpt_wall = self.sim.step, now

    # -- running -------------------------------------------------------------------------------
    def execute(self) -> RunResult:
        try:
            if self.done is not None:
                return self._already_complete()
            with StopSignals() as signals:
                self.signals = signals
                return self._execute()
        finally:
            if self.appender is not None:
                self.appender.close()
            if self.writer is not None:
                self.writer.close()
            self.lock.release()

    def _already_complete(self) -> RunResult:
        s = self.done
        return RunResult(_text(s.get("status", "complete")), s,
                         message=f"{self.path} is already complete ({s.get('steps')} steps, "
                                 f"t = {s.get('time', 0):.6g}); nothing to do",
                         extra={"already_complete": True})

    def _execute(self) -> RunResult:
        sim = self.sim
        t_wall = time.monotonic()
        if not self.quiet:
            from granmd.restitution import describe

            self.echo(describe(self.scene))
            if sim.initial.note and not self.resume:
                self.echo(f"initial state: {sim.initial.note}")
        if self.note:
            self._say(self.note)
        if self.resume:
            ck = self.resume_from
            self._say(f"resuming {self.path} from its checkpoint at step {ck.step} "
                      f"(t = {sim.time:.6g}); rows written after it are discarded")
        else:
            sim.start()  # compiles (or loads) the kernel before the file exists
        self.ckpt_seconds = 1.0
        self.ckpt_step, self.ckpt_wall = sim.step, time.monotonic()
        self.first_step = sim.step
        self._open_writer()
        self.appender = Appender()
        total = self.scene.run.steps
        reporter = Reporter(total, self.quiet, self.tty, self.status_every, self.echo, self.log)
        try:
            if self.resume:
                self._write_state("running")
                self.writer.flush()
            t_loop = time.perf_counter()
            status, stepping, stop = self._loop(total, reporter)
            self.loop_seconds = time.perf_counter() - t_loop
        finally:
            reporter.close()
        return self._finish(status, stop, stepping, time.monotonic() - t_wall)

    def _wall_left(self) -> float:
        """Seconds the kernel may still step before the wall-time limit (inf without one)."""
        if not self.max_wall:
            return math.inf
        margin = min(MAX_WALL_MARGIN, max(MIN_WALL_MARGIN, WALL_MARGIN_FRACTION * self.max_wall))
        used = time.monotonic() - self.started
        return self.max_wall - used - margin - 2.0 * self.ckpt_seconds

    def _checkpoint_due(self) -> bool:
        r = self.scene.run
        sim = self.sim
        if sim.step == self.ckpt_step:
            return False
        by_steps = r.checkpoint_every > 0 and sim.step % r.checkpoint_every == 0
        by_wall = r.checkpoint_wall > 0 and time.monotonic() - self.ckpt_wall >= r.checkpoint_wall
        return by_steps or by_wall

    def _loop(self, total: int, reporter: Reporter):
        """Advance to ``total``; returns (kernel status, stepping seconds, early stop or None)."""
        sim = self.sim
        every = self.scene.run.checkpoint_every
        rate = steps_per_second_guess(sim.n)
        measured = False
        stepping = 0.0
        status = Status.END
        stop = None
        while sim.step < total:
            if self.signals.received is not None:
                stop = self.signals.received
                break
            left = self._wall_left()
            if left <= 0.0:
                stop = "max_wall"
                break
            seconds = min(CHUNK_SECONDS * (1.0 if measured else FIRST_CHUNK_FRACTION), left)
            target = min(total, sim.step + max(1, int(rate * seconds)))
            if every > 0:
                target = min(target, (sim.step // every + 1) * every)
            t0 = time.perf_counter()
            start = sim.step
            status = sim.advance(target)
            dt = time.perf_counter() - t0
            stepping += dt
            if sim.step > start and dt > 0:
                now_rate = (sim.step - start) / dt
                rate = 0.5 * rate + 0.5 * now_rate if measured else now_rate
                measured = True
            self._drain()
            reporter.update(sim, rate)
            if status == Status.STOP_TEMPERATURE or status.is_fault:
                break
            if self._checkpoint_due():
                self._checkpoint()
        return status, stepping, stop

    def _finish(self, status: int, stop, stepping: float, wall: float) -> RunResult:
        sim = self.sim
        if status.is_fault:
            name = "fault"
        elif status == Status.STOP_TEMPERATURE:
            name = "stopped"
        elif stop is not None:
            name = "paused"
        else:
            name = "complete"
        self._drain(final=True)  # every row on disk before the file says how the run ended
        message = ""
        code = 0
        summary = None
        if name == "fault":
            # the state in memory is the faulty one: the summary describes the last recorded one
            summary = {**summary_of(sim, name), **last_recorded(self.writer.file)}
            self.writer.write_histograms(sim.hist)
            self.writer.write_state(summary, sim.neighbor_builds(), sim.counters())
            i = sim.counter("fault_particle")
            who = f", grain {i}" if i >= 0 else ""
            message = (f"run stopped at step {sim.step}, t = {sim.time:.6g}{who}: "
                       f"{status.description}; the file keeps every state before it "
                       f"(last observation at step {summary['final_step']}); "
                       f"{status.advice}")
            self.writer.file[layout.SUMMARY].attrs["fault"] = message
            code = RunFault.exit_code
        elif name == "paused":
            self._checkpoint(name)
            if stop == "max_wall":
                why = f"before the wall-time limit of {format_duration(self.max_wall)}"
            else:
                why = f"by {signal.Signals(stop).name}"
                code = SIGNAL_EXIT[stop]
            message = (f"paused at step {sim.step} of {self.scene.run.steps} (t = {sim.time:.6g}) "
                       f"{why}, checkpoint written; continue with: {self.resume_hint}")
        else:  # the final checkpoint first: a file that says complete has it whole
            self._checkpoint("running", final=True)
            self._write_state(name)
        self.appender.close()
        self.writer.close()
        return RunResult(name, summary or summary_of(sim, name), code, message, wall, stepping,
                         {"counters": sim.counters(), "builds": sim.neighbor_builds(),
                          "memory_bytes": sim.memory_bytes(),
                          "steps_run": sim.step - self.first_step,
                          "loop_seconds": getattr(self, "loop_seconds", stepping)})


def format_duration(seconds: float) -> str:
    """``3h``, ``1h30m``, ``90s``, ``2.5s``: the shortest exact spelling of a wall time."""
    if seconds != int(seconds) or seconds < 60:
        return f"{seconds:g}s"
    out, rest = "", int(seconds)
    for unit, size in (("d", 86400), ("h", 3600), ("m", 60), ("s", 1)):
        if rest >= size:
            out += f"{rest // size}{unit}"
            rest %= size
    return out


def status_line(result: RunResult, path: str) -> str:
    """The last line of a run, for scripts: ``granmd: status=complete steps=68000 time=68
    file=out.h5`` (the file name quoted as a shell would need it)."""
    s = result.summary
    return (f"granmd: status={result.status} steps={s.get('steps', 0)} "
            f"time={float(s.get('time', 0.0)):.6g} file={shlex.quote(path)}")


def format_summary(result: RunResult, path: str) -> str:
    s = result.summary
    lines = [
        f"status      {result.status}",
        f"file        {path}",
        f"particles   {s['n_particles']}  density N/(Lx·Ly) = {s['density']:.6g}  "
        f"area fraction = {s['area_fraction']:.4f}",
        f"steps       {s['steps']}  time = {s['time']:.6g}",
        f"final T     {s['final_temperature']:.8g}  (initial {s['initial_temperature']:.8g})",
        f"final E     {s['final_total_energy']:.10g}  (kinetic {s['final_kinetic_energy']:.8g}, "
        f"pair {s['final_potential_energy']:.8g})",
    ]
    b = result.extra.get("builds", {})
    lines.append(f"neighbours  {b.get('builds_interval', 0)} scheduled, "
                 f"{b.get('builds_displacement', 0)} by displacement, "
                 f"{b.get('builds_forced', 0)} after re-feeds")
    counters = {k: v for k, v in result.extra.get("counters", {}).items()}
    if counters:
        lines.append("counters    " + ", ".join(f"{k} = {v}" for k, v in counters.items()))
    steps = result.extra.get("steps_run", s["steps"])
    if result.stepping_seconds > 0 and steps > 0:
        ns = 1e9 * result.stepping_seconds / (steps * s["n_particles"])
        lines.append(f"speed       {steps / result.stepping_seconds:.4g} steps/s, "
                     f"{ns:.3g} ns/particle-step; stepping {result.stepping_seconds:.3g} s of "
                     f"{result.wall_seconds:.3g} s wall")
    return "\n".join(lines)


__all__ = ["Run", "RunResult", "OutputLock", "StopSignals", "format_summary", "status_line",
           "check_output_path", "process_start", "format_duration"]
