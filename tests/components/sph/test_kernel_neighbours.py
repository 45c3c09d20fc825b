"""Wendland C2 kernel and the cell-list neighbour search against independent oracles."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from components.sph.kernel import alpha, f_of_r, w_of_r
from components.sph.neighbours import NeighbourSearch


@pytest.mark.parametrize("h", [0.013, 1.0, 7.5])
def test_kernel_normalisation(h):
    # oracle: integral of W over the plane = 1 (quadrature, not the kernel's own sums)
    val, _ = integrate.quad(lambda r: 2 * math.pi * r * w_of_r(r, h), 0.0, 2 * h,
                            epsabs=1e-13, epsrel=1e-13)
    assert abs(val - 1.0) < 1e-6


def test_kernel_formula_and_derivative():
    h = 0.7
    for q in (0.0, 0.3, 1.0, 1.7, 1.999, 2.0, 2.5):
        r = q * h
        ref = 7 / (4 * math.pi * h * h) * (1 - q / 2) ** 4 * (2 * q + 1) if q < 2 else 0.0
        assert w_of_r(r, h) == pytest.approx(ref, rel=1e-14, abs=1e-300)
        if 0 < q < 2:
            eps = 1e-6 * h
            num = (w_of_r(r + eps, h) - w_of_r(r - eps, h)) / (2 * eps)
            assert f_of_r(r, h) * r == pytest.approx(num, rel=1e-6)
    assert alpha(h) == pytest.approx(7 / (4 * math.pi * h * h))


def test_gradient_antisymmetry_and_lattice_sums():
    # grad_i W_ij = -grad_j W_ji exactly; on a regular lattice sum_j V_j grad W = 0 and
    # sum_j V_j (x_j - x_i) grad_x W = 1 (first moment, to lattice error)
    dr, h = 0.01, 0.013
    g = (np.arange(-6, 7) * dr)
    X, Z = np.meshgrid(g, g)
    x, z = X.ravel(), Z.ravel()
    i0 = np.argmin(x * x + z * z)
    r = np.hypot(x - x[i0], z - z[i0])
    f = np.array([f_of_r(ri, h) for ri in r])
    gx = f * (x[i0] - x)
    gz = f * (z[i0] - z)
    assert abs(np.sum(gx)) < 1e-9 and abs(np.sum(gz)) < 1e-9
    m1 = np.sum(dr * dr * (x - x[i0]) * gx)
    assert m1 == pytest.approx(1.0, abs=0.03)  # 0.974 at h/dr = 1.3 (lattice error)
    for k in range(len(x)):
        fk = f_of_r(r[k], h)
        assert fk * (x[i0] - x[k]) == -fk * (x[k] - x[i0])


def brute_force(x, z, rc):
    d2 = (x[:, None] - x[None, :]) ** 2 + (z[:, None] - z[None, :]) ** 2
    np.fill_diagonal(d2, np.inf)
    return [set(np.nonzero(row < rc * rc)[0]) for row in d2]


def check_against_brute(x, z, h):
    ns = NeighbourSearch(h, capacity=8)
    ns.build(x.size, x, z)
    ref = brute_force(x, z, 2 * h)
    for i in range(x.size):
        a, b = ns.nbr_start[i], ns.nbr_start[i + 1]
        got = ns.nbr_j[a:b]
        assert len(set(got)) == len(got)
        assert set(got.tolist()) == ref[i], i
        r = np.hypot(x[i] - x[got], z[i] - z[got])
        assert np.allclose(ns.wij[a:b], [w_of_r(v, h) for v in r], rtol=1e-9, atol=1e-9)
    assert sorted(ns.order[: x.size].tolist()) == list(range(x.size))


def test_neighbours_random_set():
    rng = np.random.default_rng(3)
    x = rng.random(700) * 1.3 - 0.2
    z = rng.random(700) * 0.6
    check_against_brute(x, z, 0.03)


def test_neighbours_on_cell_edges():
    # particles exactly on cell boundaries (multiples of the cell size 2h from the lowest
    # particle) and at exactly r = 2h (excluded: support is open)
    h = 0.25
    g = np.arange(0, 9) * 0.5
    X, Z = np.meshgrid(g, g)
    x = np.concatenate([X.ravel(), X.ravel() + 0.25])
    z = np.concatenate([Z.ravel(), Z.ravel()])
    check_against_brute(x, z, h)


@settings(max_examples=30, deadline=None)
@given(st.integers(2, 120), st.floats(0.01, 0.5), st.integers(0, 2**31 - 1),
       st.booleans())
def test_neighbours_hypothesis(n, h, seed, snap):
    rng = np.random.default_rng(seed)
    x = rng.random(n) * 2.0
    z = rng.random(n) * 1.0
    if snap:  # put particles on a lattice of pitch h: many exact cell-edge and r = 2h cases
        x = np.round(x / h) * h
        z = np.round(z / h) * h
    check_against_brute(x, z, h)


def test_neighbours_beyond_the_candidate_mask():
    # > 128 candidates per particle (dense cluster): the fill pass re-tests by distance
    rng = np.random.default_rng(5)
    x = rng.random(400) * 0.5
    z = rng.random(400) * 0.5
    check_against_brute(x, z, 0.2)


@pytest.mark.parametrize("n", [0, 1, 7, 9, 1000])
@pytest.mark.parametrize("ncx, ncz", [(1, 1), (2, 1), (3, 2), (3, 3), (40, 30)])
def test_cell_sort_is_a_stable_sort_by_cell(n, ncx, ncz):
    """The counting sort (its prefix in NCHUNK blocks of cells, in parallel) against a
    stable argsort of the cell indices, with fewer cells than chunks and no particle too."""
    import numba

    from components.sph.neighbours import NCHUNK, cell_sort

    rng = np.random.default_rng(n + 7 * ncx + ncz)
    x = rng.uniform(0.0, ncx, n)
    z = rng.uniform(0.0, ncz, n)
    cell = np.zeros(n, dtype=np.int32)
    counts = np.zeros((NCHUNK, ncx * ncz), dtype=np.int32)
    cell_start = np.zeros(ncx * ncz + 1, dtype=np.int64)
    order = np.zeros(n, dtype=np.int64)
    block = np.zeros(NCHUNK + 1, dtype=np.int64)
    want_cell = np.minimum(x.astype(int), ncx - 1) + ncx * np.minimum(z.astype(int), ncz - 1)
    for threads in sorted({1, numba.get_num_threads()}):     # ends on the worker's own
        numba.set_num_threads(threads)
        cell_sort(n, x, z, 0.0, 0.0, 1.0, ncx, ncz, cell, counts, cell_start, order, block)
        assert np.array_equal(cell, want_cell)
        assert np.array_equal(order, np.argsort(want_cell, kind="stable"))
        assert np.array_equal(cell_start, np.r_[0, np.cumsum(np.bincount(
            want_cell, minlength=ncx * ncz))])
