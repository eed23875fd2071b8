"""Read-only access to a granmd output file (paths from :mod:`granmd.io.layout`).

The file may still be open for writing by a running ``granmd run`` or be the remains of a killed
one: it is opened read-only without HDF5 file locking (in SWMR read mode when the file was
written for SWMR),
every time series is cut to the length all of its datasets have reached, and
:attr:`RunFile.partial` says when the run did not finish (``summary.status == "running"`` or no
summary at all).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Iterator

import numpy as np

from granmd.io import layout
from granmd.io import validate
from granmd.io.image_counts import ImageCounts
from granmd.io.live import (HDF5_SIGNATURE, READ_ATTEMPTS, RETRY_SECONDS, LiveFile, Series,
                            _attrs, _plain, superblock_version)
from granmd.errors import InputFileError

__all__ = ["RunFile", "LiveFile", "Series", "superblock_version", "HDF5_SIGNATURE",
           "READ_ATTEMPTS", "RETRY_SECONDS", "TWO_SIXTH", "GARBAGE_BOX_LENGTHS", "_plain",
           "_attrs"]

TWO_SIXTH = 2.0 ** (1.0 / 6.0)
#: A frame value beyond this many box lengths is garbage read from a file being written.
GARBAGE_BOX_LENGTHS = 1e6


class RunFile(ImageCounts, LiveFile):
    """A granmd H5MD output file opened read-only; use as a context manager.

    Raises :class:`~granmd.errors.InputFileError` (one line) when ``path`` is missing, is not
    HDF5, or is HDF5 written by another program."""

    def __init__(self, path: str | Path):
        super().__init__(path)
        creator = self._h5.get("/h5md/creator")
        name = _plain(creator.attrs.get("name")) if creator is not None else None
        if name != "granmd":
            self._h5.close()
            what = f"written by {name!r}" if name else "without an /h5md/creator"
            raise InputFileError(f"{self.path}: not a granmd output file (HDF5 {what})")
        self.parameters = self.group_attrs(layout.PARAMETERS)
        self.summary = self.group_attrs(layout.SUMMARY)
        self.box, self.periodic = self._read("the box", self._read_box)

    # -- what the run was ----------------------------------------------------------------------
    @property
    def status(self) -> str:
        """``summary.status``; ``"running"`` when the summary is missing (the run was cut short)."""
        return str(self.summary.get("status", "running"))

    @property
    def partial(self) -> bool:
        """True when the run did not finish writing (killed, or still running)."""
        return self.status == "running"

    def parameter(self, key: str, default=None):
        """Scene key ``section.key`` as written to ``/parameters``."""
        return self.parameters.get(key, default)

    @property
    def n_particles(self) -> int:
        n = self.parameter("system.n_particles")
        if n is None and self.n_frames:
            n = self._read("the particle count", lambda: self._h5[layout.POSITION]["value"].shape[1])
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
            raise InputFileError(f"{self.path}: /parameters system.n_particles = {n!r} is not a "
                                 f"number of grains")
        return int(n)

    @property
    def diameter(self) -> float:
        """Grain diameter r_c = cutoff_factor·2^(1/6)σ (docs/physics.md)."""
        factor = self.parameter("system.cutoff_factor", 1.0)
        if isinstance(factor, bool) or not isinstance(factor, (int, float)) or \
                not 0.0 < factor < math.inf:
            raise InputFileError(f"{self.path}: /parameters system.cutoff_factor = {factor!r} is "
                                 f"not a positive number")
        return float(factor) * TWO_SIXTH

    def diameters(self) -> np.ndarray:
        """Each grain's diameter d_i (σ), in the order of ``id``: ``/particles/all/diameter``, or
        the base diameter r_c for every grain of a file without it (one size)."""
        return self._per_grain(layout.DIAMETER, self.diameter)

    def masses(self) -> np.ndarray:
        """Each grain's mass m_i, in the order of ``id``: ``/particles/all/mass``, or 1."""
        return self._per_grain(layout.MASS, 1.0)

    def _per_grain(self, path: str, default: float) -> np.ndarray:
        """``path`` as float64[N]; InputFileError (one line) when it is not one positive finite
        number per grain."""
        n = self.n_particles

        def read():
            if path in self._h5:
                return np.asarray(self._h5[path])
            return np.full(n, default)

        values = self._read(path, read)
        if values.shape != (n,):
            held = (f"{values.size} value(s)" if values.ndim == 1
                    else f"an array of shape {values.shape}")
            raise InputFileError(f"{self.path}: {path} holds {held}; it needs one per grain "
                                 f"(system.n_particles = {n})")
        if values.dtype.kind not in "iuf":
            raise InputFileError(f"{self.path}: {path} holds {values.dtype} values, not numbers")
        values = values.astype(float)
        bad = ~(np.isfinite(values) & (values > 0))
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise InputFileError(f"{self.path}: {path} holds {np.count_nonzero(bad)} value(s) "
                                 f"that are not positive finite numbers "
                                 f"(grain {i}: {float(values[i])!r})")
        return values

    @property
    def mean_diameter(self) -> float:
        """Number-mean grain diameter ⟨d⟩ (σ): the length unit of a mixture's aperture (the one
        diameter itself, exactly, when every grain has it)."""
        d = self.diameters()
        return float(d[0]) if d.size and d.max() == d.min() else float(np.mean(d))

    @property
    def polydisperse(self) -> bool:
        """Whether the grains are of more than one size."""
        d = self.diameters()
        return bool(d.size and d.max() > d.min())

    @property
    def aperture_unit(self) -> float:
        """What one unit of ``silo.aperture`` is in σ: the number-mean diameter ⟨d⟩ of a mixture,
        the grain diameter r_c when the grains are of one size."""
        return self.mean_diameter if self.polydisperse else self.diameter

    def scene_toml(self) -> str:
        """The resolved scene the run was made from (``/parameters/scene_toml``); InputFileError
        (one line) when the file holds none."""
        def read():
            if layout.SCENE_TOML not in self._h5:
                return None
            value = self._h5[layout.SCENE_TOML][()]
            return value.decode("utf-8", "replace") if isinstance(value, bytes) else str(value)

        text = self._read(layout.SCENE_TOML, read)
        if text is None:
            raise InputFileError(f"{self.path}: no {layout.SCENE_TOML} (the scene the run was "
                                 f"made from)")
        return text

    def scene(self):
        """The scene of the run (:func:`granmd.config.scene_from_toml_text` of
        :meth:`scene_toml`); InputFileError (one line) when it does not validate or does not
        match the file (grain count, box)."""
        from granmd.config import scene_from_toml_text
        from granmd.errors import GranmdError

        where = f"{self.path}:{layout.SCENE_TOML}"
        try:
            scene = scene_from_toml_text(self.scene_toml(), where)
        except GranmdError as err:
            raise InputFileError(str(err)) from None
        s = scene.system
        if s.n_particles != self.n_particles or (s.lx, s.ly) != self.box:
            raise InputFileError(f"{where}: the scene ({s.n_particles} grains in "
                                 f"{s.lx:g} × {s.ly:g}) does not match the file "
                                 f"({self.n_particles} grains in {self.box[0]:g} × "
                                 f"{self.box[1]:g})")
        return scene

    @property
    def is_silo(self) -> bool:
        return bool(self.parameter("silo.enabled", False))

    @property
    def drains(self) -> bool:
        """Whether grains leave and are re-fed: a silo, or a scene of ``[[sinks]]`` (its
        ``silo_count`` and exit log are the silo's)."""
        return self.is_silo or self.has_observable("silo_count")

    @property
    def aperture(self) -> float:
        """Aperture D in grain diameters (``silo.aperture``; a ``[hopper]``'s
        ``hopper.outlet``, the width between the walls' points)."""
        if not self.is_silo and self.parameter("hopper.enabled", False):
            return float(self.parameter("hopper.outlet", math.nan))
        return float(self.parameter("silo.aperture", math.nan))

    def _read_box(self) -> tuple[tuple[float, float], bool]:
        """Box edges (Lx, Ly) and whether both axes are periodic; refused in one line unless
        two finite edges of at least a grain diameter (:func:`granmd.io.validate.box_edges`)."""
        where = layout.BOX + "/edges"
        if layout.BOX in self._h5 and "edges" in self._h5[layout.BOX]:
            edges = validate.dataset(self._h5, where, self.path)[()]
        else:
            where = "/parameters system.lx, system.ly"
            edges = np.array([self.parameter("system.lx", np.nan),
                              self.parameter("system.ly", np.nan)])
            if edges.dtype.kind not in "iuf":
                edges = np.array([np.nan, np.nan])
        lx, ly = validate.box_edges(self.path, where, edges, self.diameter)
        periodic = not self.is_silo
        if layout.BOX in self._h5:
            boundary = _plain(self._h5[layout.BOX].attrs.get("boundary", ["periodic"]))
            periodic = all(b == "periodic" for b in np.atleast_1d(boundary))
        return (float(lx), float(ly)), periodic

    # -- time series ---------------------------------------------------------------------------
    def has_observable(self, name: str) -> bool:
        return self._contains(layout.observable(name))

    def observable_names(self) -> list[str]:
        """Names of the observables in the file, sorted."""
        return self._read(layout.OBSERVABLES, lambda: sorted(self._h5[layout.OBSERVABLES])
                          if layout.OBSERVABLES in self._h5 else [])

    def budget_signs(self) -> dict[str, float]:
        """The energy-budget terms the file holds and their signs: each observable's
        ``budget_sign`` attribute (files of granmd 0.1.0 carry none: their terms are
        ``layout.BUDGET_SIGNS``)."""
        out = {}
        for name in self.observable_names():
            sign = self.group_attrs(layout.observable(name)).get("budget_sign")
            if sign is not None:
                out[name] = float(sign)
        if not out:
            out = {k: v for k, v in layout.BUDGET_SIGNS.items() if self.has_observable(k)}
        return out

    def observable(self, name: str) -> Series:
        """Observable ``name`` as a :class:`Series` (InputFileError when absent, or when its
        datasets are not finite real numbers in one row each)."""
        path = layout.observable(name)
        if not self._contains(path):
            raise InputFileError(f"{self.path}: no observable '{name}' in the file")
        self._check_series(path, ())
        series = self._series(path)
        validate.finite(self.path, path + "/value", series.value)
        validate.finite(self.path, path + "/time", series.time, "times")
        return series

    def _check_series(self, path: str, row: tuple) -> None:
        """The datasets of time series ``path``: ``step`` integers [F], ``time`` real [F],
        ``value`` real [F, *row]."""
        for name, want, integer in (("step", (None,), True), ("time", (None,), False),
                                    ("value", (None,) + row, False)):
            ds = validate.dataset(self._h5, f"{path}/{name}", self.path)
            validate.real_kind(self.path, f"{path}/{name}", ds.dtype, integer)
            validate.shaped(self.path, f"{path}/{name}", ds.shape, want)

    def _check_frames(self) -> None:
        """Once: the frame series hold N grains' (x, y) (and angles) per frame."""
        if getattr(self, "_frames_checked", False):
            return
        n = self.n_particles
        for path, row in ((layout.POSITION, (n, 2)), (layout.VELOCITY, (n, 2)),
                          (layout.ANGLE, (n,)), (layout.ANGULAR_VELOCITY, (n,))):
            if path in self._h5 or path in (layout.POSITION, layout.VELOCITY):
                if path not in self._h5:
                    raise InputFileError(f"{self.path}: no {path}")
                self._check_series(path, row)
        self._frames_checked = True

    def has_events(self, name: str) -> bool:
        """Whether the file holds the event log ``name`` (``/granmd/events/<name>``)."""
        return self._contains(layout.event_log(name))

    def events(self, name: str) -> dict[str, np.ndarray]:
        """The event log ``name``: its datasets (``step``, ``particle`` and the log's value) by
        name, each read up to the length all of them have reached (InputFileError when absent)."""
        path = layout.event_log(name)
        if not self._contains(path):
            raise InputFileError(f"{self.path}: no event log '{name}' in the file")

        def read():
            group = self._h5[path]
            if self._h5.swmr_mode:
                for dset in group.values():
                    dset.refresh()
            n = min(dset.shape[0] for dset in group.values())
            return {key: np.asarray(dset[:n]) for key, dset in group.items()}

        return self._read(path, read)

    # -- trajectory frames ---------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        """Number of complete position+velocity frames (with their image counts where the file
        holds them)."""
        if layout.POSITION in self._h5 or layout.VELOCITY in self._h5:
            self._check_frames()
        paths = (layout.POSITION, layout.VELOCITY)  # (and the image counts, written after)
        return self._read("the frame count", lambda: self._rows(
            paths + ((layout.IMAGE,) if layout.IMAGE in self._h5 else ())))

    @property
    def frame_times(self) -> np.ndarray:
        return self._read("the frame times", lambda: np.asarray(
            self._h5[layout.POSITION]["time"][: self.n_frames], float))

    @property
    def frame_steps(self) -> np.ndarray:
        """The step of each frame (int64)."""
        return self._read("the frame steps", lambda: np.asarray(
            self._h5[layout.POSITION]["step"][: self.n_frames], np.int64))

    def frame_indices(self, t_from: float | None = None, t_to: float | None = None,
                      every: int = 1) -> np.ndarray:
        """Indices of the frames with ``t_from <= time <= t_to``, every ``every``-th one."""
        times = self.frame_times
        keep = np.ones(times.shape, bool)
        if t_from is not None:
            keep &= times >= t_from
        if t_to is not None:
            keep &= times <= t_to
        return np.flatnonzero(keep)[::every]

    def frame(self, index: int) -> tuple[float, int, np.ndarray, np.ndarray]:
        """Frame ``index`` as ``(time, step, position[N, 2], velocity[N, 2])``."""
        self._check_frames()
        limit = GARBAGE_BOX_LENGTHS * max(self.box)

        def read():
            pos, vel = self._h5[layout.POSITION], self._h5[layout.VELOCITY]
            return (float(pos["time"][index]), int(pos["step"][index]),
                    np.asarray(pos["value"][index], float), np.asarray(vel["value"][index], float))

        def valid(frame):
            # An all-zero frame is a row resized but not yet written: grains never all sit at 0.
            return (all(np.all(np.isfinite(a)) and np.all(np.abs(a) < limit) for a in frame[2:])
                    and np.any(frame[2] != 0.0))

        return self._read(f"frame {index}", read, valid)

    @property
    def rotating(self) -> bool:
        """Whether the frames hold angles and angular velocities (rotating grains)."""
        return self._contains(layout.ANGULAR_VELOCITY)

    def rotation(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """Frame ``index``'s (angle[N] (rad), angular velocity[N] (1/τ, counter-clockwise))."""
        def read():
            return (np.asarray(self._h5[layout.ANGLE]["value"][index], float),
                    np.asarray(self._h5[layout.ANGULAR_VELOCITY]["value"][index], float))

        return self._read(f"the rotation of frame {index}", read,
                          lambda r: all(np.all(np.isfinite(a)) for a in r))

    def frames(self, indices) -> Iterator[tuple[float, int, np.ndarray, np.ndarray]]:
        """Yield the frames ``indices`` one at a time (memory stays one frame)."""
        for index in indices:
            yield self.frame(int(index))

    # -- contact tables (output.contacts_every) --------------------------------------------------
    @property
    def has_contacts(self) -> bool:
        """Whether the run wrote contact tables (``/granmd/contacts``)."""
        return self._contains(layout.CONTACTS)

    def contacts(self):
        """The contact tables (:class:`granmd.io.contacts_io.StoredContacts`)."""
        from granmd.io.contacts_io import StoredContacts

        return self._read("the contact tables", lambda: StoredContacts(self._h5, self.path))

    # -- stored histograms ---------------------------------------------------------------------
    def has_histogram(self, name: str) -> bool:
        return self._contains(f"{layout.HISTOGRAMS}/{name}")

    def histogram(self, name: str) -> tuple[np.ndarray, np.ndarray, dict]:
        """Stored histogram ``name`` (vx, vy or speed) as ``(counts, edges, attrs)``."""
        where = f"{layout.HISTOGRAMS}/{name}"
        counts = validate.dataset(self._h5, where + "/counts", self.path)
        edges = validate.dataset(self._h5, where + "/edges", self.path)
        validate.real_kind(self.path, where + "/counts", counts.dtype)
        validate.real_kind(self.path, where + "/edges", edges.dtype)
        validate.shaped(self.path, where + "/counts", counts.shape, (None,))
        validate.shaped(self.path, where + "/edges", edges.shape, (counts.shape[0] + 1,))

        def read():
            group = self._h5[f"{layout.HISTOGRAMS}/{name}"]
            return (np.asarray(group["counts"][:], float), np.asarray(group["edges"][:], float),
                    _attrs(group))

        return self._read(f"histogram {name}", read)
