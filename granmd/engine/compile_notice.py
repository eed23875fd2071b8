"""Say so while a kernel compiles: one line naming it, nothing when it loads from the cache.

A new kind of scene (a new :class:`~granmd.engine.structure.Structure`) makes numba compile the
step kernel, which takes seconds; a warm start loads it from the disk cache in a fraction of
one. Whether a call will compile is decided *before* the call, from the dispatcher itself: it
compiles unless it already holds an overload for the arguments' types (compiled in this
process) or numba's on-disk cache index has an entry under the key numba will look up (the
same ``_index_key`` numba computes from the signature, the code generator and the source
stamp). This is exact — a slow warm load on a busy machine is never announced as a compile,
and the line appears at once rather than after a delay — and needs no thread when nothing
compiles. It reads numba internals (``_cache``, ``_cache_file``); if they ever change, the
check answers "unknown" and the line is shown only when the call outlasts ``UNKNOWN_AFTER``
seconds (a warm load is well under that).
"""

from __future__ import annotations

import shutil
import sys
import threading
import time
from contextlib import contextmanager

#: Seconds after which a call whose compilation could not be predicted is announced.
UNKNOWN_AFTER = 0.5
#: Seconds between spinner updates on a terminal.
SPIN_EVERY = 0.1
_FRAMES = "|/-\\"


def will_compile(dispatcher, args) -> bool | None:
    """True when ``dispatcher(*args)`` compiles, False when it is compiled in this process or
    cached on disk, None when that cannot be told (not a numba dispatcher, internals changed)."""
    try:
        sig = tuple(dispatcher.typeof_pyval(a) for a in args)
        if sig in dispatcher.overloads:
            return False
        cache = dispatcher._cache
        if not hasattr(cache, "_index_key"):  # NullCache: not cached on disk
            return True
        with cache._guard_against_spurious_io_errors():
            key = cache._index_key(sig, dispatcher.targetctx.codegen())
            return key not in cache._cache_file._load_index()
    except Exception:  # noqa: BLE001 — a guess failing must never stop a run
        return None


def any_compiles(calls) -> bool | None:
    """Whether any of ``calls`` ((dispatcher, args) pairs) compiles (None: cannot tell)."""
    answers = [will_compile(d, a) for d, a in calls]
    if any(a is True for a in answers):
        return True
    return None if any(a is None for a in answers) else False


def fit(text: str, columns: int | None = None) -> str:
    """``text`` cut to one row of a terminal ``columns`` wide (the terminal's width when None),
    ending in "…" when cut: a line redrawn with ``\\r`` wider than its terminal wraps, and each
    redraw then leaves a row behind."""
    width = (columns or shutil.get_terminal_size().columns) - 1  # the cursor's column stays free
    if len(text) <= width:
        return text
    return text[:max(width - 1, 0)] + "…"


class Notice:
    """Where the compile line goes. ``say``: a callable taking the plain line (None: nowhere),
    said once a phase that compiles; ``tty``: show a spinner with the elapsed seconds on
    ``stream`` instead, redrawn in place and cut to the terminal's width (:func:`fit`), the plain
    line then going to ``log`` only (``granmd run``'s ``--log``)."""

    def __init__(self, say=None, tty: bool = False, log=None, stream=None):
        self.say, self.tty, self.log = say, tty, log
        self.stream = stream if stream is not None else sys.stdout

    @contextmanager
    def compiling(self, what: str, calls):
        """Run the body; while it compiles ``what`` (predicted from ``calls``), say so.
        Yields a dict whose ``compiled`` is the prediction (None: unknown)."""
        result = {"compiled": any_compiles(calls)}
        if result["compiled"] is False or (self.say is None and not self.tty and self.log is None):
            yield result
            return
        line = f"compiling {what} — once per kind of scene, cached on disk"
        self._shown = False
        done = threading.Event()
        t0 = time.monotonic()
        delay = 0.0 if result["compiled"] else UNKNOWN_AFTER
        thread = threading.Thread(target=self._show, args=(line, done, t0, delay), daemon=True)
        thread.start()
        try:
            yield result
        finally:
            done.set()
            thread.join()
            if self.tty and self._shown:
                self._write(f"\r\033[K{line.replace('compiling', 'compiled', 1)}: "
                            f"{time.monotonic() - t0:.1f} s\n")  # once, whole: it may wrap

    _shown = False

    def _show(self, line, done, t0, delay) -> None:
        if done.wait(delay):
            return
        self._shown = True
        if self.log is not None and self.tty:
            self.log(line)
        if not self.tty:
            if self.say is not None:
                self.say(line)
            return
        k = 0
        while not done.is_set():
            self._write(f"\r\033[K{fit(f'{_FRAMES[k % 4]} {time.monotonic() - t0:.0f} s {line}')}")
            k += 1
            done.wait(SPIN_EVERY)

    def _write(self, text: str) -> None:
        self.stream.write(text)
        self.stream.flush()


def describe(kernel) -> str:
    """``the step kernel for this kind of scene (lj, damping; periodic, serial)``."""
    s = kernel.structure
    effects = ", ".join(e.name for e in kernel.effects) or "no effects"
    parts = ["periodic" if s.periodic else "closed box", "parallel" if s.parallel else "serial"]
    if s.sort:
        parts.append("sorted by cell")
    return f"the step kernel for this kind of scene ({effects}; {', '.join(parts)})"
