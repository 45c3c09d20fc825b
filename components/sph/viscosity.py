"""Viscous terms, sibling pair units of the ``"forces"`` stage (table ``scheme.VISCOSITY``).

A wall neighbour (kind 1) shows the velocity ``ut wt`` that the wall model sets (no-slip:
mirrored, ``2 u_wall - u~``; free-slip: the fluid's own smoothed velocity ``u~``); fluid and
buffer neighbours show ``u w``.

Artificial viscosity (Monaghan 1992), alpha = ``sph.alpha``:

    a_i -= sum_j m_j Pi_ij grad_i W_ij,
    Pi_ij = -alpha h c0 mu_ij / rho_bar_ij  if v_ij . x_ij < 0, else 0,
    mu_ij = v_ij . x_ij / (r_ij^2 + 0.01 h^2),  rho_bar_ij = (rho_i + rho_j) / 2

Laminar viscosity (Morris, Fox & Zhu 1997), mu = rho nu, nu = ``sph.nu``:

    a_i += sum_j m_j (mu_i + mu_j) / (rho_i rho_j) (x_ij . grad_i W_ij) / r_ij^2 v_ij

Morris regularises 1/r^2 by r^2 + 0.01 h^2; with grad_i W = F_ij x_ij the ratio
(x_ij . grad W) / r^2 is just F_ij, finite at r = 0, so no regularisation is needed — and
keeping it would lower the viscosity by ~1-2 % (the nearest neighbours sit at r ~ 0.5-0.8 h).

Kernel arguments (``bundles.py``): ``pairs`` the pair arrays; ``a`` a ``ViscousArrays``
(kind x z u w ut wt m rho read, au aw added to); ``c`` an ``ArtViscConsts`` (alpha h c0)
or a ``LaminarConsts`` (nu h).
"""

from __future__ import annotations

from numba import njit, prange

from .bundles import ArtViscConsts, LaminarConsts, ViscousArrays
from .units import Unit


@njit(cache=True, parallel=True, nogil=True)
def artificial_viscosity(n, pairs, a, c):
    nbr_start = pairs.nbr_start
    nbr_j = pairs.nbr_j
    fij = pairs.fij
    kind = a.kind
    x = a.x
    z = a.z
    u = a.u
    w = a.w
    ut = a.ut
    wt = a.wt
    m = a.m
    rho = a.rho
    au = a.au
    aw = a.aw
    alpha = c.alpha
    h = c.h
    c0 = c.c0
    eta2 = 0.01 * h * h
    for i in prange(n):
        if kind[i] == 1:
            continue
        sx = 0.0
        sz = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            if kind[j] == 1:
                uj = ut[j]
                wj = wt[j]
            else:
                uj = u[j]
                wj = w[j]
            dx = x[i] - x[j]
            dz = z[i] - z[j]
            vx = (u[i] - uj) * dx + (w[i] - wj) * dz
            if vx < 0.0:
                mu = h * vx / (dx * dx + dz * dz + eta2)
                pij = -alpha * c0 * mu / (0.5 * (rho[i] + rho[j]))
                c = m[j] * pij * fij[k]
                sx += c * dx
                sz += c * dz
        au[i] -= sx
        aw[i] -= sz


@njit(cache=True, parallel=True, nogil=True)
def laminar_viscosity(n, pairs, a, c):
    nbr_start = pairs.nbr_start
    nbr_j = pairs.nbr_j
    fij = pairs.fij
    kind = a.kind
    u = a.u
    w = a.w
    ut = a.ut
    wt = a.wt
    m = a.m
    rho = a.rho
    au = a.au
    aw = a.aw
    nu = c.nu
    for i in prange(n):
        if kind[i] == 1:
            continue
        sx = 0.0
        sz = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            if kind[j] == 1:
                uj = ut[j]
                wj = wt[j]
            else:
                uj = u[j]
                wj = w[j]
            # mu_i + mu_j = nu (rho_i + rho_j); x_ij . grad W / r^2 = F (finite at r = 0)
            c = m[j] * nu * (rho[i] + rho[j]) / (rho[i] * rho[j]) * fij[k]
            sx += c * (u[i] - uj)
            sz += c * (w[i] - wj)
        au[i] += sx
        aw[i] += sz


_VREADS = ("kind", "x", "z", "u", "w", "ut", "wt", "m", "rho")
ART_VISC = Unit("artificial_viscosity", artificial_viscosity, phase="pair", reads=_VREADS,
                writes=("au", "aw"), params=("alpha", "h", "c0"),
                bundles=(ViscousArrays, ArtViscConsts), doc=__doc__)
LAMINAR = Unit("laminar_viscosity", laminar_viscosity, phase="pair", reads=_VREADS,
               writes=("au", "aw"), params=("nu", "h"), bundles=(ViscousArrays, LaminarConsts),
               doc=__doc__)
