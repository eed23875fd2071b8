"""One writer per output file: ``PATH.lock``, held with ``flock`` and naming its holder."""

from __future__ import annotations

import errno
import fcntl
import os
import socket

from granmd.errors import GranmdError, OutputError

#: errno of a file system that refuses to store: read-only, full, over quota, failing.
WRITE_REFUSED = (errno.EROFS, errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EFBIG)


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
            except OSError as err:  # a file system that refuses writes is exit 4, like a full disk
                kind = OutputError if err.errno in WRITE_REFUSED else GranmdError
                raise kind(f"cannot {'write' if kind is OutputError else 'create'} the lock file "
                           f"{self.path}: {err.strerror}") from None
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
            try:
                os.ftruncate(fd, 0)
                os.pwrite(fd, f"{me[0]} {me[1]}\n".encode(), 0)
            except OSError as err:  # a full disk: not even the lock's line fits
                os.close(fd)
                try:
                    os.unlink(self.path)
                except OSError:
                    pass
                raise OutputError(f"cannot write the lock file {self.path}: "
                                  f"{err.strerror}") from None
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
