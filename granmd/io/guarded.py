"""The output file as HDF5 writes it: a file object that takes a refused write off HDF5's hands.

HDF5 cannot recover from a write the system refuses (no space, quota, file size limit, I/O
error): the failed flush leaves its metadata cache half-flushed, every later flush and close
fails too ("slist already enabled"), and a dataset whose close failed stays registered after
its file is freed, so closing it later — at the latest when the interpreter exits — is a
segmentation fault. So HDF5 never sees a failure: the output file is opened through h5py's
file-object driver on a :class:`GuardedFile`, which writes to the disk until the first refusal
and from then on keeps every write in memory (reads see it), with :attr:`GuardedFile.failure`
set. HDF5 goes on as if the disk had taken the bytes, the run stops at its next check and the
file closes cleanly; the disk keeps exactly what it held when the write failed, as after
kill -9 at that moment — its last checkpoint among it (a slot is named current only after
it is flushed).
"""

from __future__ import annotations

import os


class GuardedFile:
    """``path`` opened for HDF5 (``create``: a new, empty file; ``exclusive``: one that must
    not exist), written with ``pwrite`` and no buffering, so a kill loses no more than it
    would with HDF5's own driver. A symbolic link at ``path`` is never followed (ELOOP)."""

    def __init__(self, path: str, create: bool, exclusive: bool = False):
        flags = os.O_RDWR | os.O_NOFOLLOW | os.O_CLOEXEC | (
            os.O_CREAT | os.O_TRUNC if create else 0) | (os.O_EXCL if exclusive else 0)
        self.path = path
        self.fd = os.open(path, flags, 0o666)  # as any new file: 0666 less the umask
        self.pos = 0
        self.size = os.fstat(self.fd).st_size  # the file's length as HDF5 sees it
        self.failure: OSError | None = None
        self.kept: list[tuple[int, bytes]] = []  # writes after the failure, in order

    # -- what h5py's file-object driver calls -----------------------------------------------------
    def seek(self, offset: int, whence: int = 0) -> int:
        base = {0: 0, 1: self.pos, 2: self.size}[whence]
        self.pos = base + offset
        return self.pos

    def tell(self) -> int:
        return self.pos

    def read(self, n: int = -1) -> bytes:
        n = self.size - self.pos if n is None or n < 0 else n
        buf = bytearray(max(n, 0))
        return bytes(buf[:self.readinto(buf)])

    def readinto(self, buf) -> int:
        view = memoryview(buf).cast("B")
        n = max(0, min(len(view), self.size - self.pos))
        at, done = self.pos, 0
        while done < n:
            got = os.preadv(self.fd, [view[done:n]], at + done)
            if got <= 0:
                break
            done += got
        view[done:n] = bytes(n - done)  # beyond the disk's end: what a sparse file holds
        for start, data in self.kept:  # then the writes the disk did not take
            lo, hi = max(start, at), min(start + len(data), at + n)
            if lo < hi:
                view[lo - at:hi - at] = data[lo - start:hi - start]
        self.pos = at + n
        return n

    def write(self, data) -> int:
        view = memoryview(data).cast("B")
        at, n = self.pos, len(view)
        if self.failure is None:
            try:
                done = 0
                while done < n:
                    done += os.pwrite(self.fd, view[done:], at + done)
            except OSError as err:
                self.failure = err
        if self.failure is not None:
            self.kept.append((at, bytes(view)))
        self.pos = at + n
        self.size = max(self.size, self.pos)
        return n

    def truncate(self, size: int | None = None) -> int:
        size = self.pos if size is None else size
        if self.failure is None:
            try:
                os.ftruncate(self.fd, size)
            except OSError as err:
                self.failure = err
        self.size = size
        return size

    def flush(self) -> None:
        """Nothing to do: every write went to the system at once."""

    # -- granmd's side ---------------------------------------------------------------------------
    def close(self) -> None:
        """After HDF5 closed the file: close the descriptor (the kept writes are dropped)."""
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None
        self.kept = []
