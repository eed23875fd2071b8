"""The numba cache shared by processes (a sweep's workers, the suite's two processes): two
processes saving many signatures of one function into one cache at once leave every signature's
index entry on its own code, none lost (granmd/jit.py: the index and data files are written
under a lock; numba alone numbers a new entry from the index it read, so two writers at once can
take one number and leave an entry on the other's code)."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from granmd.jit import _LockedCacheFile

#: Entries each process saves. With numba's unlocked IndexDataCacheFile two such writers lost 26-66
#: of the 300 entries and left 4-17 on another entry's data in each of three tries (numba 0.68, a
#: 2-core machine); locked, none.
ENTRIES = 150

WRITER = textwrap.dedent('''
    import pathlib, sys, time
    from granmd.jit import _LockedCacheFile
    where, me, other, n = pathlib.Path(sys.argv[1]), sys.argv[2], sys.argv[3], int(sys.argv[4])
    cache = _LockedCacheFile(cache_path=str(where), filename_base="f", source_stamp="s")
    (where / f"{me}.ready").touch()
    deadline = time.monotonic() + 60
    while not (where / f"{other}.ready").exists() and time.monotonic() < deadline:
        time.sleep(0.001)
    for i in range(n):
        cache.save((me, i), (me, i, b"x" * 2000))
''')


def test_two_processes_saving_at_once_keep_every_entry_on_its_own_data(tmp_path):
    writers = [subprocess.Popen([sys.executable, "-c", WRITER, str(tmp_path), me, other,
                                 str(ENTRIES)])
               for me, other in (("a", "b"), ("b", "a"))]
    assert [w.wait(timeout=120) for w in writers] == [0, 0]
    cache = _LockedCacheFile(cache_path=str(tmp_path), filename_base="f", source_stamp="s")
    loaded = {(me, i): cache.load((me, i)) for me in "ab" for i in range(ENTRIES)}
    assert all(value is not None for value in loaded.values()), \
        sum(value is None for value in loaded.values())
    assert all(value[:2] == key for key, value in loaded.items())
