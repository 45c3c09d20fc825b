"""Stencils, banded solvers, convergence orders and conservation of the Nwogu model."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp
from scipy.linalg import solve_banded

from components.boussinesq import stencils
from components.boussinesq.grid import Coupled, Sponge, Wall, make_grid
from components.boussinesq.nwogu import NwoguParams, u_to_U_matrix
from validation.boussinesq import cases
from validation.boussinesq.oracles import ALPHA, G, c_nwogu, omega_semidiscrete


def test_banded_solve_matches_scipy():
    rng = np.random.default_rng(3)
    n, kl, ku = 40, 2, 3
    A = np.zeros((n, n))
    for d in range(-kl, ku + 1):
        A += np.diag(rng.normal(size=n - abs(d)), d)
    A += np.diag(np.full(n, 0.3))       # not dominant: the solver must pivot
    b = rng.normal(size=n)
    ab = np.zeros((kl + ku + 1, n))
    for i in range(n):
        for j in range(max(0, i - kl), min(n, i + ku + 1)):
            ab[ku + i - j, j] = A[i, j]
    lu = stencils.BandedLU(sp.csr_matrix(A))
    np.testing.assert_allclose(lu.solve(b.copy()), solve_banded((kl, ku), ab, b), rtol=1e-10)


def test_rowband_lu_matches_dense():
    rng = np.random.default_rng(4)
    n = 30
    A = np.diag(np.full(n, 4.0)) + sum(np.diag(rng.uniform(-1, 1, n - d), s * d)
                                       for d in (1, 2, 3) for s in (1, -1))
    band = stencils.to_rowband(sp.csr_matrix(A), kb=3)
    x = rng.normal(size=n)
    out = np.zeros(n)
    stencils.rowband_matvec(band, x, out)
    np.testing.assert_allclose(out, A @ x, rtol=1e-13)
    assert stencils.rowband_factor(band) > 0
    b = A @ x
    stencils.rowband_solve(band, b)
    np.testing.assert_allclose(b, x, rtol=1e-10)


def test_extrapolated_ghosts_make_one_sided_derivatives():
    # cubics are differentiated exactly at every node, ends included (3rd-order closure)
    x = np.linspace(0.0, 1.0, 21)
    f = 1 + x - 2 * x**2 + 3 * x**3
    a = np.zeros(x.size + 4)
    a[2:-2] = f
    ax, axx = np.zeros(x.size), np.zeros(x.size)
    dx = x[1] - x[0]
    stencils.derivative_fields(a, stencils.GHOST_EXTRAPOLATE, stencils.GHOST_EXTRAPOLATE, 1.0,
                               1 / (12 * dx), 1 / (12 * dx**2), ax, axx)
    np.testing.assert_allclose(ax, 1 - 4 * x + 9 * x**2, atol=1e-10)
    np.testing.assert_allclose(axx, -4 + 18 * x, atol=1e-8)


@pytest.mark.parametrize("left,right", [(Wall(), Wall()), (Sponge(1.0), Coupled()),
                                        (Coupled(), Coupled())])
def test_U_matrix_is_the_kernel_operator(left, right):
    """L u (assembled once) equals u + b1 h^2 u_xx + b2 h (h u)_xx of the stencils, end rows
    aside, over a sloping bed; pentadiagonal, end rows included."""
    bathy = np.array([[0.0, -0.6], [10.0, -0.2]])
    grid = make_grid(0.0, 10.0, 81, bathy, left, right, G)
    p = NwoguParams()
    L = u_to_U_matrix(grid, p)
    u = np.sin(0.7 * grid.x) * np.exp(-0.05 * grid.x)
    lg, rg = grid.ghosts({"wall": 0, "sponge": 0, "coupled": 1})
    inv12dx, inv12dx2 = 1 / (12 * grid.dx), 1 / (12 * grid.dx**2)
    ux, uxx, hux, huxx = (np.zeros(grid.n) for _ in range(4))
    stencils.derivative_fields(grid.extended(u, -1.0), lg, rg, -1.0, inv12dx, inv12dx2, ux, uxx)
    stencils.derivative_fields(grid.extended(grid.h * u, -1.0), lg, rg, -1.0, inv12dx, inv12dx2,
                               hux, huxx)
    expect = u + p.b1 * grid.h**2 * uxx + p.b2 * grid.h * huxx
    np.testing.assert_allclose((L @ u)[1:-1], expect[1:-1], rtol=1e-12, atol=1e-12)
    coo = L.tocoo()
    width = np.abs(coo.col - coo.row).max()
    assert width == 2


def test_space_convergence_order_at_least_3_5():
    """Against Nwogu's continuous dispersion: with every derivative at 4th order the error
    falls 16x per halving of dx (a 2nd-order dispersive stencil shows up as 4x)."""
    def exact(k, h, dx):
        return k * c_nwogu(k, h)

    errs = [cases.standing_wave_error(p, 1600, 1e-12, exact) for p in (10, 20, 40)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders >= 3.5), (errs, orders)


def test_time_convergence_order_at_least_3():
    """Against the exact semi-discrete frequency (the stencils' Fourier symbols), so only
    the time error is left; the corrector is iterated to convergence (tol 1e-12), the
    start-up included."""
    errs = [cases.standing_wave_error(20, n, 1e-12, omega_semidiscrete) for n in (20, 40, 80)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders >= 3.0), (errs, orders)


def test_fnl_is_nwogu_when_linear():
    """For a tiny wave the fully nonlinear model reduces to Nwogu's dispersion."""
    err = cases.standing_wave_error(20, 200, 1e-12, omega_semidiscrete, model="fnl")
    assert err < 1e-3


@pytest.mark.parametrize("model", ["nwogu", "fnl", "nlsw"])
def test_mass_conserved_in_closed_basin(model):
    """Closed basin over a sloping bed, a solitary wave bouncing between walls: the
    trapezoid volume drifts < 1e-8 (relative) per 1000 steps."""
    from components.boussinesq.config import read_settings
    from components.boussinesq.simulation import build

    scene = {"scene": {"g": G},
             "bathymetry": {"points": [[0.0, -0.5], [6.0, -0.5], [12.0, -0.3]]},
             "waves": {"kind": "solitary", "height": 0.05, "x": 3.0},
             "boussinesq": {"model": model, "x0": 0.0, "x1": 12.0, "nx": 241, "dt": 0.01,
                            "left": "wall", "right": "wall"}}
    sim = build(read_settings(scene))
    v0 = sim.monitor.volume(sim.eta)
    m0 = sim.monitor.mass(sim.eta)
    sim.advance(10.0)            # 1000 steps: reflects off both walls
    drift = (sim.monitor.volume(sim.eta) - v0) / v0
    assert abs(drift) < 1e-8
    assert abs(sim.monitor.mass(sim.eta) - m0) / m0 < 1e-8


def test_alpha_constant():
    from components.boussinesq.dispersion import ALPHA as model_alpha
    assert model_alpha == pytest.approx(ALPHA) and ALPHA == pytest.approx(-0.390020, abs=1e-6)
