"""``jit``: numba's ``njit`` for kernel pieces made in factories, with an on-disk cache that works.

numba keys its cache of a closure on the pickled closure cells; a captured jitted function
pickles with a random per-process UUID, so kernels assembled from closures would miss the cache
in every new process. Here each dispatcher gets a UUID derived from its module, name, code and
closure contents (nested dispatchers by their own derived UUID), so the same structure gives the
same key in every process and a second run starts from the cache, while two different functions
(say the periodic and the closed-box displacement, same name, other code) never share one. The
function's qualified name gets the same digest, so compiled code of different kernels never
shares a name (and a cache file) either. An intrinsic pickles with a per-process UUID too, so
one that a cached function reaches (through the globals of any function it calls) gets a
derived one as well (:func:`intrinsic`). numba's own intrinsics pickle their definitions by
value with other intrinsics' per-process UUIDs inside, so a cached kernel does not call them:
:func:`as_tuple` stands in for ``numba.np.unsafe.ndarray.to_fixed_tuple``.

The cache is read and written under a lock (:func:`locked_cache`), as two processes share it
(a sweep's workers, the test suite's two processes).
"""

from __future__ import annotations

import contextlib
import hashlib
import os

from numba import njit
from numba.core.caching import IndexDataCacheFile
from numba.core.dispatcher import Dispatcher
from numba.core.extending import _Intrinsic
from numba.extending import intrinsic as _numba_intrinsic

try:
    import fcntl
except ImportError:  # not POSIX: numba's own unlocked reading and writing
    fcntl = None


def _as_uuid(hexdigest: str) -> str:
    """A UUID-shaped string from a hex digest (numba keys dispatchers and intrinsics on one)."""
    h = hexdigest
    return f"{h[:8]}-{h[8:12]}-{h[12:16]}-{h[16:20]}-{h[20:32]}"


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
        digest = _as_uuid(uid)
        existing = Dispatcher._memo.get(digest)
        if existing is not None:
            return existing
        # A name unique to this function's identity: numba names compiled code (and the
        # environment it reads its constants from) after the qualified name and a per-process
        # counter, so two kernels compiled in different processes could otherwise load from the
        # cache under one name and overwrite each other's environment.
        f.__qualname__ = f"{f.__qualname__}_{uid[:12]}"
        dispatcher = locked_cache(njit(cache=True, **options)(f))
        dispatcher._set_uuid(digest)
        return dispatcher

    return wrap(fn) if fn is not None else wrap


@contextlib.contextmanager
def _flock(index_path: str, how: int):
    """Hold ``flock(how)`` on ``<index>.lock`` beside a cache index; nothing to hold while the
    cache directory does not exist yet (a first load: no index to read either)."""
    try:
        fd = os.open(index_path + ".lock", os.O_RDWR | os.O_CREAT, 0o644)
    except OSError:
        fd = None
    try:
        if fd is not None:
            fcntl.flock(fd, how)
        yield
    finally:
        if fd is not None:
            os.close(fd)


class _LockedCacheFile(IndexDataCacheFile):
    """numba's index and data files of one function, written under an exclusive lock and read
    under a shared one. numba numbers a new signature's data file from the index it read, so two
    processes saving two signatures of one function at once could take the same number and leave
    one signature's index entry pointing at the other's code; and it writes the index before the
    data, so a reader could meet an entry whose file is still the old one."""

    def save(self, key, data):
        with _flock(self._index_path, fcntl.LOCK_EX):
            super().save(key, data)

    def load(self, key):
        with _flock(self._index_path, fcntl.LOCK_SH):
            return super().load(key)


def locked_cache(dispatcher):
    """``dispatcher`` (of ``njit(cache=True)``) with its cache read and written under a lock
    (:class:`_LockedCacheFile`); as it was where there is no ``flock`` or no such cache."""
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    if fcntl is not None and type(cache_file) is IndexDataCacheFile:
        cache_file.__class__ = _LockedCacheFile
    return dispatcher


def intrinsic(fn):
    """numba's ``intrinsic`` with a UUID derived from the function's module, name and code, so
    that it pickles alike in every process (see the module docstring)."""
    made = _numba_intrinsic(fn)
    assert isinstance(made, _Intrinsic)
    code = fn.__code__
    text = f"intrinsic|{fn.__module__}|{fn.__qualname__}|{hashlib.sha256(code.co_code).hexdigest()}"
    made._set_uuid(_as_uuid(hashlib.sha256(text.encode()).hexdigest()))
    return made


@intrinsic
def as_tuple(typingctx, array, length):
    """``as_tuple(a, n)``: (a[0], …, a[n − 1]) of a contiguous 1-D array as a tuple, n a
    compile-time constant. A loop that writes arrays keeps its reads of another array inside
    it (they might alias) and so does not vectorise; reads from a tuple it can hoist."""
    from numba.core import types

    if not isinstance(length, types.IntegerLiteral):
        return None
    n = length.literal_value
    tuple_type = types.UniTuple(array.dtype, n)

    def codegen(context, builder, sig, args):
        data = context.make_array(sig.args[0])(context, builder, args[0]).data
        items = [builder.load(builder.gep(data, [context.get_constant(types.intp, i)]))
                 for i in range(n)]
        return context.make_tuple(builder, sig.return_type, items)

    return tuple_type(array, length), codegen
