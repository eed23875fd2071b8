"""Checkpoints: the complete state of a run inside its output file, resumable bit for bit.

Layout (``layout.CHECKPOINT``)::

    /granmd/checkpoint          attrs format = 1, current = "a" | "b",
                                      counters, accumulators, parameters (the kernel's slot
                                      names, so another kernel layout is refused on resume)
        a/, b/                  two slots, written alternately; each holds
            valid               int8: 1 once the slot is completely written and flushed
            step                int64: the step of the saved state
            sizes               int64[2 + L]: rows of frames, observables and each event log
            x v ids f fd xb nnb sc isc prm icnt facc rng hist   the Simulation's arrays
            nbr_flat            int32: the valid neighbour-list entries, row after row
            size mass           grains of several sizes: d/r_c and m per grain (memory order)
            omega theta tq ft   rotating grains: ω, θ, torque, tangential force per grain
            wxi                 rotating grains: each grain's histories with the four walls
            xi                  rotating grains: each listed pair's contact history
            image               periodic box: each grain's image counts (original order)
            nbr_capacity        int64: columns of the neighbour list
            initial_temperature float64

Writing one: the output file is flushed first (so every row that ``sizes`` counts is on disk);
the slot that is not current is marked invalid and flushed, written, marked valid and flushed,
and only then does ``current`` name it (flushed again). A crash at any moment therefore leaves
a whole slot that ``current`` names, or failing that the other one. The datasets of a slot are
created once and then overwritten in place (``nbr_flat`` and ``xi`` are resized) and ``current`` is a
fixed-size attribute modified in place, so checkpoints do not grow the file. Plain HDF5, no
SWMR: the file keeps opening, with every flushed frame, after a crash.

When a run ends (complete or stopped) both slots receive the final state and ``current`` is
"a": the checkpoint group, like the rest of the file, then does not depend on when the
wall-clock checkpoints happened, and ``--resume`` with more ``run.steps`` can extend the run.

Resuming needs the scene that wrote the file: :func:`differences` names the keys that differ,
except :data:`RUN_CONTROL_KEYS`, which only say where and how long to run.
"""

from __future__ import annotations

from dataclasses import dataclass

import h5py
import numpy as np

from granmd.io import layout

FORMAT = 1
SLOTS = ("a", "b")
#: Scene keys a resumed run may change: the output's name, the run's length (extend it) and
#: the wall-clock controls. Every other key must equal the file's ``/parameters``.
RUN_CONTROL_KEYS = ("output.path", "run.steps", "run.checkpoint_every", "run.checkpoint_wall",
                    "run.max_wall")


@dataclass
class Checkpoint:
    """One slot read back: the state for :meth:`Simulation.restore` and the series sizes."""

    slot: str
    step: int
    sizes: dict
    state: dict


def _slot_names(kernel) -> dict[str, np.ndarray]:
    s = kernel.slots
    return {key: np.array(list(table), dtype=h5py.string_dtype())
            for key, table in (("counters", s.counter), ("accumulators", s.accumulator),
                               ("parameters", s.prm))}


def _text_list(value) -> list[str]:
    return [v.decode() if isinstance(v, bytes) else str(v) for v in np.asarray(value).ravel()]


def _current(group) -> str | None:
    cur = group.attrs.get("current")
    if cur is None:
        return None
    cur = cur.decode() if isinstance(cur, bytes) else str(cur)
    return cur if cur in SLOTS else None


class CheckpointWriter:
    """Writes checkpoints of one simulation into an open (writable) output file."""

    def __init__(self, file: h5py.File, kernel):
        self.file = file
        if layout.CHECKPOINT not in file:
            g = file.create_group(layout.CHECKPOINT)
            g.attrs["format"] = FORMAT
            for key, names in _slot_names(kernel).items():
                g.attrs[key] = names
        self.group = file[layout.CHECKPOINT]
        # both slot groups before the first checkpoint: a later checkpoint then writes inside
        # its own slot only, never the group's table of names, which a failed write (no space)
        # could leave naming neither slot
        for name in SLOTS:
            self.group.require_group(name)

    def replace_damaged(self, damaged, whole: str) -> None:
        """After a resume that passed over ``damaged`` slots: make each anew and name
        ``whole`` current, so the next checkpoint writes into a new slot and the whole one
        stays until it has. A slot whose objects cannot even be removed (a garbled header)
        is kept aside as ``damaged_<slot>``, never read again."""
        for name in damaged:
            if name in self.group:
                aside = f"damaged_{name}"
                while aside in self.group:
                    aside += "_"
                self.group.move(name, aside)  # a link renamed: no object of it is read
                try:
                    del self.group[aside]
                except (KeyError, OSError, RuntimeError):
                    pass
            self.group.create_group(name)
        self._set_current(whole)

    def write(self, state: dict, sizes: dict, final: bool = False) -> None:
        """Save ``state`` (from :meth:`Simulation.state`) and ``sizes`` (rows per series)."""
        self.file.flush()
        cur = _current(self.group)
        first = "b" if cur == "a" else "a"
        self._write_slot(first, state, sizes)
        self._set_current(first)
        if final:
            other = "a" if first == "b" else "b"
            self._write_slot(other, state, sizes)
            self._set_current("a")

    def _write_slot(self, name: str, state: dict, sizes: dict) -> None:
        g = self.group.require_group(name)
        if "valid" in g:
            g["valid"][()] = 0
        else:
            g.create_dataset("valid", data=np.int8(0))
        self.file.flush()
        values = dict(state)
        values["sizes"] = np.array([sizes["frames"], sizes["observables"], *sizes["events"]],
                                   dtype=np.int64)
        for key, value in values.items():
            value = np.asarray(value)
            if key in ("nbr_flat", "xi"):
                self._write_resizable(g, key, value)
            elif key in g and g[key].shape == value.shape and g[key].dtype == value.dtype:
                g[key][()] = value
            else:
                if key in g:
                    del g[key]
                g.create_dataset(key, data=value)
        g["valid"][()] = 1
        self.file.flush()

    @staticmethod
    def _write_resizable(g, key: str, value: np.ndarray) -> None:
        """``value`` into a dataset resizable along its first axis (rows of ``value.shape[1:]``)."""
        row = value.shape[1:]
        if key in g and g[key].shape[1:] != row:
            del g[key]
        if key not in g:
            rows = int(min(1 << 18, max(1024, len(value))))
            g.create_dataset(key, shape=(0,) + row, maxshape=(None,) + row, dtype=value.dtype,
                             chunks=(rows,) + row)
        ds = g[key]
        ds.resize(len(value), axis=0)
        if len(value):
            ds[:] = value

    def _set_current(self, name: str) -> None:
        value = np.bytes_(name.encode())
        if "current" in self.group.attrs:
            self.group.attrs.modify("current", value)
        else:
            self.group.attrs.create("current", value)
        self.file.flush()


def read(file: h5py.File, kernel=None) -> Checkpoint | None:
    """The current whole slot of ``file`` (or the other whole one), or None when there is none.
    Only read, not checked: :mod:`granmd.run.checkpoint_check` checks a slot before a resume.

    With ``kernel``, a checkpoint written for other state slots raises InputFileError."""
    for _, found in slots(file, kernel):
        if isinstance(found, Checkpoint):
            return found
    return None


def slots(file: h5py.File, kernel=None) -> list[tuple[str, Checkpoint | str]]:
    """Each slot in the order a resume tries them (the current one first): its
    :class:`Checkpoint` as read, or why it cannot be read. Empty without a checkpoint group.

    With ``kernel``, a checkpoint written for other state slots raises InputFileError."""
    from granmd.errors import InputFileError

    g = file.get(layout.CHECKPOINT)
    if not isinstance(g, h5py.Group):
        return []
    if kernel is not None:
        for key, names in _slot_names(kernel).items():
            try:
                same = key in g.attrs and _text_list(g.attrs[key]) == _text_list(names)
            except Exception:  # a garbled attribute: not this kernel's table either
                same = False
            if not same:
                raise InputFileError(
                    f"{file.filename}: its checkpoint was written by a granmd whose kernel keeps "
                    f"other {key} than this one; it cannot be resumed with this version")
    try:
        cur = _current(g)
    except Exception:
        cur = None
    order = [cur, "b" if cur == "a" else "a"] if cur else list(SLOTS)
    out = []
    for name in order:
        try:
            out.append((name, _read_slot(g[name], name) if name in g else "missing"))
        except Exception as err:  # a slot torn by a crash, or damaged: the other one may be whole
            out.append((name, " ".join(str(err).split())[:160] or type(err).__name__))
    return out


#: What every slot holds besides the Simulation's arrays.
SLOT_SCALARS = ("step", "nbr_capacity", "initial_temperature")


def _read_slot(g, name: str) -> Checkpoint:
    from granmd.simulation import Simulation

    if not isinstance(g, h5py.Group):
        raise ValueError("not a group")
    valid = g.get("valid")
    if not isinstance(valid, h5py.Dataset) or valid.shape != () or valid.dtype.kind not in "iu":
        raise ValueError("its valid flag is missing or not an integer")
    if int(valid[()]) != 1:
        raise ValueError("not completely written (valid = 0)")
    keys = (Simulation.state_names(sized=True, rotating=True, periodic=True)
            + ["nbr_flat", *SLOT_SCALARS])
    state = {}
    for k in keys + ["sizes"]:
        if k not in g:
            continue
        if not isinstance(g[k], h5py.Dataset):
            raise ValueError(f"{k} is not a dataset")
        state[k] = g[k][()]
    for k in ("sizes", "step"):
        if k not in state:
            raise ValueError(f"it lacks {k}")
    rows = np.asarray(state.pop("sizes"))
    step = np.asarray(state["step"])
    if rows.ndim != 1 or len(rows) < 2 or rows.dtype.kind not in "iu" or (rows < 0).any():
        raise ValueError(f"sizes is {rows.dtype}{list(rows.shape)}, not 2 or more row counts")
    if step.shape != () or step.dtype.kind not in "iu" or int(step) < 0:
        raise ValueError(f"step is {step.dtype}{list(step.shape)} = {step!r}, not a step")
    rows = [int(r) for r in rows]
    sizes = {"frames": rows[0], "observables": rows[1], "events": rows[2:]}
    return Checkpoint(slot=name, step=int(step), sizes=sizes, state=state)


def differences(stored: dict, scene) -> list[str]:
    """``key = file value / scene value`` for each scene key the file's ``/parameters`` holds
    differently (or lacks), except :data:`RUN_CONTROL_KEYS`."""
    out = []
    flat = scene.flat()
    for key in list(flat) + [k for k in stored if k not in flat]:
        if key in RUN_CONTROL_KEYS:
            continue
        if key not in stored:
            out.append(f"{key} (not in the file; {flat[key]!r} here)")
        elif key not in flat:
            out.append(f"{key} (only in the file: {_plain(stored[key])!r})")
        elif not _same(stored[key], flat[key]):
            out.append(f"{key} = {_plain(stored[key])!r} in the file, {flat[key]!r} here")
    return out


def run_control_changed(stored: dict, scene) -> bool:
    """Whether ``scene`` sets one of :data:`RUN_CONTROL_KEYS` otherwise than ``stored``."""
    flat = scene.flat()
    return any(k not in stored or not _same(stored[k], flat[k]) for k in RUN_CONTROL_KEYS)


def _plain(value):
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):  # a list key (initial.region), stored as an array
        return value.tolist()
    return value


def _same(stored, value) -> bool:
    """Equal values of the same kind (a bool is not a number here, a text never one; a list
    of numbers equals a list of the same numbers)."""
    stored = _plain(stored)
    if isinstance(stored, list) or isinstance(value, (list, tuple)):
        return (isinstance(stored, list) and isinstance(value, (list, tuple))
                and [float(v) for v in stored] == [float(v) for v in value])
    kinds = [bool if isinstance(v, bool) else str if isinstance(v, str) else float
             for v in (stored, value)]
    return kinds[0] == kinds[1] and stored == value


__all__ = ["Checkpoint", "CheckpointWriter", "read", "slots", "differences", "run_control_changed",
           "RUN_CONTROL_KEYS"]
