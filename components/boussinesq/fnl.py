"""Fully nonlinear Boussinesq equations of Wei, Kirby, Grilli & Subramanya (1995), 1-D.

Same dependent variable u (at z_alpha = beta h) and reference level as Nwogu
(nwogu.py); the terms of order eps mu^2 and beyond are kept. With a = u_x,
b = (h u)_x, A = u_xx, B = (h u)_xx, z = z_alpha:

  eta_t = E = -M_x + f - w eta,
      M = (h + eta) [u + (z^2/2 - (h^2 - h eta + eta^2)/6) A + (z + (h - eta)/2) B]
  V_t   = F = -g eta_x - u a - P_x - w u,
      P = eta_t (eta a + b) + (z - eta) u B + (z^2 - eta^2)/2 u A + (b + eta a)^2 / 2
  V = U - G,  U = u + z^2/2 A + z B (Nwogu's),  G = [eta^2/2 a + eta b]_x.

Wei et al. integrate U with G_t taken from earlier time levels (U_t = F + G_t)
and keep the constant U -> u matrix. That fixed point diverges once
|eta|/h exceeds ~0.39 (the iteration's factor is G/U ~ (eta/h)/0.39 for short
waves): a solitary wave of a/h = 0.2 meeting a wall stops it. Here V itself is
the prognostic variable, so V -> u solves (L - G_eta(eta)) u = V with the
eta-dependent operator, G written by the product rule
G = eta^2/2 u_xx + eta eta_x u_x + eta (h u)_xx + eta_x (h u)_x, a 5-point
(pentadiagonal) operator assembled and factored at each evaluation; L, the
bathymetry part, is still assembled once. Dropping every eta inside the
brackets, in P and in G gives back Nwogu's model.

The fully nonlinear terms also make grid-scale modes (about 4 points per
wavelength, kh ~ 20) grow at a rate ~ (H/h)^2 sqrt(g h)/dx (found from the
eigenvalues of the linearised semi-discrete operator about a wave train), so a
selective 6th-difference dissipation is on by default (see
stencils.add_selective_dissipation; 1.4e-5 of its peak rate at 20 points per
wavelength).

Parities at a wall (used by the mirrored ghosts): M odd, P even.
Reference: Wei et al., J. Fluid Mech. 294 (1995) 71-92, eqs. (25)-(26) in 1-D.
"""
from __future__ import annotations

import numpy as np
from numba import njit

from components.jit import Specialised

from .bundles import FnlWork, Forcing
from .errors import UnstableRun
from .grid import Grid
from .nwogu import Nwogu, NwoguParams, check_time_step
from .stencils import (
    D1_WEIGHTS,
    D2_WEIGHTS,
    EXTRAP_M1,
    EXTRAP_M2,
    GHOST_MIRROR,
    KB,
    G,
    add_selective_dissipation,
    d1,
    d2,
    fill_ghosts,
    load_state,
    rowband_factor,
    rowband_matvec,
    rowband_solve,
    to_rowband,
)


@njit(cache=True, nogil=True)
def fnl_rhs(eta, u, V, h, beta, sigma, fd, f, E, F, wk):
    """(E, F) = the time derivatives of (eta, V) at the nodes (module doc); ``beta`` sets
    z_alpha = beta h, ``sigma`` the selective dissipation rate (1/s, 0 off), ``fd`` a
    ``bundles.FDStencil``, ``f`` a ``Forcing``, ``wk`` the ``FnlWork`` scratch arrays."""
    lg = fd.lg
    rg = fd.rg
    inv12dx = fd.inv12dx
    inv12dx2 = fd.inv12dx2
    g = fd.g
    src = f.src
    s_amp = f.s_amp
    damp = f.damp
    w_u = wk.w_u
    w_hu = wk.w_hu
    w_eta = wk.w_eta
    w_M = wk.w_M
    w_P = wk.w_P
    w_V = wk.w_V
    w_4 = wk.w_4
    ax = wk.ax
    bx = wk.bx
    axx = wk.axx
    bxx = wk.bxx
    n = eta.size
    load_state(eta, u, h, lg, rg, w_u, w_hu, w_eta)
    for j in range(n):
        i = j + G
        ax[j] = d1(w_u, i, inv12dx)
        bx[j] = d1(w_hu, i, inv12dx)
        axx[j] = d2(w_u, i, inv12dx2)
        bxx[j] = d2(w_hu, i, inv12dx2)
        hj = h[j]
        e = eta[j]
        z = beta * hj
        w_M[i] = (hj + e) * (u[j] + (0.5 * z * z - (hj * hj - hj * e + e * e) / 6.0) * axx[j]
                             + (z + 0.5 * (hj - e)) * bxx[j])
    fill_ghosts(w_M, lg, rg, -1.0)
    for j in range(n):
        i = j + G
        E[j] = -d1(w_M, i, inv12dx) + src[j] * s_amp - damp[j] * eta[j]
        e = eta[j]
        z = beta * h[j]
        s = bx[j] + e * ax[j]
        w_P[i] = (E[j] * s + (z - e) * u[j] * bxx[j] + 0.5 * (z * z - e * e) * u[j] * axx[j]
                  + 0.5 * s * s)
    fill_ghosts(w_P, lg, rg, 1.0)
    for j in range(n):
        i = j + G
        F[j] = (-g * d1(w_eta, i, inv12dx) - u[j] * ax[j] - d1(w_P, i, inv12dx)
                - damp[j] * u[j])
    if sigma > 0.0:
        for j in range(n):
            w_V[j + G] = V[j]
        fill_ghosts(w_V, lg, rg, -1.0)
        add_selective_dissipation(w_eta, lg, rg, 1.0, sigma, E, w_4)
        add_selective_dissipation(w_V, lg, rg, -1.0, sigma, F, w_4)


@njit(cache=True, nogil=True)
def _fold(band, j, m, n, lg, rg, cu, chu, h):
    """Subtract cu u_m + chu (h u)_m from row j, folding a ghost node m into the nodes its
    ghost rule (odd parity: u is odd about a wall) makes it of."""
    if 0 <= m < n:
        band[j, KB + m - j] -= cu + chu * h[m]
        return
    left = m < 0
    d = -m if left else m - (n - 1)
    rule = lg if left else rg
    if rule == GHOST_MIRROR:
        t = d if left else n - 1 - d
        band[j, KB + t - j] += cu + chu * h[t]
    else:
        w = EXTRAP_M1 if d == 1 else EXTRAP_M2
        for q in range(4):              # cubic: the fifth weight is zero
            t = q if left else n - 1 - q
            band[j, KB + t - j] -= w[q] * (cu + chu * h[t])


@njit(cache=True, nogil=True)
def fnl_operator(Lb, eta, h, lg, rg, inv12dx, inv12dx2, w_eta, band):
    """band = L - G_eta(eta) (end rows: identity, from L)."""
    n = eta.size
    band[:, :] = Lb
    for j in range(n):
        w_eta[j + G] = eta[j]
    fill_ghosts(w_eta, lg, rg, 1.0)
    for j in range(1, n - 1):
        e = eta[j]
        ex = d1(w_eta, j + G, inv12dx)
        for k in range(5):
            cu = 0.5 * e * e * D2_WEIGHTS[k] * inv12dx2 + e * ex * D1_WEIGHTS[k] * inv12dx
            chu = e * D2_WEIGHTS[k] * inv12dx2 + ex * D1_WEIGHTS[k] * inv12dx
            _fold(band, j, j - 2 + k, n, lg, rg, cu, chu, h)


class FullyNonlinear(Nwogu):
    """Semidiscretisation for time_abm: X = (eta, V)."""

    name = "fnl"
    label = "fully nonlinear"
    n_work = 8
    factor_once = False         # its V -> u operator depends on eta: assembled per evaluation
    default_dissipation = 0.1

    def __init__(self, grid: Grid, params: NwoguParams, forcing):
        super().__init__(grid, params, forcing)
        self.Lb = to_rowband(self.L)
        self.band = np.zeros_like(self.Lb)
        self._rhs = Specialised(fnl_rhs)
        w, v = self.work, self.work_nodes
        self._work = FnlWork(w[0], w[1], w[2], w[3], w[4], w[5], w[6], v[0], v[1], v[2], v[3])

    @staticmethod
    def check(grid: Grid, dt: float) -> list[str]:
        return check_time_step(grid, dt, "fully nonlinear")

    def _operator(self, eta: np.ndarray) -> None:
        fnl_operator(self.Lb, eta, self.grid.h, self.lg, self.rg, self.inv12dx, self.inv12dx2,
                     self.work[0], self.band)

    def to_state(self, eta: np.ndarray, u: np.ndarray) -> np.ndarray:
        self._operator(eta)
        X = np.zeros((2, self.n))
        X[0] = eta
        rowband_matvec(self.band, u, X[1])
        return X

    def velocity(self, X: np.ndarray, eta: np.ndarray, u: np.ndarray) -> None:
        self._operator(eta)
        if rowband_factor(self.band) < 1e-13:
            i = int(np.argmin(eta))
            raise UnstableRun(float("nan"), float(self.grid.x[i]),
                              "the fully nonlinear V -> u operator is singular",
                              f"eta/h = {eta[i] / self.grid.h[i]:.2f}: a trough this deep is "
                              "outside the model (it needs eta > -0.39 h)")
        u[...] = X[1]
        rowband_solve(self.band, u)

    def evaluate(self, X, t, u, R) -> None:
        self.velocity(X, X[0], u)
        fo = self.forcing
        args = (X[0], u, X[1], self.grid.h, self.params.beta, self.dissipation_rate,
                self.stencil, Forcing(fo.source_shape, fo.amplitude(t), fo.damping), R[0],
                R[1], self._work)
        self._rhs((X, u, R), args)
        self.forcing.ends.override_rhs(X, R, self.grid, t)


__all__ = ["FullyNonlinear", "NwoguParams"]
