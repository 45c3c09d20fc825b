"""point_sums.point_moments (the cell-list loop behind Shepard/MLS point queries) against a
brute-force sum over every particle with the Wendland C2 formula written out here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.sph.bundles import CellGrid, PointFields
from components.sph.neighbours import NeighbourSearch
from components.sph.point_sums import point_moments


def wendland(r: np.ndarray, h: float) -> np.ndarray:
    q = r / h
    return np.where(q < 2.0, 7.0 / (4.0 * math.pi * h * h) * (1 - q / 2) ** 4 * (2 * q + 1), 0.0)


@pytest.mark.parametrize("kind_lo, kind_hi, walls, linear", [
    (0, 2, 0, 1), (0, 2, 1, 0), (0, 0, 0, 1), (2, 2, 0, 0), (0, 2, 1, 1)])
def test_point_moments_match_brute_force(kind_lo: int, kind_hi: int, walls: int,
                                         linear: int) -> None:
    rng = np.random.default_rng(3)
    n, h = 400, 0.05
    x = rng.uniform(0.0, 1.0, n)
    z = rng.uniform(0.0, 0.5, n)
    kind = rng.integers(0, 3, n).astype(np.int32)
    m = rng.uniform(0.5, 1.5, n)
    rho = rng.uniform(990.0, 1010.0, n)
    fa, fb, fc = rng.normal(size=(3, n))
    search = NeighbourSearch(h, capacity=n)
    search.build(n, x, z)
    for px, pz in ((0.31, 0.22), (0.0, 0.0), (-0.05, 0.1), (1.02, 0.49), (0.5, 0.7)):
        got = point_moments(px, pz, CellGrid(search.grid_params, search.cell_start,
                                             search.order), PointFields(kind, x, z, m, rho),
                            fa, fb, fc, kind_lo, kind_hi, walls, linear, h)
        ex, ez = x - px, z - pz
        sel = (kind >= kind_lo) & (kind <= kind_hi) & ((kind != 1) | (walls != 0))
        vw = np.where(sel, wendland(np.hypot(ex, ez), h) * m / rho, 0.0)
        lin = float(linear)
        want = (vw.sum(), lin * (vw * ex).sum(), lin * (vw * ez).sum(),
                lin * (vw * ex * ex).sum(), lin * (vw * ex * ez).sum(),
                lin * (vw * ez * ez).sum(),
                (vw * fa).sum(), lin * (vw * fa * ex).sum(), lin * (vw * fa * ez).sum(),
                (vw * fb).sum(), lin * (vw * fb * ex).sum(), lin * (vw * fb * ez).sum(),
                (vw * fc).sum())
        if (px, pz) == (0.31, 0.22):
            assert np.count_nonzero(vw) >= 5  # an interior point sees several particles
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
