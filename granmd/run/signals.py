"""SIGTERM and SIGINT: stop the run after the current chunk, with a checkpoint."""

from __future__ import annotations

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
        self.saved = {}
