"""Continuity equation and delta-SPH density diffusion, pair units of the ``"forces"`` stage.

Continuity (volume form, e.g. Adami et al. 2012), for fluid and buffer particles i and any
neighbour j (a wall neighbour shows its own prescribed velocity ``u w``, zero when fixed):

    d rho_i / dt = rho_i sum_j V_j (v_i - v_j) . grad_i W_ij,   V_j = m_j / rho_j

delta-SPH diffusion (Molteni & Colagrossi 2009), fluid/buffer neighbours only, with the
hydrostatic correction of Fourtakas et al. (2019) so that a resting column does not
diffuse its own hydrostatic density gradient (``delta_hydro`` = 1 on, 0 off):

    D_i = delta h c0 sum_j V_j psi_ij,   psi_ij = 2 (rho_j - rho_i - rho^H_ji) (-F_ij)
    rho^H_ji = rho_j^H - rho_i,  rho_j^H = rho0 ((rho_i/rho0)^xi + rho_i |g| (z_i - z_j) / B)^(1/xi)

i.e. the density that hydrostatics p_j = p_i + rho_i |g| (z_i - z_j) gives at z_j. Fourtakas
et al. linearise about rho0 (rho^H_ji = rho0 ((1 + rho0 |g| z_ij / B)^(1/xi) - 1)), which
leaves a residual of relative size rho0 g depth / B (5 % at 0.3 m depth, c0 = 20 m/s);
the local form above removes it.

(-F_ij >= 0 is the kernel factor with grad_i W = F_ij x_ij, so psi_ij . grad W of the
original paper reduces to this.) Gravity is taken as |g| along -z.

``delta_sph`` arguments (``bundles.py``): ``pairs`` the pair arrays; ``a`` a
``DeltaArrays`` (kind z m rho read, drho added to); ``c`` a ``DeltaConsts`` (delta h c0
rho0 B xi g delta_hydro).
"""

from __future__ import annotations

from numba import njit, prange

from .bundles import DeltaArrays, DeltaConsts
from .units import Unit


@njit(cache=True, parallel=True, nogil=True)
def continuity(n, nbr_start, nbr_j, wij, fij, kind, x, z, u, w, m, rho, drho):
    for i in prange(n):
        if kind[i] == 1:
            continue
        s = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            dvdotx = (u[i] - u[j]) * (x[i] - x[j]) + (w[i] - w[j]) * (z[i] - z[j])
            s += m[j] / rho[j] * dvdotx * fij[k]
        drho[i] += rho[i] * s


@njit(cache=True, parallel=True, nogil=True)
def delta_sph(n, pairs, a, c):
    nbr_start = pairs.nbr_start
    nbr_j = pairs.nbr_j
    fij = pairs.fij
    kind = a.kind
    z = a.z
    m = a.m
    rho = a.rho
    drho = a.drho
    delta = c.delta
    h = c.h
    c0 = c.c0
    rho0 = c.rho0
    B = c.B
    xi = c.xi
    g = c.g
    delta_hydro = c.delta_hydro
    coef = delta * h * c0
    c1 = 1.0 / xi
    c2 = 0.5 * c1 * (c1 - 1.0)
    for i in prange(n):
        if kind[i] == 1:
            continue
        s = 0.0
        # rho_j^H / rho_i = (1 + e)^(1/xi), e = rho_i g (z_i - z_j) / (B (rho_i/rho0)^xi);
        # |e| <= 2 h rho g / B ~ 1e-3, so the 2nd-order series is exact to ~1e-10
        ai = delta_hydro * rho[i] * g / (B * (rho[i] / rho0) ** xi)
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            if kind[j] == 1:
                continue
            e = ai * (z[i] - z[j])
            rh = rho[i] * e * (c1 + c2 * e)
            s += m[j] / rho[j] * 2.0 * (rho[j] - rho[i] - rh) * (-fij[k])
        drho[i] += coef * s


CONTINUITY = Unit("continuity", continuity, phase="pair",
                  reads=("kind", "x", "z", "u", "w", "m", "rho"), writes=("drho",), doc=__doc__)
DELTA_SPH = Unit("delta_sph", delta_sph, phase="pair", reads=("kind", "z", "m", "rho"),
                 writes=("drho",),
                 params=("delta", "h", "c0", "rho0", "B", "xi", "g", "delta_hydro"),
                 bundles=(DeltaArrays, DeltaConsts), doc=__doc__)
