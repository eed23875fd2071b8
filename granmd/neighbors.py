"""Verlet neighbour list built in O(N) from a cell list, ordered so that its sums do not
depend on the number of threads.

The list holds the pairs closer than r_list = radius_factor·r_c. It is rebuilt every
``interval`` steps and whenever the largest displacement since the last build exceeds half the
skin r_list − r_c: two grains can then have closed the skin between them, so no interacting
pair is ever missed (Allen & Tildesley §5.3).

Rows. The parallel kernel needs full rows (each grain sums its own force): row i holds first
its neighbours k < i in ascending order, then its neighbours j > i in stencil order, and
``nlow[i]`` is where the second part starts (``gather``). The serial kernel walks only the
j > i part and applies Newton's third law, so the serial builder (``fill``) writes only that
part (``nlow = 0``), in the same stencil order. Both kernels then add the same pair terms to
each grain in the same order — the serial loop's outer index ascends, which is the order of the
k < i part — so serial and parallel runs agree bit for bit.

Stencil. Cells have side ≥ r_list and are numbered row by row; the counting sort puts each
cell's grains in one contiguous range of ``order``, so the three cells of a stencil row are one
range (two at a periodic edge in x). Each grain scans its three rows (−1, 0, +1 in y); a periodic
dimension with fewer than three cells is one cell, so no cell is visited twice.

Locality: from ``neighbors.sort_from`` grains on, the engine reorders the grains in memory by
cell at each build (``sort_and_build``, as LAMMPS's ``atom_modify sort`` does), so a cell's
grains and most of their neighbours sit together in memory, and the serial builder skips the
grains below j in each range without looking at them; ``ids`` keeps each grain's original
index, and everything written (frames, events, the grain named by a fault) uses it.

The list is a 2-D array ``nbr[i, :nnb[i]]``; when a row outgrows it, the builder allocates a
wider one and builds again.
"""

import numpy as np
from numba import prange

from granmd.jit import jit


def make_builder(displacement, periodic: bool, parallel: bool = False):
    """Return ``build(x, lx, ly, r_list, nbr, nnb, nlow) -> nbr`` and
    ``sort_and_build(x, v, ids, lx, ly, r_list, nbr, nnb, nlow) -> nbr`` for one boundary
    kind."""

    @jit(inline="always")
    def row_cell(k, o, nc):
        """Along y, the row k = c + o next to row c, or −1 when it lies outside a closed box or
        repeats the centre of a one-row periodic dimension."""
        if nc == 1:
            return 0 if o == 0 else -1
        if periodic:
            if k < 0:
                return k + nc
            if k >= nc:
                return k - nc
            return k
        return k if 0 <= k < nc else -1

    @jit(inline="always")
    def column_runs(cx, nc):
        """Along x, the columns cx − 1, cx, cx + 1 (in that order, the ones that exist) as two
        runs of adjacent columns a0…b0 then a1…b1 (b1 < a1: none): cell-sorted grains of a run
        lie in one contiguous range, so a stencil row is one or two loops instead of three."""
        if periodic:
            if nc == 1:
                return 0, 0, 1, 0
            if cx == 0:
                return nc - 1, nc - 1, 0, 1
            if cx == nc - 1:
                return nc - 2, nc - 1, 0, 0
            return cx - 1, cx + 1, 1, 0
        return max(cx - 1, 0), min(cx + 1, nc - 1), 1, 0

    @jit(inline="always")
    def upper_run(j, xj, yj, p0, p1, a, x, lx, ly, r_list2, nbr, order, last):
        """fill's inner loop over the cell-sorted positions p0…p1 − 1: the grains i > j within
        r_list, appended to row j from its length a; returns the new length. Branch-free: every
        candidate is written at the row's end and kept by advancing the length (a row that
        outgrows the array only overwrites its last column; the caller then widens the list)."""
        for p in range(p0, p1):
            i = order[p]
            dx, dy = displacement(x[i, 0], x[i, 1], xj, yj, lx, ly)
            keep = (i > j) & (dx * dx + dy * dy < r_list2)
            nbr[j, min(a, last)] = i
            a += keep
        return a

    @jit
    def fill(x, lx, ly, r_list2, nbr, nnb, nlow, order, cell_start, cell_of, ncx, ncy,
             identity):
        """Serial rows: only the j > i part of each row (the part the serial force loop walks),
        in the order gather finds it; nlow = 0. ``identity``: the grains are stored in cell order
        (order[p] = p), so a run's grains below j are skipped without being looked at."""
        n = x.shape[0]
        last = nbr.shape[1] - 1
        for j in range(n):
            nlow[j] = 0
            xj, yj = x[j, 0], x[j, 1]
            c = cell_of[j]
            cy = c // ncx
            a0, b0, a1, b1 = column_runs(c - cy * ncx, ncx)
            lo = j + 1 if identity else 0
            a = 0
            for oy in range(-1, 2):
                ky = row_cell(cy + oy, oy, ncy)
                if ky < 0:
                    continue
                base = ky * ncx
                a = upper_run(j, xj, yj, max(cell_start[base + a0], lo),
                              cell_start[base + b0 + 1], a, x, lx, ly, r_list2, nbr, order, last)
                if a1 <= b1:
                    a = upper_run(j, xj, yj, max(cell_start[base + a1], lo),
                                  cell_start[base + b1 + 1], a, x, lx, ly, r_list2, nbr, order,
                                  last)
            nnb[j] = a

    @jit(inline="always")
    def gather_run(i, xi, yi, p0, p1, m, x, lx, ly, r_list2, nbr, order, cap):
        """gather's inner loop over p0…p1 − 1; returns the row length so far."""
        for p in range(p0, p1):
            j = order[p]
            if j == i:
                continue
            if j > i:
                dx, dy = displacement(x[j, 0], x[j, 1], xi, yi, lx, ly)
            else:
                dx, dy = displacement(xi, yi, x[j, 0], x[j, 1], lx, ly)
            if dx * dx + dy * dy < r_list2:
                if m < cap:
                    nbr[i, m] = j
                m += 1
        return m

    @jit(parallel=True)
    def gather(x, lx, ly, r_list2, nbr, nnb, nlow, order, cell_start, cell_of, ncx, ncy,
               identity):
        """Full rows, each grain building its own (threads write only their own rows): the
        cells around grain i are visited in fill's order, so the j > i entries come in fill's
        order; the j < i entries are moved to the front in ascending order, the j > i ones
        keeping theirs. (``identity`` is unused: a full row needs both sides of every range.)"""
        n = x.shape[0]
        cap = nbr.shape[1]
        for i in prange(n):
            xi, yi = x[i, 0], x[i, 1]
            c = cell_of[i]
            cy = c // ncx
            a0, b0, a1, b1 = column_runs(c - cy * ncx, ncx)
            m = 0
            for oy in range(-1, 2):
                ky = row_cell(cy + oy, oy, ncy)
                if ky < 0:
                    continue
                base = ky * ncx
                m = gather_run(i, xi, yi, cell_start[base + a0], cell_start[base + b0 + 1], m, x,
                               lx, ly, r_list2, nbr, order, cap)
                if a1 <= b1:
                    m = gather_run(i, xi, yi, cell_start[base + a1], cell_start[base + b1 + 1], m,
                                   x, lx, ly, r_list2, nbr, order, cap)
            nnb[i] = m
            if m > cap:
                continue  # the caller widens the list and builds again
            low = 0
            for t in range(m):
                e = nbr[i, t]
                if e < i:  # insert into the sorted front; the entries behind move up by one
                    q = t
                    while q > low:
                        nbr[i, q] = nbr[i, q - 1]
                        q -= 1
                    while q > 0 and nbr[i, q - 1] > e:
                        nbr[i, q] = nbr[i, q - 1]
                        q -= 1
                    nbr[i, q] = e
                    low += 1
            nlow[i] = low

    fill_rows = gather if parallel else fill

    @jit
    def cells(x, lx, ly, r_list):
        """Counting sort of the grains by cell: order[cell_start[c]:cell_start[c+1]] lie in
        cell c (row-major), each cell's grains in ascending index."""
        n = x.shape[0]
        ncx = max(int(lx / r_list), 1)
        ncy = max(int(ly / r_list), 1)
        if periodic:
            if ncx < 3:
                ncx = 1
            if ncy < 3:
                ncy = 1
        wx = lx / ncx
        wy = ly / ncy
        ncell = ncx * ncy
        cell_of = np.empty(n, np.int64)
        cell_start = np.zeros(ncell + 1, np.int64)
        for i in range(n):
            cx = min(max(int(x[i, 0] / wx), 0), ncx - 1)
            cy = min(max(int(x[i, 1] / wy), 0), ncy - 1)
            c = cy * ncx + cx
            cell_of[i] = c
            cell_start[c + 1] += 1
        for c in range(ncell):
            cell_start[c + 1] += cell_start[c]
        fillp = cell_start[:-1].copy()
        order = np.empty(n, np.int64)
        for i in range(n):
            c = cell_of[i]
            order[fillp[c]] = i
            fillp[c] += 1
        return order, cell_start, cell_of, ncx, ncy

    @jit
    def rows(x, lx, ly, r_list, nbr, nnb, nlow, order, cell_start, cell_of, ncx, ncy, identity):
        """Fill the rows; widen the list and fill again when a row did not fit."""
        n = x.shape[0]
        r_list2 = r_list * r_list
        fill_rows(x, lx, ly, r_list2, nbr, nnb, nlow, order, cell_start, cell_of, ncx, ncy,
                  identity)
        most = 0
        for i in range(n):
            most = max(most, nnb[i])
        if most > nbr.shape[1]:
            nbr = np.empty((n, most + most // 4 + 4), np.int32)
            fill_rows(x, lx, ly, r_list2, nbr, nnb, nlow, order, cell_start, cell_of, ncx, ncy,
                      identity)
        return nbr

    @jit
    def build(x, lx, ly, r_list, nbr, nnb, nlow):
        """The list for the grains as they are stored."""
        order, cell_start, cell_of, ncx, ncy = cells(x, lx, ly, r_list)
        return rows(x, lx, ly, r_list, nbr, nnb, nlow, order, cell_start, cell_of, ncx, ncy,
                    False)

    @jit
    def sort_and_build(x, v, ids, lx, ly, r_list, nbr, nnb, nlow):
        """Reorder the grains in memory by cell (x, v and their original ids together), so that
        grains near in space are near in memory, then build the list on that order (cell c then
        holds the contiguous positions cell_start[c]…, and one counting sort serves both)."""
        n = x.shape[0]
        order, cell_start, cell_of, ncx, ncy = cells(x, lx, ly, r_list)
        xs = x.copy()
        vs = v.copy()
        si = ids.copy()
        cs = cell_of.copy()
        for p in range(n):
            i = order[p]
            x[p, 0] = xs[i, 0]
            x[p, 1] = xs[i, 1]
            v[p, 0] = vs[i, 0]
            v[p, 1] = vs[i, 1]
            ids[p] = si[i]
            cell_of[p] = cs[i]
            order[p] = p
        return rows(x, lx, ly, r_list, nbr, nnb, nlow, order, cell_start, cell_of, ncx, ncy,
                    True)

    return build, sort_and_build


def initial_capacity(n: int, density: float, r_list: float) -> int:
    """Neighbours per grain to allocate at first: 1.5× the mean count in a disk of r_list, + 8."""
    return int(1.5 * density * np.pi * r_list**2) + 8


@jit
def pair_array(nbr, nnb, nlow, pairs):
    """The j > i parts of the rows as one array of pairs (i, j), row after row: the serial force
    loop walks it in one loop, without a loop (and a mispredicted exit) per grain. Returns the
    array (widened when the pairs outgrow it) and the number of pairs."""
    n = nnb.shape[0]
    count = 0
    for i in range(n):
        count += nnb[i] - nlow[i]
    if count > pairs.shape[0]:
        pairs = np.empty((count + count // 4 + 16, 2), np.int32)
    p = 0
    for i in range(n):
        for k in range(nlow[i], nnb[i]):
            pairs[p, 0] = i
            pairs[p, 1] = nbr[i, k]
            p += 1
    return pairs, count
