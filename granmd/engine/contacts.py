"""Contact history across neighbour-list rebuilds (rotating grains with friction).

Each listed pair p holds its history ``xi[p]`` (aligned with the pair array; a row of the
floats the contact's effects keep: ξ, and ψ with rolling resistance). A rebuild makes a
new pair array, possibly after the grains were reordered in memory. Before it, :func:`collect`
lists every contact with a history (xi ≠ 0) by its grains' memory indices and
:func:`memory_index` notes where each original id sits; after it, :func:`restore` finds each
listed contact's grains at their new indices (through their original ids) and its pair in the
new array (in its lower grain's row, a few pairs long). Working from the contacts rather than
from the new pairs visits the few pairs that touch (0.2–1.2 a grain in a dense flow) instead
of every listed one. A contact whose pair left the list had separated (it was beyond the list
radius, so beyond contact): its history is dropped, as it would have been at its next force
evaluation. A checkpoint stores the histories aligned with the pair array, which a resumed run
rebuilds identically. As LAMMPS ``fix neigh/history`` does for ``pair granular``, in an
order-independent form.
"""

from __future__ import annotations

import numpy as np

from granmd.jit import jit


@jit
def collect(pairs, npairs, xi):
    """The contacts with history: (lower, upper, value, count), their grains' memory indices
    (lower < upper, as in the pair array) and their rows of ``xi``. Branch-free: whether a pair
    holds a history is a coin toss in a dense flow (15 against 3 ns a grain at N = 65 536)."""
    width = xi.shape[1]
    lower = np.empty(npairs, np.int64)
    upper = np.empty(npairs, np.int64)
    value = np.empty((npairs, width))
    k = 0
    for p in range(npairs):
        lower[k] = pairs[p, 0]
        upper[k] = pairs[p, 1]
        held = False
        for h in range(width):
            value[k, h] = xi[p, h]
            held = held or xi[p, h] != 0.0
        k += 1 if held else 0
    return lower, upper, value, k


@jit
def memory_index(ids):
    """where[id] = the memory index of the grain of original id ``id``."""
    where = np.empty(ids.shape[0], np.int64)
    for i in range(ids.shape[0]):
        where[ids[i]] = i
    return where


@jit
def restore(pairs, npairs, nnb, xi, where, ids, lower, upper, value, count, signs):
    """xi of the new pair array (rows of ``nnb`` pairs, grain after grain): each collected
    contact's history row at its pair, 0 elsewhere. ``where``: :func:`memory_index` before the
    rebuild, ``ids`` the original ids after it. A contact whose grains changed order in memory
    (sorting) has n̂ and t̂ reversed: each history column is multiplied by its ``signs`` entry —
    +1 for ξ (its slip velocity (v_i − v_j)·t̂ − (a_iω_i + a_jω_j) is the same either way), −1
    for the rolling ψ (R_eff(ω_i − ω_j) along t̂ changes sign)."""
    n = ids.shape[0]
    now = np.empty(n, np.int64)  # now[memory index before] = memory index after
    for q in range(n):
        now[where[ids[q]]] = q
    row = np.empty(n + 1, np.int64)
    row[0] = 0
    for i in range(n):
        row[i + 1] = row[i] + nnb[i]
    width = xi.shape[1]
    for p in range(npairs):
        for h in range(width):
            xi[p, h] = 0.0
    for c in range(count):
        i, j = now[lower[c]], now[upper[c]]
        a = min(i, j)
        b = max(i, j)
        for p in range(row[a], row[a + 1]):
            if pairs[p, 1] == b:
                for h in range(width):
                    xi[p, h] = value[c, h] * signs[h] if i > j else value[c, h]
                break


@jit
def forget(i, pairs, npairs, xi):
    """Drop every contact of grain i (memory index): a re-fed grain starts without contacts."""
    for p in range(npairs):
        if pairs[p, 0] == i or pairs[p, 1] == i:
            for h in range(xi.shape[1]):
                xi[p, h] = 0.0
