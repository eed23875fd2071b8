"""Contact history across neighbour-list rebuilds (rotating grains with friction).

Each listed pair p holds its history ``xi[p]`` (aligned with the pair array). A rebuild makes a
new pair array, possibly after the grains were reordered in memory. Before it, :func:`collect`
gathers every contact with a history (xi ≠ 0) as rows by the lower grain's memory index — the
pair array's own order, so one sequential pass — and :func:`memory_index` notes where each
original id sits; after it, :func:`restore` maps each new pair's grains back to their indices
before the rebuild (through their original ids when the grains were reordered) and looks the
pair up in its lower grain's row (a few contacts each; grains move little between builds, so
the rows are read nearly in order). A pair that left the list had separated (it was beyond the
list radius, so beyond contact): its history is dropped, as it would have been at its next force
evaluation. A checkpoint stores the histories aligned with the pair array, which a resumed run
rebuilds identically. As LAMMPS ``fix neigh/history`` does for ``pair granular``, in an
order-independent form.
"""

from __future__ import annotations

import numpy as np

from granmd.jit import jit


@jit
def collect(pairs, npairs, xi, n):
    """The contacts with history as rows by the lower grain's memory index (the pair array's
    pairs (i, j) have i < j and come row by row): (start[n + 1], partner, value). Branch-free:
    whether a pair holds a history is a coin toss in a dense flow (15 against 3 ns a grain at
    N = 65 536)."""
    start = np.zeros(n + 1, np.int64)
    partner = np.empty(npairs, np.int64)
    value = np.empty(npairs)
    k = 0
    for p in range(npairs):
        held = 1 if xi[p] != 0.0 else 0
        start[pairs[p, 0] + 1] += held
        partner[k] = pairs[p, 1]
        value[k] = xi[p]
        k += held
    for a in range(n):
        start[a + 1] += start[a]
    return start, partner, value


@jit
def memory_index(ids):
    """where[id] = the memory index of the grain of original id ``id``."""
    where = np.empty(ids.shape[0], np.int64)
    for i in range(ids.shape[0]):
        where[ids[i]] = i
    return where


@jit
def restore(pairs, npairs, xi, before, start, partner, value):
    """xi[p] of each new pair: its history from :func:`collect`'s rows, else 0. ``before[q]``:
    the memory index, when the rows were collected, of the grain now at q."""
    for p in range(npairs):
        i, j = before[pairs[p, 0]], before[pairs[p, 1]]
        a = min(i, j)
        b = max(i, j)
        h = 0.0
        for k in range(start[a], start[a + 1]):
            if partner[k] == b:
                h = value[k]
                break
        xi[p] = h


@jit
def indices_before(where, ids):
    """before[q] = where[ids[q]]: the memory index a grain had before a reordering."""
    before = np.empty(ids.shape[0], np.int64)
    for q in range(ids.shape[0]):
        before[q] = where[ids[q]]
    return before


@jit
def forget(i, pairs, npairs, xi):
    """Drop every contact of grain i (memory index): a re-fed grain starts without contacts."""
    for p in range(npairs):
        if pairs[p, 0] == i or pairs[p, 1] == i:
            xi[p] = 0.0
