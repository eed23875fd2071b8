"""``initial.file``: the start read from the last frame of an H5MD file, checked at the boundary.

Every dataset read is checked before a number of it is used (:mod:`granmd.io.validate`): it is
a dataset (not a group), of real numbers (not complex, compound, references or text), of the
shape the scene needs, finite; the last frame of the positions is the last frame of the
velocities (the same number of frames, and the same step where the file has steps); the
velocities' kinetic energy is finite. Each refusal is one line naming ``initial.file``'s path
and the dataset.
"""

from __future__ import annotations

import os

import h5py
import numpy as np

from granmd.errors import InputFileError
from granmd.io import layout
from granmd.io import validate


def read_initial_file(scene) -> tuple[np.ndarray, np.ndarray, dict]:
    """Positions, velocities and the per-grain arrays (diameter, mass, and for rotating grains
    angle and angular velocity where the file has them) of the last frame of an H5MD file;
    N and box must match the scene."""
    file = scene.initial.file
    where = f"initial.file {file!r}"
    if os.path.isdir(file):
        raise InputFileError(f"{where} is a directory, not an H5MD file")
    if not os.path.isfile(file):
        what = "not a regular file" if os.path.exists(file) else "no such file"
        raise InputFileError(f"{where}: {what}")
    try:
        f = h5py.File(file, "r")
    except (OSError, ValueError) as err:
        reason = " ".join(str(err).split())  # HDF5's messages may hold a newline
        raise InputFileError(f"{where}: cannot open as HDF5 ({reason})") from None
    try:
        with f:
            return _read(f, scene, where)
    except InputFileError:
        raise
    except (OSError, RuntimeError, KeyError, TypeError, ValueError) as err:  # a damaged file
        reason = " ".join(str(err).split())[:200] or type(err).__name__
        raise InputFileError(f"{where}: cannot be read ({reason})") from None


def _read(f: h5py.File, scene, where: str) -> tuple[np.ndarray, np.ndarray, dict]:
    s = scene.system
    n = s.n_particles
    for group in (layout.POSITION, layout.VELOCITY):
        if f.get(group + "/value") is None:
            raise InputFileError(f"{where}: no {layout.POSITION}/value and "
                                 f"{layout.VELOCITY}/value frames")
    need = f"system.n_particles = {n}"
    frames = _frame_count(f, where, (layout.POSITION, layout.VELOCITY), (n, 2), need)
    x = _last(f, where, layout.POSITION, frames)
    v = _last(f, where, layout.VELOCITY, frames)
    with np.errstate(all="ignore"):
        ke = 0.5 * np.sum(v * v)
    if not np.isfinite(ke):
        raise InputFileError(f"{where}: {layout.VELOCITY}/value: the velocities of the last frame "
                             f"are so large their kinetic energy overflows")
    edges = f.get(layout.BOX + "/edges")
    if edges is not None:
        box = layout.BOX + "/edges"
        edges = validate.real_array(f, box, file=where, why="the box edges (Lx, Ly)")
        validate.shaped(where, box, edges.shape, (2,), "the box edges (Lx, Ly)")
        if not np.allclose(edges, [s.lx, s.ly]):
            raise InputFileError(f"{where}: box {edges.tolist()} differs from the scene's "
                                 f"[{s.lx:g}, {s.ly:g}]")
    if (x < 0).any() or (x[:, 0] > s.lx).any() or (x[:, 1] > s.ly).any():
        raise InputFileError(f"{where}: {layout.POSITION}/value: positions lie outside the box")
    per_grain = {}
    for name, path in (("diameter", layout.DIAMETER), ("mass", layout.MASS)):
        if path in f:
            a = validate.real_array(f, path, (n,), file=where, why=need)
            if not (a > 0).all():
                raise InputFileError(f"{where}: {path} holds values that are not positive")
            per_grain[name] = a
    if scene.friction.enabled:  # the rotation of the last frame, where the file has it
        rotation = [(name, path) for name, path in (("angular_velocity", layout.ANGULAR_VELOCITY),
                                                    ("angle", layout.ANGLE))
                    if f.get(path + "/value") is not None]
        if rotation:
            count = _frame_count(f, where, [p for _, p in rotation], (n,), need)
            if count != frames:
                raise InputFileError(f"{where}: {rotation[0][1]}/value has {count} frames, the "
                                     f"positions {frames}: the last frame must be whole")
            for name, path in rotation:
                per_grain[name] = _last(f, where, path, frames)
    return x, v, per_grain


def _frame_count(f: h5py.File, where: str, groups, row: tuple, need: str) -> int:
    """The frames every ``group/value`` holds — the same number in each, and the same last
    step where the groups have steps; each checked as a dataset of real numbers [F, *row]."""
    counts, steps = {}, {}
    for group in groups:
        path = group + "/value"
        ds = validate.dataset(f, path, where)
        validate.real_kind(where, path, ds.dtype)
        if ds.ndim != 1 + len(row) or ds.shape[1:] != row:
            raise InputFileError(f"{where}: {path}: last frame has shape {ds.shape[1:]}, the "
                                 f"scene needs {row} ({need})")
        counts[group] = ds.shape[0]
        step = f.get(group + "/step")
        if isinstance(step, h5py.Dataset) and step.ndim == 1 and step.dtype.kind in "iu" \
                and 0 < step.shape[0] >= ds.shape[0] > 0:
            steps[group] = int(step[ds.shape[0] - 1])
    if len(set(counts.values())) > 1:
        text = ", ".join(f"{g}/value {c}" for g, c in counts.items())
        raise InputFileError(f"{where}: the frame series differ in length ({text} frames): "
                             f"the last frame must be whole")
    if len(set(steps.values())) > 1:
        text = ", ".join(f"{g} {s}" for g, s in steps.items())
        raise InputFileError(f"{where}: the last frames are of different steps ({text})")
    count = next(iter(counts.values()))
    if count == 0:
        raise InputFileError(f"{where}: {groups[0]}/value holds no frame")
    return count


def _last(f: h5py.File, where: str, group: str, frames: int) -> np.ndarray:
    return validate.real_array(f, group + "/value", file=where, index=frames - 1)


def sizes_from_file(scene, per_grain: dict) -> tuple[np.ndarray | None, np.ndarray | None]:
    """(d_i/r_c, m_i) of a start read from a file: its diameters and masses where it has them
    (masses otherwise by ``grains.mass``); (None, None) for one size. A file of several sizes
    needs a scene of several sizes (``grains.dispersity``), and a scene of several sizes a file
    that has them."""
    from granmd.scene import masses_for

    path = scene.initial.file
    rc = scene.cutoff
    d = per_grain.get("diameter")
    if not scene.sized:
        if d is not None and np.any(np.abs(d / rc - 1.0) > 1e-12):
            raise InputFileError(
                f"initial.file {path!r} holds grains of several diameters "
                f"({d.min():.4g}–{d.max():.4g}σ) but grains.dispersity = 'mono': set "
                f"grains.dispersity to the file's kind of mixture to run them")
        m = per_grain.get("mass")
        if m is not None and np.any(m != 1.0):
            raise InputFileError(f"initial.file {path!r} holds masses other than 1 but "
                                 f"grains.dispersity = 'mono' (one size, m = 1)")
        return None, None
    if d is None:
        raise InputFileError(
            f"initial.file {path!r} has no {layout.DIAMETER}: grains.dispersity = "
            f"{scene.grains.dispersity!r} needs the diameters of the file's grains")
    size = d / rc
    m = per_grain.get("mass")
    return size, (masses_for(scene, size) if m is None else m)
