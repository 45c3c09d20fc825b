"""USAW wall state: geometry, segment cell list, pair store, gamma bookkeeping.

A thin adapter over the numba kernels of :mod:`gamma`; it owns the preallocated
arrays so that a time step allocates nothing. Typical use in a scheme::

    walls = UsawWalls(geom, h, capacity)
    walls.update_pairs(x, z, n)           # after the particles moved
    walls.init_gamma(x, z, n, gamma)      # once, exact value
    ...
    walls.step_gamma(x, z, n, gamma, x_old, z_old)   # each step: pairs + ODE (8)
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from components.sph.bundles import SegGrid, Segments, SegPairs
from components.sph.usaw.gamma import (
    WallPairs,
    gamma_exact,
    gamma_trapezoid,
    segment_pairs,
)
from components.sph.usaw.geometry import WallGeometry
from components.sph.usaw.segment_cells import SegmentGrid, build_segment_grid

FArray = NDArray[np.float64]


class UsawWalls:
    def __init__(
        self, geom: WallGeometry, h: float, capacity: int, max_segments: int = 32
    ) -> None:
        self.geom = geom
        self.h = float(h)
        self.grid: SegmentGrid = build_segment_grid(geom, h)
        self.pairs = WallPairs(capacity, max_segments)
        self._ggx_old = np.zeros(capacity)
        self._ggz_old = np.zeros(capacity)
        self._dx = np.zeros(capacity)
        self._dz = np.zeros(capacity)
        self.overflow_events = 0
        self.grid_array = self.grid.as_array()
        self._kind = np.zeros(capacity, dtype=np.int32)  # all fluid for direct use

    # argument tuples for the kernels ------------------------------------------------
    def _grid_args(self) -> SegGrid:
        return SegGrid(self.grid_array, self.grid.start, self.grid.segs)

    def _seg_args(self) -> Segments:
        s = self.geom
        return Segments(s.x0, s.z0, s.x1, s.z1, s.nx, s.nz, s.length)

    def update_pairs(self, x: FArray, z: FArray, n: int) -> None:
        """Rebuild the (particle, segment) pairs and grad gamma_a at positions x, z."""
        p = self.pairs
        over = segment_pairs(
            n, self._kind, x, z, self._grid_args(), self._seg_args(),
            SegPairs(p.seg, p.gw, p.dist, p.count), p.ggx, p.ggz, p.stats, self.h,
        )
        if over:
            self.overflow_events += 1
            raise ValueError(
                f"USAW: {over} particle(s) see more than {p.seg.shape[1]} wall segments "
                "within 2h; raise max_segments or use segments of length ~dr"
            )

    def init_gamma(self, x: FArray, z: FArray, n: int, gamma: FArray) -> None:
        """Exact initial gamma_a (closed form)."""
        s = self.geom
        gamma_exact(
            n, self._kind, x, z, self._grid_args(), self._seg_args(), s.v0, s.v1,
            s.v_angle, gamma, self.h,
        )

    def step_gamma(
        self, x: FArray, z: FArray, n: int, gamma: FArray, x_old: FArray, z_old: FArray
    ) -> None:
        """Advance gamma by the ODE (8) from positions (x_old, z_old) to (x, z); the pair
        store must hold the state at the old positions and is updated to the new ones."""
        p = self.pairs
        self._ggx_old[:n] = p.ggx[:n]
        self._ggz_old[:n] = p.ggz[:n]
        np.subtract(x[:n], x_old[:n], out=self._dx[:n])
        np.subtract(z[:n], z_old[:n], out=self._dz[:n])
        self.update_pairs(x, z, n)
        gamma_trapezoid(gamma, n, self._ggx_old, self._ggz_old, p.ggx, p.ggz, self._dx, self._dz)
