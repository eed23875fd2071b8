"""Reading a file another process may still be writing: :class:`LiveFile` (opened read-only
without HDF5 file locking, reads retried after reopening the file) and :class:`Series`.

:class:`granmd.io.reader.RunFile` builds on it for granmd's output files.
"""

from __future__ import annotations

import time as _time
from pathlib import Path

import h5py
import numpy as np

from granmd.errors import InputFileError

#: Reads of a file being written are retried this often, RETRY_SECONDS apart, after reopening it.
READ_ATTEMPTS = 8
RETRY_SECONDS = 0.05


def _plain(value):
    """An HDF5 attribute as a plain Python value (bytes → str, numpy scalars → Python)."""
    if isinstance(value, bytes):
        return value.decode("utf-8", "replace")
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()] if value.dtype.kind in "SO" else value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def superblock_version(path: Path) -> int:
    """Version of the HDF5 superblock (at byte 0, 512, 1024, ...); -1 when none is found."""
    with open(path, "rb") as fh:
        offset = 0
        while True:
            fh.seek(offset)
            head = fh.read(9)
            if len(head) < 9:
                return -1
            if head[:8] == HDF5_SIGNATURE:
                return head[8]
            offset = 512 if offset == 0 else 2 * offset


def _attrs(node) -> dict:
    return {key: _plain(node.attrs[key]) for key in node.attrs}


class Series:
    """One time series ``(step, time, value)`` cut to the length all three datasets have."""

    def __init__(self, step: np.ndarray, time: np.ndarray, value: np.ndarray):
        self.step, self.time, self.value = step, time, value

    def window(self, t_from: float | None, t_to: float | None) -> "Series":
        """The samples with ``t_from <= time <= t_to`` (open bounds when None)."""
        keep = np.ones(self.time.shape, bool)
        if t_from is not None:
            keep &= self.time >= t_from
        if t_to is not None:
            keep &= self.time <= t_to
        return Series(self.step[keep], self.time[keep], self.value[keep])

    def __len__(self) -> int:
        return len(self.time)


class LiveFile:
    """An H5MD file opened read-only without locking, as another process may still write it.

    Reads go through :meth:`_read`, which retries a read that fails, or returns what ``valid``
    rejects, after reopening the file (a writer's flush in progress); a time series is read up
    to the length all of its datasets have reached. Use as a context manager.
    Raises :class:`~granmd.errors.InputFileError` (one line) when ``path`` is missing or is not
    HDF5.
    """

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.is_file():
            raise InputFileError(f"{self.path}: no such file")
        try:
            if not h5py.is_hdf5(self.path):
                raise InputFileError(f"{self.path}: not an HDF5 file")
            self._h5 = self._open()
        except OSError as err:
            raise InputFileError(f"{self.path}: cannot be opened as HDF5 ({err})") from None

    def _open(self) -> h5py.File:
        # SWMR reading needs a version-3 superblock (a file written with libver="latest").
        swmr = superblock_version(self.path) >= 3
        return h5py.File(self.path, "r", locking=False, swmr=swmr)

    def _read(self, what: str, read, valid=lambda value: True):
        """``read()``, retried after reopening the file while it fails or ``valid`` says no."""
        reason = "unreadable"
        for attempt in range(READ_ATTEMPTS):
            try:
                value = read()
                if valid(value):
                    return value
                reason = "garbage values"
            except (OSError, RuntimeError, KeyError, ValueError, TypeError) as err:
                reason = str(err).split("(")[0].strip() or type(err).__name__
            _time.sleep(RETRY_SECONDS)
            try:
                self._h5.close()
                self._h5 = self._open()
            except OSError:
                pass
        raise InputFileError(f"{self.path}: cannot read {what} ({reason}); "
                             f"if a run is still writing the file, try again")

    def _contains(self, path: str) -> bool:
        return self._read(path, lambda: path in self._h5)

    def group_attrs(self, path: str) -> dict:
        """Attributes of ``path`` (e.g. :data:`layout.NEIGHBORS`), empty when absent."""
        return self._read(path, lambda: _attrs(self._h5[path]) if path in self._h5 else {})

    def _series(self, path: str) -> Series:
        def read():
            group = self._h5[path]
            if self._h5.swmr_mode:
                for dset in ("step", "time", "value"):
                    group[dset].refresh()
            n = min(group["step"].shape[0], group["time"].shape[0], group["value"].shape[0])
            return Series(np.asarray(group["step"][:n]), np.asarray(group["time"][:n], float),
                          np.asarray(group["value"][:n]))

        return self._read(path, read)

    def _rows(self, paths) -> int:
        """Rows every ``step``, ``time`` and ``value`` of the groups ``paths`` has reached (0
        when a group is missing)."""
        if any(path not in self._h5 for path in paths):
            return 0
        lengths = []
        for path in paths:
            group = self._h5[path]
            for dset in ("step", "time", "value"):
                if self._h5.swmr_mode:
                    group[dset].refresh()
                lengths.append(group[dset].shape[0])
        return min(lengths)

    # -- context manager -------------------------------------------------------------------
    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        self._h5.close()


