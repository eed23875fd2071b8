"""Checks at the boundary where granmd reads an HDF5 file: a dataset's kind, dtype, shape and
finiteness, before any number of it is used, each refusal one line naming the file and the
dataset (:class:`~granmd.errors.InputFileError`, exit 2) — as freud and gsd check what they
are handed. A value is never converted with a warning (complex to real) or a traceback
(compound records, references, text, a group where a dataset belongs).
"""

from __future__ import annotations

import h5py
import numpy as np

from granmd.errors import InputFileError


def describe(dtype: np.dtype) -> str:
    """What a dtype holds, in words."""
    if dtype.names:
        return "compound records"
    if h5py.check_dtype(ref=dtype) is not None:
        return "object references"
    if h5py.check_dtype(vlen=dtype) is not None or dtype.kind in "SUO":
        return "text or objects"
    return {"c": "complex numbers", "b": "booleans", "V": "opaque bytes",
            "M": "dates", "m": "time spans"}.get(dtype.kind, str(dtype))


def dataset(h5: h5py.File, path: str, file=None) -> h5py.Dataset:
    """``h5[path]`` when it is a dataset; else one line naming ``file`` and ``path``."""
    file = h5.filename if file is None else file
    obj = h5.get(path)
    if obj is None:
        raise InputFileError(f"{file}: no {path}")
    if not isinstance(obj, h5py.Dataset):
        raise InputFileError(f"{file}: {path} is a group, not a dataset")
    return obj


def real_kind(file, path: str, dtype: np.dtype, integer: bool = False) -> None:
    """Refuse a dataset whose values are not real numbers (integers with ``integer``)."""
    kinds = "iu" if integer else "iuf"
    if dtype.kind not in kinds or dtype.names:
        want = "integers" if integer else "real numbers"
        raise InputFileError(f"{file}: {path} holds {describe(dtype)}, not {want}")


def shaped(file, path: str, shape: tuple, want: tuple, why: str = "") -> None:
    """Refuse ``shape`` unless it is ``want`` (None in ``want``: any length there)."""
    if len(shape) != len(want) or any(w is not None and s != w for s, w in zip(shape, want)):
        text = "(" + ", ".join("…" if w is None else str(w) for w in want) + \
            ("," if len(want) == 1 else "") + ")"
        raise InputFileError(f"{file}: {path} has shape {tuple(shape)}, granmd needs {text}"
                             f"{'; ' + why if why else ''}")


def finite(file, path: str, values, what: str = "values") -> np.ndarray:
    """``values`` as float64, refused when one is NaN or infinite (naming the first)."""
    with np.errstate(all="ignore"):
        out = np.asarray(values, dtype=np.float64)
    bad = ~np.isfinite(out)
    if bad.any():
        if not out.ndim:
            raise InputFileError(f"{file}: {path} is not finite ({float(out)})")
        where = np.unravel_index(int(np.flatnonzero(bad)[0]), out.shape)
        raise InputFileError(f"{file}: {path} holds non-finite {what} ({int(bad.sum())} of "
                             f"{out.size}, the first at {list(map(int, where))}: "
                             f"{float(out[where])})")
    return out


def real_array(h5: h5py.File, path: str, want: tuple | None = None, file=None,
               index=None, why: str = "") -> np.ndarray:
    """Dataset ``path`` (its row ``index`` when given) as finite float64, after its kind,
    dtype and shape (``want``, of the whole dataset) are checked."""
    file = h5.filename if file is None else file
    ds = dataset(h5, path, file)
    real_kind(file, path, ds.dtype)
    if want is not None:
        shaped(file, path, ds.shape, want, why)
    if index is not None and not (ds.ndim and -ds.shape[0] <= index < ds.shape[0]):
        raise InputFileError(f"{file}: {path} holds no row {index} (shape {ds.shape})")
    return finite(file, path, ds[()] if index is None else ds[index])


def box_edges(file, path: str, edges, diameter: float) -> tuple[float, float]:
    """The box (Lx, Ly) from ``edges``: two finite numbers, each at least one grain diameter
    (as a scene's box must be) and with a finite area."""
    edges = np.asarray(edges)
    real_kind(file, path, edges.dtype)
    shaped(file, path, edges.shape, (2,), "the box edges (Lx, Ly)")
    lx, ly = (float(e) for e in finite(file, path, edges, "box edges"))
    if not (min(lx, ly) >= diameter and np.isfinite(lx * ly)):
        raise InputFileError(f"{file}: {path} = [{lx:.6g}, {ly:.6g}] is no box: each edge must "
                             f"be at least the grain diameter {diameter:.4g}σ, and the area "
                             f"finite")
    return lx, ly
