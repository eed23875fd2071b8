"""SIGTERM and SIGINT: stop the run after the current chunk, with a checkpoint."""

from __future__ import annotations

import atexit
import signal
import threading

#: Exit codes of a run stopped by a signal: 128 + the signal number, as a shell reports it.
SIGNAL_EXIT = {signal.SIGTERM: 128 + signal.SIGTERM, signal.SIGINT: 128 + signal.SIGINT}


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
            owner = getattr(handler, "__self__", None)
            if isinstance(owner, CommandSignals):  # the stepping has ended: so has the run
                owner.ended()
        self.saved = {}


def _ignore(signum, frame) -> None:
    """A signal that no longer changes how the command ends."""


def _ignore_sigterm_while_exiting() -> None:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


class Terminated(BaseException):
    """SIGTERM outside a run's stepping, raised like SIGINT's KeyboardInterrupt."""


class CommandSignals:
    """SIGTERM and SIGINT for the whole of one ``granmd run`` command, outside the stepping
    (where :class:`StopSignals` takes them): before the run starts — reading the scene,
    compiling the kernel, restoring a checkpoint — SIGTERM raises :class:`Terminated`, as SIGINT
    raises KeyboardInterrupt, so the lock is released and the command ends with 143 (130) and
    one line. The first signal decides: one that follows it while the command ends is ignored,
    and so is a SIGTERM once the run has ended (:meth:`ended`: its file is closed, its exit
    code stands). Main thread only."""

    def __init__(self):
        self.first: int | None = None
        self.done = False
        self.saved: dict = {}

    def __enter__(self) -> CommandSignals:
        if threading.current_thread() is threading.main_thread():
            for sig in SIGNAL_EXIT:
                self.saved[sig] = signal.signal(sig, self._handle)
        return self

    def _handle(self, signum, frame) -> None:
        if self.first is not None or (self.done and signum == signal.SIGTERM):
            return
        self.first = signum
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt()

    def ended(self) -> None:
        """The run has ended: a SIGTERM from here on is ignored — also while the interpreter
        exits, which puts back the default action of every signal it handles (so there, at
        exit only, SIGTERM is set to SIG_IGN, which no process started before inherits)."""
        if not self.done:
            atexit.register(_ignore_sigterm_while_exiting)
        self.done = True

    def __exit__(self, *exc) -> None:
        """The handlers as they were; but once the run has ended SIGTERM stays ignored, so the
        command still ends with the run's code while the interpreter exits."""
        for sig, handler in self.saved.items():
            # (a handler, not SIG_IGN, which a process started from here would inherit)
            signal.signal(sig, _ignore if self.done and sig == signal.SIGTERM else handler)
        self.saved = {}
