"""Slab decomposition along x: rank r owns the particles with ``bounds[r] <= x < bounds[r+1]``.

``bounds`` has ``size + 1`` entries, the outer two -inf and +inf, so every x has exactly one
owner. Slabs are balanced by particle count (fluid, wall and buffer rows alike: every row
takes part in the neighbour search and the pair loops). The load is checked every
``CHECK_EVERY`` steps; when the largest rank holds more than ``IMBALANCE_RATIO`` times the
mean count the bounds are recomputed from a global histogram of x (``HIST_BINS`` bins over
the owned x range, summed over ranks) and the particles migrate to their new owners.

Inner bounds stay inside ``limits`` (``open_boundary.config.rank_limits``: the first rank
keeps the inlet buffer and the fluid beside it, the last the outlet), so the open boundary
works on one rank's rows; the balance is the best such cut.
"""

from __future__ import annotations

import numpy as np
from mpi4py import MPI

IMBALANCE_RATIO = 1.10  # re-balance when max(count) / mean(count) exceeds this
CHECK_EVERY = 20        # steps between load checks (one allgather of one integer)
HIST_BINS = 4096        # histogram resolution of the re-balance (one allreduce)


def quantile_bounds(x: np.ndarray, size: int) -> np.ndarray:
    """Bounds splitting the positions ``x`` (all particles) into ``size`` equal counts."""
    b = np.empty(size + 1)
    b[0], b[-1] = -np.inf, np.inf
    if size > 1:
        xs = np.sort(np.asarray(x, dtype=np.float64))
        k = (np.arange(1, size) * xs.size) // size
        b[1:-1] = xs[np.minimum(k, xs.size - 1)]
    return b


class SlabDecomposition:
    def __init__(self, comm: MPI.Comm) -> None:
        self.comm = comm
        self.rank = comm.Get_rank()
        self.size = comm.Get_size()
        self.bounds = np.array([-np.inf, *([0.0] * (self.size - 1)), np.inf])
        self.rebalances = 0
        self.imbalance = 1.0
        self.limits = (-np.inf, np.inf)

    def _clamp(self, b: np.ndarray) -> np.ndarray:
        b[1:-1] = np.clip(b[1:-1], *self.limits)
        return b

    def set_from_all(self, x_all: np.ndarray) -> None:
        """Initial bounds from every particle's x (each rank holds the same full set)."""
        self.bounds = self._clamp(quantile_bounds(x_all, self.size))

    @property
    def lo(self) -> float:
        return float(self.bounds[self.rank])

    @property
    def hi(self) -> float:
        return float(self.bounds[self.rank + 1])

    def owner(self, x: np.ndarray) -> np.ndarray:
        """Rank owning each x (int64)."""
        return np.searchsorted(self.bounds[1:-1], x, side="right").astype(np.int64)

    def owns(self, x: np.ndarray) -> np.ndarray:
        return (x >= self.lo) & (x < self.hi)

    def check_balance(self, n_owned: int, x_owned: np.ndarray) -> bool:
        """Collective: measure the imbalance; re-balance (new bounds) above the ratio.

        Returns True when the bounds changed (the caller migrates)."""
        counts = np.array(self.comm.allgather(int(n_owned)), dtype=np.float64)
        mean = counts.mean()
        self.imbalance = float(counts.max() / mean) if mean > 0 else 1.0
        if self.size == 1 or self.imbalance <= IMBALANCE_RATIO:
            return False
        lo = self.comm.allreduce(float(x_owned.min()) if x_owned.size else np.inf, MPI.MIN)
        hi = self.comm.allreduce(float(x_owned.max()) if x_owned.size else -np.inf, MPI.MAX)
        edges = np.linspace(lo, hi + 1e-9 * max(1.0, abs(hi)), HIST_BINS + 1)
        hist = np.histogram(x_owned, bins=edges)[0].astype(np.int64)
        total = np.empty_like(hist)
        self.comm.Allreduce(hist, total, op=MPI.SUM)
        cum = np.cumsum(total)
        target = (np.arange(1, self.size) * cum[-1]) / self.size
        k = np.searchsorted(cum, target, side="left")
        new = self.bounds.copy()
        new[1:-1] = edges[np.minimum(k + 1, HIST_BINS)]
        self._clamp(new)
        if np.array_equal(new, self.bounds):
            return False
        self.bounds = new
        self.rebalances += 1
        return True
