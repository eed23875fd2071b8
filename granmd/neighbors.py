"""Verlet neighbour list built in O(N) from a cell list, ordered so that its sums do not
depend on the number of threads.

Every grain lists every other grain within r_list = radius_factor·r_c. The list is rebuilt every
``interval`` steps and whenever the largest displacement since the last build exceeds half the
skin r_list − r_c: two grains can then have closed the skin between them, so no interacting
pair is ever missed (Allen & Tildesley §5.3).

Order: the row of grain i holds first its neighbours k < i in ascending order, then its
neighbours j > i (in cell order). The serial force loop walks only the j > i part and applies
Newton's third law (half the pair work); the parallel loop walks whole rows, each grain summing
its own force. Both add the same pair terms to each grain in the same order — the serial loop's
outer index ascends, which is the order of the k < i part — so serial and parallel runs agree
bit for bit. The builder visits each candidate pair once (i > j) and appends j to row i and i to
row j; with the outer loop ascending, each row's k < i part comes out ascending, and it is
complete when the outer loop reaches i: its length there is stored in ``nlow[i]``, where the
serial loop starts.

Locality: from ``neighbors.sort_from`` grains on, the engine reorders the grains in memory by
cell before each build (``sort_by_cell``, as LAMMPS's ``atom_modify sort`` does), so a cell's
grains and most of their neighbours sit together in memory; ``ids`` keeps each grain's original
index, and everything written (frames, events, the grain named by a fault) uses it.

Cells have side ≥ r_list; a periodic dimension with fewer than three cells is one cell, so no
cell is visited twice. The list is a 2-D array ``nbr[i, :nnb[i]]``; when a grain has more
neighbours than the array holds, the builder allocates a wider one and returns it.
"""

import numpy as np
from numba import prange

from granmd.jit import jit


def make_builder(displacement, periodic: bool, parallel: bool = False):
    """Return ``build(x, lx, ly, r_list, nbr, nnb, nlow) -> nbr`` and
    ``sort_by_cell(x, v, ids, lx, ly, r_list)`` for one boundary kind."""

    @jit(inline="always")
    def axis_cell(k, o, nc):
        """Along one axis, the cell k = c + o next to cell c, or −1 when it lies outside a closed
        box or repeats the centre of a one-cell periodic dimension."""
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
    def stencil_cell(cx, cy, o, ncx, ncy):
        """Cell o (0…8: offsets −1, 0, 1 in y, within each −1, 0, 1 in x) around cell (cx, cy),
        or −1 (see axis_cell)."""
        oy = o // 3 - 1
        ox = o % 3 - 1
        ky = axis_cell(cy + oy, oy, ncy)
        kx = axis_cell(cx + ox, ox, ncx)
        if ky < 0 or kx < 0:
            return -1
        return ky * ncx + kx

    @jit
    def fill(x, lx, ly, r_list2, nbr, nnb, nlow, order, cell_start, ncx, ncy, wx, wy):
        n = x.shape[0]
        cap = nbr.shape[1]
        for i in range(n):
            nnb[i] = 0
        for j in range(n):
            nlow[j] = nnb[j]
            xj, yj = x[j, 0], x[j, 1]
            cx = min(max(int(xj / wx), 0), ncx - 1)
            cy = min(max(int(yj / wy), 0), ncy - 1)
            for o in range(9):
                c = stencil_cell(cx, cy, o, ncx, ncy)
                if c >= 0:
                    for p in range(cell_start[c], cell_start[c + 1]):
                        i = order[p]
                        if i <= j:
                            continue
                        dx, dy = displacement(x[i, 0], x[i, 1], xj, yj, lx, ly)
                        if dx * dx + dy * dy < r_list2:
                            a = nnb[j]
                            if a < cap:
                                nbr[j, a] = i
                            nnb[j] = a + 1
                            b = nnb[i]
                            if b < cap:
                                nbr[i, b] = j
                            nnb[i] = b + 1

    @jit(parallel=True)
    def gather(x, lx, ly, r_list2, nbr, nnb, nlow, order, cell_start, ncx, ncy, wx, wy):
        """The same rows as ``fill``, each grain building its own (threads write only their own
        rows): the cells around grain i are visited in fill's order, so the j > i entries come
        in fill's order; the j < i entries are moved to the front in ascending order, the j > i
        ones keeping theirs."""
        n = x.shape[0]
        cap = nbr.shape[1]
        for i in prange(n):
            xi, yi = x[i, 0], x[i, 1]
            cx = min(max(int(xi / wx), 0), ncx - 1)
            cy = min(max(int(yi / wy), 0), ncy - 1)
            m = 0
            for o in range(9):
                c = stencil_cell(cx, cy, o, ncx, ncy)
                if c >= 0:
                    for p in range(cell_start[c], cell_start[c + 1]):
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
        return order, cell_start, ncx, ncy, wx, wy

    @jit
    def sort_by_cell(x, v, ids, lx, ly, r_list):
        """Reorder the grains in memory by cell (x, v and their original ids together), so that
        grains near in space are near in memory; afterwards cell c holds a contiguous range."""
        order = cells(x, lx, ly, r_list)[0]
        xs = x.copy()
        vs = v.copy()
        si = ids.copy()
        for p in range(x.shape[0]):
            i = order[p]
            x[p, 0] = xs[i, 0]
            x[p, 1] = xs[i, 1]
            v[p, 0] = vs[i, 0]
            v[p, 1] = vs[i, 1]
            ids[p] = si[i]

    @jit
    def build(x, lx, ly, r_list, nbr, nnb, nlow):
        n = x.shape[0]
        order, cell_start, ncx, ncy, wx, wy = cells(x, lx, ly, r_list)
        r_list2 = r_list * r_list
        fill_rows(x, lx, ly, r_list2, nbr, nnb, nlow, order, cell_start, ncx, ncy, wx, wy)
        most = 0
        for i in range(n):
            most = max(most, nnb[i])
        if most > nbr.shape[1]:
            nbr = np.empty((n, most + most // 4 + 4), np.int32)
            fill_rows(x, lx, ly, r_list2, nbr, nnb, nlow, order, cell_start, ncx, ncy, wx, wy)
        return nbr

    return build, sort_by_cell


def initial_capacity(n: int, density: float, r_list: float) -> int:
    """Neighbours per grain to allocate at first: 1.5× the mean count in a disk of r_list, + 8."""
    return int(1.5 * density * np.pi * r_list**2) + 8
