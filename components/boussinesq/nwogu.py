"""Nwogu's (1993) extended Boussinesq equations, weakly nonlinear, 1-D.

With u the velocity at z_alpha = beta h (beta = -0.531), h(x) the still-water depth:

  U = u + b1 h^2 u_xx + b2 h (h u)_xx                      b1 = beta^2/2, b2 = beta
  eta_t = E = -[(h + eta) u + a1 h^3 u_xx + a2 h^2 (h u)_xx]_x + f(x,t) - w(x) eta
  U_t   = F = -g eta_x - u u_x - w(x) u
  a1 = beta^2/2 - 1/6, a2 = beta + 1/2; f the internal source, w the sponge damping.

Linear dispersion: c^2/(g h) = (1 - (alpha + 1/3)(kh)^2) / (1 - alpha (kh)^2), alpha = -0.390020.
A weak selective dissipation (the undivided 6th difference, stencils.py) damps the
2-point wave, which central differences leave undamped and unpropagated.

Space: 4th-order central differences for every derivative, the dispersive ones
included (FUNWAVE and Wei & Kirby keep those at 2nd order), ghosts as in
stencils.py: mirrored at walls (exact mass conservation: with u, M odd about the
wall the trapezoid sum of (D1 M) telescopes), cubic extrapolation at coupled
ends. The U -> u system is pentadiagonal, assembled from the same stencils and
factored once per bathymetry (LAPACK dgbtrf, partial pivoting). u = 0 (walls)
or u = u_b (coupled) is imposed as an identity row at the end node.

References: Nwogu, J. Waterway Port Coastal Ocean Eng. 119 (1993) 618-638;
Wei & Kirby, same journal 121 (1995) 251-261.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numba import njit

from components.jit import Specialised

from . import stencils
from .bundles import FDStencil, Forcing, NwoguConsts, NwoguWork
from .dispersion import ALPHA, ALPHA1, OMEGA_DT_MAX, max_frequency
from .grid import BETA, FD_GHOSTS, Grid
from .stencils import G, add_selective_dissipation, d1, d2, fill_ghosts, load_state


@dataclass(frozen=True)
class NwoguParams:
    beta: float = BETA
    nonlinear: bool = True   # False drops (eta u)_x and u u_x (verification only)
    # selective dissipation: damping rate at 2 points per wavelength, in sqrt(g h_max)/dx
    dissipation: float = 0.0

    @property
    def b1(self) -> float:
        return self.beta**2 / 2

    @property
    def b2(self) -> float:
        return self.beta

    @property
    def a1(self) -> float:
        return self.beta**2 / 2 - 1 / 6

    @property
    def a2(self) -> float:
        return self.beta + 0.5


def check_time_step(grid: Grid, dt: float, label: str) -> list[str]:
    """The spectral bound omega_max dt <= OMEGA_DT_MAX for a dispersive FD model."""
    w = max_frequency(float(grid.h.max()), grid.dx, grid.g, dispersive=True)
    if w * dt > OMEGA_DT_MAX:
        return [f"boussinesq.dt = {dt:.4g} s violates the stability limit of the {label} "
                f"model: omega_max dt = {w * dt:.3f} > {OMEGA_DT_MAX} (depth {grid.h.max():.3g} m, "
                f"dx = {grid.dx:.4g} m); use dt <= {OMEGA_DT_MAX / w:.4g} s"]
    return []


def u_to_U_matrix(grid: Grid, params: NwoguParams) -> sp.csr_matrix:
    """The matrix L with U = L u, end rows replaced by identity (u imposed at the ends)."""
    n = grid.n
    lg, rg = grid.ghosts(FD_GHOSTS)
    S2 = stencils.stencil_matrix(n, stencils.D2_WEIGHTS, 1.0 / (12 * grid.dx**2))
    P = stencils.ghost_map(n, lg, rg, -1.0)
    h = grid.h
    L = (sp.identity(n) + sp.diags(params.b1 * h**2) @ (S2 @ P)
         + sp.diags(params.b2 * h) @ (S2 @ P @ sp.diags(h))).tolil()
    for row in (0, n - 1):
        L.rows[row] = [row]
        L.data[row] = [1.0]
    return L.tocsr()


@njit(cache=True, nogil=True)
def nwogu_rhs(eta, u, U, h, fd, c, f, E, F, wk):
    """(E, F) = the time derivatives of (eta, U) at the nodes (module doc); ``fd`` a
    ``bundles.FDStencil``, ``c`` the ``NwoguConsts``, ``f`` a ``Forcing``, ``wk`` the
    ``NwoguWork`` scratch arrays."""
    lg = fd.lg
    rg = fd.rg
    inv12dx = fd.inv12dx
    inv12dx2 = fd.inv12dx2
    g = fd.g
    a1 = c.a1
    a2 = c.a2
    nl = c.nl
    sigma = c.sigma
    src = f.src
    s_amp = f.s_amp
    damp = f.damp
    w_u = wk.w_u
    w_hu = wk.w_hu
    w_eta = wk.w_eta
    w_M = wk.w_M
    w_U = wk.w_U
    w_4 = wk.w_4
    n = eta.size
    load_state(eta, u, h, lg, rg, w_u, w_hu, w_eta)
    for j in range(n):
        i = j + G
        hj = h[j]
        w_M[i] = ((hj + nl * eta[j]) * u[j] + a1 * hj * hj * hj * d2(w_u, i, inv12dx2)
                  + a2 * hj * hj * d2(w_hu, i, inv12dx2))
    fill_ghosts(w_M, lg, rg, -1.0)
    for j in range(n):
        i = j + G
        E[j] = -d1(w_M, i, inv12dx) + src[j] * s_amp - damp[j] * eta[j]
        F[j] = -g * d1(w_eta, i, inv12dx) - nl * u[j] * d1(w_u, i, inv12dx) - damp[j] * u[j]
    if sigma > 0.0:
        for j in range(n):
            w_U[j + G] = U[j]
        fill_ghosts(w_U, lg, rg, -1.0)
        add_selective_dissipation(w_eta, lg, rg, 1.0, sigma, E, w_4)
        add_selective_dissipation(w_U, lg, rg, -1.0, sigma, F, w_4)


class Nwogu:
    """Semidiscretisation for time_abm: X = (eta, U)."""

    name = "nwogu"
    label = "Nwogu"
    alpha = ALPHA
    alpha1 = ALPHA1
    dispersive = True
    Params = NwoguParams

    def __init__(self, grid: Grid, params: NwoguParams, forcing):
        self.grid = grid
        self.params = params
        self.forcing = forcing      # .source_shape, .amplitude(t), .damping, .ends
        self.n = grid.n
        self.lg, self.rg = grid.ghosts(FD_GHOSTS)
        self.inv12dx = 1.0 / (12 * grid.dx)
        self.inv12dx2 = 1.0 / (12 * grid.dx**2)
        self.L = u_to_U_matrix(grid, params)
        self.lu = stencils.BandedLU(self.L) if self.factor_once else None
        m = grid.n + 2 * G
        self.work = [np.zeros(m) for _ in range(self.n_work)]
        self.work_nodes = [np.zeros(grid.n) for _ in range(4)]
        self.dissipation_rate = params.dissipation * np.sqrt(grid.g * grid.h.max()) / grid.dx
        self.stencil = FDStencil(self.lg, self.rg, self.inv12dx, self.inv12dx2, grid.g)
        # the rhs kernel through its specialisation (components/jit.py): numba's per-call
        # typing of the bundles costs about what the kernel does at a few hundred nodes
        self._rhs = Specialised(nwogu_rhs)
        self._work = NwoguWork(*self.work[:6])
        self._consts = NwoguConsts(params.a1, params.a2, 1.0 if params.nonlinear else 0.0,
                                   self.dissipation_rate)

    n_work = 6
    factor_once = True          # the U -> u matrix depends on the bathymetry only
    # The 2-point wave has a zero symbol under the central D1, so nothing propagates or
    # damps it and the nonlinear terms pump it: in the seed's flat-bottom case it took
    # over after ~150 s (7 500 steps). 0.02 sqrt(g h)/dx at the grid scale (1.1 /s there,
    # 1.5e-5 /s at 20 points per wavelength) holds it down over 300 s.
    default_dissipation = 0.02

    @staticmethod
    def check(grid: Grid, dt: float) -> list[str]:
        return check_time_step(grid, dt, "Nwogu")

    @staticmethod
    def default_substeps(grid: Grid, dt: float) -> int:
        return 1          # dt is the scene's step; check() refuses one that is too large

    def to_state(self, eta: np.ndarray, u: np.ndarray) -> np.ndarray:
        X = np.zeros((2, self.n))
        X[0] = eta
        X[1] = self.L @ u
        return X

    def velocity(self, X: np.ndarray, eta: np.ndarray, u: np.ndarray) -> None:
        u[...] = X[1]
        stencils.banded_solve(self.lu.lub, self.lu.piv, self.lu.kl, self.lu.ku, u)

    def constrain(self, X: np.ndarray, t: float) -> None:
        self.forcing.ends.constrain(X, t, flux_form=False)

    def evaluate(self, X, t, u, R) -> None:
        self.velocity(X, X[0], u)
        fo = self.forcing
        args = (X[0], u, X[1], self.grid.h, self.stencil, self._consts,
                Forcing(fo.source_shape, fo.amplitude(t), fo.damping), R[0], R[1],
                self._work)
        self._rhs((X, u, R), args)
        self.forcing.ends.override_rhs(X, R, self.grid, t)
