"""One writer per output file: ``PATH.lock``, held with ``flock`` and naming its holder.

``PATH`` is the output's resolved path (:func:`identity`): every name of one file — a symbolic
link to it, a path through a linked directory — takes the same lock, and a file with hard
links (another name no resolution reaches) is refused. The lock file is opened without
following a link, and one that is not a regular file of one name is refused, so granmd never
writes its line into a file it did not make."""

from __future__ import annotations

import errno
import fcntl
import os
import socket
import stat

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


def identity(output: str) -> str:
    """The path that names the file ``output`` names, whichever link led to it: symbolic links
    resolved (also a link that points to a file not yet made). A file that has other names
    (hard links) is refused: those would take another lock."""
    real = os.path.realpath(output)
    try:
        st = os.stat(real)
    except OSError:
        return real
    if stat.S_ISREG(st.st_mode) and st.st_nlink > 1:
        raise GranmdError(f"output.path {output!r} has {st.st_nlink - 1} other name(s) (hard "
                          f"links): granmd writes only a file that has one name, so that one lock "
                          f"guards it; copy it, or remove the other names")
    return real


class OutputLock:
    """One writer per output file: an exclusive ``flock`` on ``PATH.lock``, which holds the
    writer's ``PID HOST``.

    The kernel drops a flock when its process ends, even by kill -9, so a lock file left by a
    dead process is simply taken over (:attr:`previous` then names it). Where the file system
    has no flock, the PID is checked instead (possible on the same host only)."""

    def __init__(self, output: str, real: str | None = None):
        self.output = output
        real = identity(output) if real is None else real
        # the name as given where no link leads elsewhere (the same file, a shorter message)
        self.path = (output if real == os.path.abspath(output) else real) + ".lock"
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
            fd = self._open()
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
            same = self._names(fd)  # the previous holder may have removed it since our open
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

    def _open(self) -> int:
        """The lock file, created or opened without following a link; refused unless it is a
        regular file of one name (a planted link, FIFO or device: exit 2)."""
        flags = os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
        try:
            st = os.lstat(self.path)
        except OSError:  # absent (or a name the open below refuses, with its reason)
            pass
        else:  # not even opened when it is another kind of file (a device)
            if not (stat.S_ISREG(st.st_mode) or stat.S_ISLNK(st.st_mode)):
                raise GranmdError(f"the lock file {self.path} is not a regular file, which "
                                  f"granmd does not make: remove it (granmd never writes into "
                                  f"it)")
        try:
            fd = os.open(self.path, flags, 0o644)
        except OSError as err:
            if err.errno == errno.ELOOP:
                raise GranmdError(f"the lock file {self.path} is a symbolic link, which granmd "
                                  f"does not make: remove it (granmd never writes through "
                                  f"it)") from None
            # a file system that refuses writes is exit 4, like a full disk
            kind = OutputError if err.errno in WRITE_REFUSED else GranmdError
            raise kind(f"cannot {'write' if kind is OutputError else 'create'} the lock file "
                       f"{self.path}: {err.strerror}") from None
        st = os.fstat(fd)
        what = ("not a regular file" if not stat.S_ISREG(st.st_mode) else
                f"a file with {st.st_nlink - 1} other name(s) (hard links)"
                if st.st_nlink != 1 else "")
        if what:
            os.close(fd)
            raise GranmdError(f"the lock file {self.path} is {what}, which granmd does not make: "
                              f"remove it (granmd never writes into it)")
        return fd

    def _names(self, fd: int) -> bool:
        """Whether ``self.path`` still names the file open as ``fd``."""
        try:
            st, here = os.fstat(fd), os.lstat(self.path)
        except FileNotFoundError:
            return False
        return (st.st_dev, st.st_ino) == (here.st_dev, here.st_ino)

    def release(self) -> None:
        if self.fd is None:
            return
        if self._names(self.fd):  # never another process's lock, nor what replaced ours
            try:
                os.unlink(self.path)
            except FileNotFoundError:
                pass
        os.close(self.fd)
        self.fd = None
