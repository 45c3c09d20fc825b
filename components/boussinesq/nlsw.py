"""Nonlinear shallow-water equations (no dispersion), shock-capturing finite volumes.

  eta_t + q_x = f - w eta,   q_t + (q^2/H + g H^2/2)_x = g H h_x - w q,   H = h + eta.

Cells are centred on the grid nodes (width dx). MUSCL reconstruction of eta and
u with the minmod limiter, HLL fluxes, and the bed source written with the
face depths the fluxes use, g (H^-_{j+1/2} + H^+_{j-1/2})/2 (h_{j+1/2} - h_{j-1/2})/dx,
so that still water stays still over any bed (well balanced). Time stepping is
the same AB3/AM4 integrator as the Boussinesq models (time_abm.py). The state
X = (eta, q); u = q / H. Walls mirror the cells about the end node as the
finite-difference models do; a coupled end copies the imposed end cell into
its ghosts. No wetting and drying: H must stay positive (the guard stops the
run otherwise).

Reference for the scheme: Toro, Shock-capturing methods for free-surface
shallow flows (2001), ch. 10; Audusse et al., SIAM J. Sci. Comput. 25 (2004).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from components.jit import Specialised

from .bundles import Forcing, FVWork
from .dispersion import COURANT_MAX_FV
from .grid import FV_GHOSTS, Grid, Wall, bed_depth
from .stencils import G, fill_ghosts


@njit(cache=True, inline="always")
def _minmod(a, b):
    if a * b <= 0.0:
        return 0.0
    return a if abs(a) < abs(b) else b


@njit(cache=True, nogil=True)
def nlsw_rhs(eta, q, h, h_face, lg, rg, dx, g, f, E, F, wk):
    """(E, F) = the time derivatives of (eta, q) at the nodes; ``h_face`` the depth at the
    n + 1 faces, ``lg``/``rg`` the ghost rules, ``f`` a ``bundles.Forcing``, ``wk`` the
    ``bundles.FVWork`` scratch arrays."""
    src = f.src
    s_amp = f.s_amp
    damp = f.damp
    w_eta = wk.w_eta
    w_u = wk.w_u
    s_eta = wk.s_eta
    s_u = wk.s_u
    flux_m = wk.flux_m
    flux_q = wk.flux_q
    HL = wk.HL
    HR = wk.HR
    n = eta.size
    for j in range(n):
        w_eta[j + G] = eta[j]
        w_u[j + G] = q[j] / (h[j] + eta[j])
    fill_ghosts(w_eta, lg, rg, 1.0)
    fill_ghosts(w_u, lg, rg, -1.0)
    # limited slopes for cells -1 .. n (extended indices 1 .. n + 2)
    for i in range(1, n + 3):
        s_eta[i] = _minmod(w_eta[i] - w_eta[i - 1], w_eta[i + 1] - w_eta[i])
        s_u[i] = _minmod(w_u[i] - w_u[i - 1], w_u[i + 1] - w_u[i])
    # faces f = 0 .. n: between cell f - 1 (extended f + 1) and cell f (extended f + 2)
    for f in range(n + 1):
        il = f + 1
        ir = f + 2
        hf = h_face[f]
        Hl = max(w_eta[il] + 0.5 * s_eta[il] + hf, 0.0)
        Hr = max(w_eta[ir] - 0.5 * s_eta[ir] + hf, 0.0)
        ul = w_u[il] + 0.5 * s_u[il]
        ur = w_u[ir] - 0.5 * s_u[ir]
        cl = np.sqrt(g * Hl)
        cr = np.sqrt(g * Hr)
        sl = min(ul - cl, ur - cr)
        sr = max(ul + cl, ur + cr)
        fml = Hl * ul
        fmr = Hr * ur
        fql = Hl * ul * ul + 0.5 * g * Hl * Hl
        fqr = Hr * ur * ur + 0.5 * g * Hr * Hr
        if sl >= 0.0:
            flux_m[f] = fml
            flux_q[f] = fql
        elif sr <= 0.0:
            flux_m[f] = fmr
            flux_q[f] = fqr
        else:
            inv = 1.0 / (sr - sl)
            flux_m[f] = (sr * fml - sl * fmr + sl * sr * (Hr - Hl)) * inv
            flux_q[f] = (sr * fql - sl * fqr + sl * sr * (Hr * ur - Hl * ul)) * inv
        HL[f] = Hl
        HR[f] = Hr
    inv_dx = 1.0 / dx
    for j in range(n):
        E[j] = -(flux_m[j + 1] - flux_m[j]) * inv_dx + src[j] * s_amp - damp[j] * eta[j]
        bed = 0.5 * g * (HL[j + 1] + HR[j]) * (h_face[j + 1] - h_face[j]) * inv_dx
        F[j] = -(flux_q[j + 1] - flux_q[j]) * inv_dx + bed - damp[j] * q[j]


class ShallowWater:
    """Semidiscretisation for time_abm: X = (eta, q)."""

    name = "nlsw"
    label = "NLSW"
    alpha = 0.0
    alpha1 = 0.0
    dispersive = False

    def __init__(self, grid: Grid, params, forcing, bathymetry: np.ndarray):
        self.grid = grid
        self.params = params
        self.forcing = forcing
        self.n = n = grid.n
        self.lg, self.rg = grid.ghosts(FV_GHOSTS)
        xf = grid.x[0] + (np.arange(n + 1) - 0.5) * grid.dx
        hf = bed_depth(bathymetry, xf)
        if isinstance(grid.left, Wall) or grid.left.kind == "sponge":
            hf[0] = hf[1]
        if isinstance(grid.right, Wall) or grid.right.kind == "sponge":
            hf[-1] = hf[-2]
        self.h_face = hf
        m = n + 2 * G
        e = [np.zeros(m) for _ in range(4)]
        fc = [np.zeros(n + 1) for _ in range(4)]
        self.work = FVWork(e[0], e[1], e[2], e[3], fc[0], fc[1], fc[2], fc[3])
        # nlsw_rhs through its specialisation (components/jit.py): numba's per-call typing
        # of the bundles costs about what the kernel does at a few hundred cells
        self._rhs = Specialised(nlsw_rhs)

    @staticmethod
    def check(grid: Grid, dt: float) -> list[str]:
        c = np.sqrt(grid.g * grid.h.max())
        cfl = c * dt / grid.dx
        if cfl > COURANT_MAX_FV:
            return [f"boussinesq.dt = {dt:.4g} s violates the stability limit of the NLSW model: "
                    f"Courant number sqrt(g h) dt/dx = {cfl:.3f} > {COURANT_MAX_FV}; use dt <= "
                    f"{COURANT_MAX_FV * grid.dx / c:.4g} s"]
        return []

    @staticmethod
    def default_substeps(grid: Grid, dt: float) -> int:
        """The fewest integrator steps per dt that keep the Courant number at or below
        COURANT_MAX_FV at rest (the guard watches it as the flow develops)."""
        cfl = np.sqrt(grid.g * grid.h.max()) * dt / grid.dx
        return max(1, int(np.ceil(cfl / COURANT_MAX_FV - 1e-12)))

    def to_state(self, eta: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.stack([eta, (self.grid.h + eta) * u])

    def velocity(self, X: np.ndarray, eta: np.ndarray, u: np.ndarray) -> None:
        np.divide(X[1], self.grid.h + eta, out=u)

    def constrain(self, X: np.ndarray, t: float) -> None:
        self.forcing.ends.constrain(X, t, flux_form=True)

    def evaluate(self, X, t, u, R) -> None:
        self.velocity(X, X[0], u)
        fo = self.forcing
        args = (X[0], X[1], self.grid.h, self.h_face, self.lg, self.rg, self.grid.dx,
                self.grid.g, Forcing(fo.source_shape, fo.amplitude(t), fo.damping), R[0], R[1],
                self.work)
        self._rhs((X, R), args)
        self.forcing.ends.override_rhs(X, R, self.grid, t)
