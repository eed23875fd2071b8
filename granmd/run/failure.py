"""A write the system refused (full disk, quota, file-size limit, read-only): the one line it
ends a run with, and the check that keeps ``--resume`` from touching a file it could not grow."""

from __future__ import annotations

import errno
import os

from granmd.errors import OutputError
from granmd.io import checkpoint
from granmd.io.writer import WriteFailed

#: What to do about a refused write, by errno, before running again.
REMEDY = {errno.ENOSPC: "free space", errno.EDQUOT: "free space or raise the quota",
          errno.EFBIG: "raise the file size limit (or write elsewhere)",
          errno.EROFS: "make the file system writable"}
#: Bytes ``--resume`` wants free (and below the file size limit) before it touches the file:
#: with less it would fail at its first flush, so it refuses with the file untouched.
RESUME_ROOM = 1 << 20


def write_failed(err: WriteFailed, path: str, step: int, output, kernel) -> OutputError:
    """The one line for a write the system refused, once the appender is stopped and the file
    (``output``, a RunOutput) closed without writing more; it names the checkpoint the file
    holds now."""
    published = output.published
    output.abandon()
    where = f"{err.cause} writing {path} at step {step}"
    remedy = REMEDY.get(err.errno, "fix the cause")
    if not published:
        return OutputError(f"{where}, before its first checkpoint: nothing was kept "
                           f"({path}.new removed); {remedy} and run again")
    return OutputError(f"{where}; {_kept(path, kernel)}; {remedy} and run with --resume")


def _kept(path: str, kernel) -> str:
    """What the closed file holds: its checkpoint read back as ``--resume`` reads it."""
    try:
        import h5py

        with h5py.File(path, "r") as f:
            ck = checkpoint.read(f, kernel)
    except Exception as err:  # the line must come out whatever the file became
        return f"its checkpoint cannot be read back ({' '.join(str(err).split())[:200]})"
    if ck is None:
        return "it holds no whole checkpoint"
    return f"the last checkpoint (step {ck.step}) is intact"


def room_to_resume(path: str, step: int) -> None:
    """Refuse ``--resume`` before touching the file when its file system is (nearly) full or
    the file is at the file size limit: the first flush would fail."""
    tail = (f"the last checkpoint (step {step}) is untouched; {{remedy}} and run with "
            f"--resume")
    try:
        st = os.statvfs(os.path.dirname(os.path.abspath(path)))
        free = st.f_bavail * st.f_frsize
    except (OSError, AttributeError):
        free = None
    if free is not None and free < RESUME_ROOM:
        raise OutputError(f"no space left on device for {path} ({free} bytes free); "
                          + tail.format(remedy=REMEDY[errno.ENOSPC]))
    try:
        import resource

        limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        size = os.path.getsize(path)
    except (ImportError, OSError, ValueError):
        return
    if limit != resource.RLIM_INFINITY and size + RESUME_ROOM > limit:
        raise OutputError(f"file too large: {path} ({size} bytes) is at the file size "
                          f"limit ({limit} bytes); " + tail.format(remedy=REMEDY[errno.EFBIG]))
