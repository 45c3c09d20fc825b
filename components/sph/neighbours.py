"""Cell-linked-list neighbour search rebuilt by a counting sort, and the pair arrays.

Every step (:meth:`NeighbourSearch.build`):
1. the bounding box of the active particles defines a grid of square cells of side
   ``2h`` (the kernel support), so neighbours of a particle lie in the 3 x 3 cells around it;
2. cell indices are sorted by a parallel *counting sort*: ``NCHUNK`` fixed chunks count
   their particles per cell, an exclusive prefix over (cell, chunk) gives every chunk its
   slots, and the chunks scatter in parallel (stable, deterministic for any thread count,
   O(N + NCHUNK * cells));
3. the pair arrays (CSR) are filled in two parallel passes: count (which also records in a
   128-bit mask per particle which candidates are neighbours) and fill (which computes
   distances only for the marked candidates):
   ``nbr_start[i] .. nbr_start[i+1]`` index ``nbr_j`` (int32), ``wij`` = W(r_ij) and
   ``fij`` with grad_i W_ij = fij (x_i - x_j) — the *precomputed pair symbols* pair
   units consume (see ``units.py``). ``i`` itself is excluded. When no unit of the scheme
   reads the symbols (``Unit.symbols``: the fused force loop and the dummy walls evaluate
   them in place, :mod:`kernel`), ``symbols`` is False and only ``nbr_j`` is filled: the
   symbols are 16 of a pair's 20 bytes.

``order`` (particles sorted by cell) lets the scheme permute the store every few steps so
memory access stays local. Arrays grow by doubling; ``version`` counts reallocations.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from components.jit import Specialised

from .bundles import Box, CellLists, Pairs
from .kernel import SUPPORT, f_of_t, pair_t, symbol_constants, w_of_t

NCHUNK = 8  # counting-sort chunks (>= threads); counts cost NCHUNK x cells x 4 B


@njit(cache=True, parallel=True, nogil=True)
def bounding_box(n, x, z, scratch):
    """The :data:`bundles.Box` of particles ``[0, n)``; ``scratch`` (4, NCHUNK) per chunk."""
    nch = NCHUNK
    lo_x = scratch[0]
    hi_x = scratch[1]
    lo_z = scratch[2]
    hi_z = scratch[3]
    for c in prange(nch):
        a = c * n // nch
        b = (c + 1) * n // nch
        lx, hx, lz, hz = np.inf, -np.inf, np.inf, -np.inf
        for i in range(a, b):
            if x[i] < lx:
                lx = x[i]
            if x[i] > hx:
                hx = x[i]
            if z[i] < lz:
                lz = z[i]
            if z[i] > hz:
                hz = z[i]
        lo_x[c], hi_x[c], lo_z[c], hi_z[c] = lx, hx, lz, hz
    return Box(lo_x.min(), hi_x.max(), lo_z.min(), hi_z.max())


@njit(cache=True, nogil=True)
def _block_total(counts, ka, kb):
    """Particles in cells [ka, kb) over every chunk."""
    t = 0
    for k in range(ka, kb):
        for c in range(counts.shape[0]):
            t += counts[c, k]
    return t


@njit(cache=True, nogil=True)
def _block_prefix(counts, cell_start, ka, kb, s):
    """The exclusive prefix over (cell, chunk) of cells [ka, kb), from s: cell_start of each
    cell, and counts[c, k] replaced by chunk c's first slot in cell k."""
    for k in range(ka, kb):
        cell_start[k] = s
        for c in range(counts.shape[0]):
            t = counts[c, k]
            counts[c, k] = s
            s += t


@njit(cache=True, parallel=True, nogil=True)
def cell_sort(n, x, z, x0, z0, inv_cs, ncx, ncz, cell, counts, cell_start, order, block):
    """Counting sort of particles into cells; fills cell, cell_start[ncell+1], order[n]
    (``block``: NCHUNK + 1 scratch integers)."""
    nch = NCHUNK
    ncell = ncx * ncz
    for c in prange(nch):
        for k in range(ncell):
            counts[c, k] = 0
        a = c * n // nch
        b = (c + 1) * n // nch
        for i in range(a, b):
            cx = int((x[i] - x0) * inv_cs)
            cz = int((z[i] - z0) * inv_cs)
            cx = min(max(cx, 0), ncx - 1)
            cz = min(max(cz, 0), ncz - 1)
            k = cx + ncx * cz
            cell[i] = k
            counts[c, k] += 1
    # the exclusive prefix over (cell, chunk), in NCHUNK blocks of cells: block totals in
    # parallel, their prefix, then each block's own prefix from its offset in parallel
    # (a block's total reads every chunk's counts; tests/components/sph/
    # test_kernel_neighbours.py checks the sort against a stable argsort)
    block[0] = 0
    for q in prange(nch):
        block[q + 1] = _block_total(counts, q * ncell // nch, (q + 1) * ncell // nch)
    for q in range(nch):
        block[q + 1] += block[q]
    for q in prange(nch):
        _block_prefix(counts, cell_start, q * ncell // nch, (q + 1) * ncell // nch, block[q])
    cell_start[ncell] = block[nch]
    for c in prange(nch):
        a = c * n // nch
        b = (c + 1) * n // nch
        for i in range(a, b):
            k = cell[i]
            order[counts[c, k]] = i
            counts[c, k] += 1


@njit(cache=True, parallel=True, nogil=True)
def gather_sorted(n, x, z, order, xs, zs):
    """Positions in cell order, so the candidate loops read memory contiguously."""
    for s in prange(n):
        j = order[s]
        xs[s] = x[j]
        zs[s] = z[j]


@njit(cache=True, parallel=True, nogil=True)
def count_pairs(n, x, z, rc2, cells, nnb, mask):
    """Neighbour counts; bit b of mask[i] marks whether the b-th candidate is a neighbour.

    ``cells`` is a :data:`bundles.CellLists` (ncx, ncz, cell, cell_start, order, xs, zs).
    The 3 cells of a row (cx-1 .. cx+1) are consecutive in cell order: one range per row.
    Candidates beyond the 128 mask bits are re-tested by distance in ``fill_pairs``.
    """
    ncx = cells.ncx
    ncz = cells.ncz
    cell = cells.cell
    cell_start = cells.cell_start
    xs = cells.xs
    zs = cells.zs
    for i in prange(n):
        k = cell[i]
        cx = k % ncx
        cz = k // ncx
        xi = x[i]
        zi = z[i]
        c = 0
        b = 0
        m0 = 0
        m1 = 0
        ka = max(cx - 1, 0)
        kb = min(cx + 1, ncx - 1)
        for jz in range(max(cz - 1, 0), min(cz + 2, ncz)):
            row = ncx * jz
            for s in range(cell_start[row + ka], cell_start[row + kb + 1]):
                ddx = xi - xs[s]
                ddz = zi - zs[s]
                if ddx * ddx + ddz * ddz < rc2:
                    c += 1
                    if b < 64:
                        m0 |= 1 << b
                    elif b < 128:
                        m1 |= 1 << (b - 64)
                b += 1
        nnb[i] = c - 1  # minus i itself (always found at distance 0)
        mask[i, 0] = m0
        mask[i, 1] = m1


@njit(cache=True, nogil=True)
def exclusive_scan(n, nnb, start):
    s = 0
    for i in range(n):
        start[i] = s
        s += nnb[i]
    start[n] = s
    return s


@njit(cache=True, parallel=True, nogil=True)
def fill_pairs(n, x, z, h, rc2, cells, mask, out, symbols):
    """The pair arrays ``out`` (a :data:`bundles.Pairs`: nbr_start from ``exclusive_scan``,
    nbr_j filled, and wij, fij when ``symbols``) of the candidates ``count_pairs`` marked in
    ``mask``; ``cells`` a :data:`bundles.CellLists`."""
    ncx = cells.ncx
    ncz = cells.ncz
    cell = cells.cell
    cell_start = cells.cell_start
    order = cells.order
    xs = cells.xs
    zs = cells.zs
    start = out.nbr_start
    nbr_j = out.nbr_j
    wij = out.wij
    fij = out.fij
    inv_h, cw, cf = symbol_constants(h)
    for i in prange(n):
        k = cell[i]
        cx = k % ncx
        cz = k // ncx
        xi = x[i]
        zi = z[i]
        p = start[i]
        m0 = mask[i, 0]
        m1 = mask[i, 1]
        b = 0
        ka = max(cx - 1, 0)
        kb = min(cx + 1, ncx - 1)
        for jz in range(max(cz - 1, 0), min(cz + 2, ncz)):
            row = ncx * jz
            for s in range(cell_start[row + ka], cell_start[row + kb + 1]):
                if b < 64:
                    hit = (m0 >> b) & 1
                elif b < 128:
                    hit = (m1 >> (b - 64)) & 1
                else:
                    ddx = xi - xs[s]
                    ddz = zi - zs[s]
                    hit = 1 if ddx * ddx + ddz * ddz < rc2 else 0
                b += 1
                if hit:
                    j = order[s]
                    if j != i:
                        nbr_j[p] = j
                        if symbols:
                            t = pair_t(xi - xs[s], zi - zs[s], inv_h)
                            wij[p] = w_of_t(t, cw)
                            fij[p] = f_of_t(t, cf)
                        p += 1


class NeighbourSearch:
    """Cell lists + CSR pair arrays for the active particles of a store."""

    def __init__(self, h: float, capacity: int = 1024, pairs_per_particle: int = 0) -> None:
        self.h = float(h)
        self.cs = SUPPORT * self.h
        self.rc2 = self.cs * self.cs
        self.version = 0
        # whether build fills wij and fij (the first scheme on this search clears it when
        # none of its units reads them), whether the last build did, and the schemes on it
        self.symbols = True
        self.has_symbols = False
        self.schemes = 0
        self._alloc_particles(capacity)
        self.nnz_cap = max(capacity * pairs_per_particle, 16)  # sized at the first build
        self.nbr_j = np.zeros(self.nnz_cap, dtype=np.int32)
        self.wij = np.zeros(self.nnz_cap)
        self.fij = np.zeros(self.nnz_cap)
        self.ncell_cap = 0
        self.counts = np.zeros((NCHUNK, 1), dtype=np.int32)
        self.cell_start = np.zeros(2, dtype=np.int64)
        self.n = 0
        self.nnz = 0
        self.x0 = self.z0 = 0.0
        self.ncx = self.ncz = 1
        self._bbox = np.zeros((4, NCHUNK))
        self._block = np.zeros(NCHUNK + 1, dtype=np.int64)
        self.grid_params = np.zeros(5)  # x0, z0, cs, ncx, ncz of the current grid (in place)
        # the pair kernels through their specialisations (components/jit.py): the positions
        # are the caller's (checked), every other argument is this object's, of fixed types
        self._count = Specialised(count_pairs)
        self._fill = Specialised(fill_pairs)

    def _alloc_particles(self, cap: int) -> None:
        self.cap = cap
        self.cell = np.zeros(cap, dtype=np.int32)
        self.order = np.zeros(cap, dtype=np.int64)
        self.nnb = np.zeros(cap, dtype=np.int32)
        self.xs = np.zeros(cap)
        self.zs = np.zeros(cap)
        self.mask = np.zeros((cap, 2), dtype=np.int64)
        self.nbr_start = np.zeros(cap + 1, dtype=np.int64)

    def grid(self, n: int, x: np.ndarray, z: np.ndarray) -> None:
        lx, hx, lz, hz = bounding_box(n, x, z, self._bbox)
        if not (np.isfinite(lx) and np.isfinite(hx) and np.isfinite(lz) and np.isfinite(hz)):
            raise FloatingPointError("non-finite particle position in neighbour search")
        self.x0 = lx - 1e-9 * max(1.0, abs(lx))
        self.z0 = lz - 1e-9 * max(1.0, abs(lz))
        self.ncx = int((hx - self.x0) / self.cs) + 1
        self.ncz = int((hz - self.z0) / self.cs) + 1
        ncell = self.ncx * self.ncz
        if ncell > self.ncell_cap:
            self.ncell_cap = max(ncell, 2 * self.ncell_cap)
            self.counts = np.zeros((NCHUNK, self.ncell_cap), dtype=np.int32)
            self.cell_start = np.zeros(self.ncell_cap + 1, dtype=np.int64)
            self.version += 1
        self.grid_params[:] = (self.x0, self.z0, self.cs, self.ncx, self.ncz)

    def sort(self, n: int, x: np.ndarray, z: np.ndarray) -> None:
        """Bin the particles into cells (counting sort); no pair arrays."""
        if n > self.cap:
            self._alloc_particles(max(n, 2 * self.cap))
            self.version += 1
        self.n = n
        self.grid(n, x, z)
        cell_sort(n, x, z, self.x0, self.z0, 1.0 / self.cs, self.ncx, self.ncz, self.cell,
                  self.counts, self.cell_start, self.order, self._block)

    def build(self, n: int, x: np.ndarray, z: np.ndarray) -> None:
        """Cell lists and pair arrays for particles ``[0, n)``."""
        self.sort(n, x, z)
        gather_sorted(n, x, z, self.order, self.xs, self.zs)
        cells = CellLists(self.ncx, self.ncz, self.cell, self.cell_start, self.order, self.xs,
                          self.zs)
        self._count((x, z), (n, x, z, self.rc2, cells, self.nnb, self.mask))
        nnz = exclusive_scan(n, self.nnb, self.nbr_start)
        if nnz > self.nnz_cap:
            self.nnz_cap = int(nnz * 1.2) + 64
            self.nbr_j = np.zeros(self.nnz_cap, dtype=np.int32)
            self.wij = np.zeros(self.nnz_cap)
            self.fij = np.zeros(self.nnz_cap)
            self.version += 1
        self.nnz = nnz
        self._fill((x, z), (n, x, z, self.h, self.rc2, cells, self.mask, self.pairs(),
                            self.symbols))
        self.has_symbols = self.symbols

    def pairs(self) -> Pairs:
        """The :data:`bundles.Pairs` (nbr_start, nbr_j, wij, fij) every pair unit takes."""
        return Pairs(self.nbr_start, self.nbr_j, self.wij, self.fij)

    def arrays(self) -> dict[str, np.ndarray]:
        """Grid arrays for units that query points (``grid`` = x0, z0, cs, ncx, ncz)."""
        return {"grid": self.grid_params, "cell_start": self.cell_start, "cell_order": self.order}

    def grid_arrays(self) -> tuple:
        """(x0, z0, cs, ncx, ncz, cell_start, order) for point queries (diagnostics)."""
        return self.x0, self.z0, self.cs, self.ncx, self.ncz, self.cell_start, self.order

    def nbytes(self) -> int:
        arrs = (self.cell, self.order, self.nnb, self.xs, self.zs, self.mask, self.nbr_start,
                self.nbr_j,
                self.wij,
                self.fij, self.counts, self.cell_start)
        return int(sum(a.nbytes for a in arrs))
