"""Wall time: where chunks end, when a checkpoint is due, when to pause before ``max_wall``.

The trajectory never depends on where chunks end, so every decision here is free to follow the
clock: it only decides how often the file hears from the run.
"""

from __future__ import annotations

import math
import os
import re
import time

from granmd.errors import GranmdError

CHUNK_SECONDS = 0.5
#: The first chunk is this fraction of a chunk at the guessed speed; it measures the real one.
FIRST_CHUNK_FRACTION = 0.1
#: Wall time kept free before ``max_wall`` beyond two checkpoint writes: this fraction of the
#: limit, at least MIN_WALL_MARGIN and at most MAX_WALL_MARGIN seconds (for closing the file
#: and leaving the interpreter).
WALL_MARGIN_FRACTION = 0.01
MIN_WALL_MARGIN, MAX_WALL_MARGIN = 1.0, 60.0

_DURATION = re.compile(r"(\d+(?:\.\d*)?|\.\d+)([dhms])")
_UNIT_SECONDS = {"d": 86400.0, "h": 3600.0, "m": 60.0, "s": 1.0}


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


def parse_duration(text: str, what: str = "--max-wall") -> float:
    """Seconds in ``3h``, ``90m``, ``1h30m``, ``2.5h``, ``45s``, ``2d`` or a plain number of
    seconds."""
    t = text.strip().lower()
    try:
        seconds = float(t)
    except ValueError:
        parts = _DURATION.findall(t)
        if not parts or "".join(a + u for a, u in parts) != t:
            raise GranmdError(f"{what} {text!r}: expected a wall time such as 3h, 90m, 1h30m, "
                              f"45s or a number of seconds") from None
        seconds = sum(float(a) * _UNIT_SECONDS[u] for a, u in parts)
    if not (seconds >= 0.0 and seconds < float("inf")):
        raise GranmdError(f"{what} {text!r}: must be a finite wall time ≥ 0")
    return seconds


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


class Schedule:
    """The run's clock: chunk targets from the measured speed, checkpoints by steps
    (``run.checkpoint_every``, which chunks never cross) or wall seconds
    (``run.checkpoint_wall``), and the wall time left before ``max_wall`` (counted from
    ``started``), which keeps room for two checkpoint writes at their measured cost."""

    def __init__(self, run, max_wall: float | None, started: float, rate: float):
        self.every = run.checkpoint_every
        self.wall_every = run.checkpoint_wall
        self.max_wall = max_wall
        self.started = started
        self.rate = rate  # steps per second: guessed, then measured
        self.measured = False
        self.stepping = 0.0  # seconds inside the kernel
        self.ckpt_seconds = 1.0  # what a checkpoint costs (the slowest recent one)
        self.ckpt_step = 0
        self.ckpt_wall = time.monotonic()

    def wall_left(self) -> float:
        """Seconds the kernel may still step before the wall-time limit (inf without one)."""
        if not self.max_wall:
            return math.inf
        margin = min(MAX_WALL_MARGIN, max(MIN_WALL_MARGIN, WALL_MARGIN_FRACTION * self.max_wall))
        used = time.monotonic() - self.started
        return self.max_wall - used - margin - 2.0 * self.ckpt_seconds

    def next_target(self, step: int, total: int) -> int | None:
        """The step the next chunk advances to, or None when the wall time is used up."""
        left = self.wall_left()
        if left <= 0.0:
            return None
        seconds = min(CHUNK_SECONDS * (1.0 if self.measured else FIRST_CHUNK_FRACTION), left)
        target = min(total, step + max(1, int(self.rate * seconds)))
        if self.every > 0:
            target = min(target, (step // self.every + 1) * self.every)
        return target

    def stepped(self, steps: int, seconds: float) -> None:
        """A chunk of ``steps`` took ``seconds`` in the kernel."""
        self.stepping += seconds
        if steps > 0 and seconds > 0:
            now_rate = steps / seconds
            self.rate = 0.5 * self.rate + 0.5 * now_rate if self.measured else now_rate
            self.measured = True

    def checkpoint_due(self, step: int) -> bool:
        if step == self.ckpt_step:
            return False
        by_steps = self.every > 0 and step % self.every == 0
        by_wall = self.wall_every > 0 and time.monotonic() - self.ckpt_wall >= self.wall_every
        return by_steps or by_wall

    def restart(self, step: int) -> None:
        """The run starts (or resumes) at ``step``: no checkpoint is due there."""
        self.ckpt_step, self.ckpt_wall = step, time.monotonic()

    def checkpointed(self, step: int, began: float) -> None:
        """A checkpoint at ``step``, begun at the ``time.monotonic()`` reading ``began``."""
        now = time.monotonic()
        self.ckpt_seconds = max(now - began, 0.5 * self.ckpt_seconds)
        self.ckpt_step, self.ckpt_wall = step, now
