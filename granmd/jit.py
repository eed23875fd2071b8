"""``jit``: numba's ``njit`` for kernel pieces made in factories, with an on-disk cache that works.

numba keys its cache of a closure on the pickled closure cells; a captured jitted function
pickles with a random per-process UUID, so kernels assembled from closures would miss the cache
in every new process. Here each dispatcher gets a UUID derived from its module, name, code and
closure contents (nested dispatchers by their own derived UUID), so the same structure gives the
same key in every process and a second run starts from the cache, while two different functions
(say the periodic and the closed-box displacement, same name, other code) never share one. The
function's qualified name gets the same digest, so compiled code of different kernels never
shares a name (and a cache file) either.
"""

from __future__ import annotations

import hashlib

from numba import njit
from numba.core.dispatcher import Dispatcher


def _describe(value) -> str:
    if isinstance(value, Dispatcher):
        return "dispatcher:" + value._uuid
    if isinstance(value, (tuple, list)):
        return "(" + ",".join(_describe(v) for v in value) + ")"
    return f"{type(value).__name__}:{value!r}"


def jit(fn=None, **options):
    """``njit(cache=True, error_model="numpy", **options)`` with a deterministic identity (see
    module docstring). The numpy error model: a float division by zero gives ±inf or NaN (which
    the engine's guards catch) instead of a per-division check that raises inside the kernel."""

    options = {"error_model": "numpy", **options}

    def wrap(f):
        cells = dict(zip(f.__code__.co_freevars, f.__closure__ or ()))
        code = f.__code__
        parts = [f.__module__, f.__qualname__, str(code.co_firstlineno),
                 hashlib.sha256(code.co_code).hexdigest(), repr(code.co_consts),
                 repr(code.co_names), repr(sorted(options.items()))]
        for name, cell in cells.items():
            try:
                parts.append(f"{name}={_describe(cell.cell_contents)}")
            except ValueError:
                raise RuntimeError(f"{f.__qualname__} uses {name!r} before it is defined") from None
        text = "|".join(parts)
        uid = hashlib.sha256(text.encode()).hexdigest()
        digest = f"{uid[:8]}-{uid[8:12]}-{uid[12:16]}-{uid[16:20]}-{uid[20:32]}"
        existing = Dispatcher._memo.get(digest)
        if existing is not None:
            return existing
        # A name unique to this function's identity: numba names compiled code (and the
        # environment it reads its constants from) after the qualified name and a per-process
        # counter, so two kernels compiled in different processes could otherwise load from the
        # cache under one name and overwrite each other's environment.
        f.__qualname__ = f"{f.__qualname__}_{uid[:12]}"
        dispatcher = njit(cache=True, **options)(f)
        dispatcher._set_uuid(digest)
        return dispatcher

    return wrap(fn) if fn is not None else wrap
