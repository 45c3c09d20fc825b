"""Fused WCSPH force loop: continuity + delta-SPH + pressure gradient + viscosity in one pass.

The same equations as the separate units (``continuity.py``, ``momentum.py``,
``viscosity.py``), summed in one loop over the pair arrays so each pair's data is read
once; the symbol fij is evaluated in place from the pair's separation (the same bits as
the neighbour search's), so the pair arrays need carry only nbr_j. The scheme substitutes
it (table ``scheme.FUSIONS``) when the forces stage holds exactly those core units. The
unfused units remain the reference: tests check that the fused loop reproduces their sum
to rounding. Measured gain: see docs/results/sph.md.
``alpha`` or ``nu`` of the unused viscosity is 0 (the scheme binds fused_alpha, fused_nu).

Kernel arguments (``bundles.py``): ``pairs`` the pair arrays; ``a`` a ``ForceArrays`` (kind
x z u w ut wt m rho p read, drho au aw added to); ``d`` a ``DeltaConsts`` (delta h c0
rho0 B xi g delta_hydro: delta-SPH, ``delta`` = 0 off); ``v`` a ``FusedVisc``
(fused_alpha, fused_nu: artificial and laminar viscosity, 0 off).
"""

from __future__ import annotations

from numba import njit, prange

from .bundles import DeltaConsts, ForceArrays, FusedVisc
from .kernel import f_of_t, pair_t, symbol_constants
from .units import Unit


@njit(cache=True, parallel=True, nogil=True)
def wcsph_forces(n, pairs, a, d, v):
    nbr_start = pairs.nbr_start
    nbr_j = pairs.nbr_j
    kind = a.kind
    x = a.x
    z = a.z
    u = a.u
    w = a.w
    ut = a.ut
    wt = a.wt
    m = a.m
    rho = a.rho
    p = a.p
    drho = a.drho
    au = a.au
    aw = a.aw
    delta = d.delta
    h = d.h
    c0 = d.c0
    rho0 = d.rho0
    B = d.B
    xi = d.xi
    g = d.g
    delta_hydro = d.delta_hydro
    alpha = v.fused_alpha
    nu = v.fused_nu
    coef = delta * h * c0
    inv_h, _, cf = symbol_constants(h)
    eta2 = 0.01 * h * h
    c1 = 1.0 / xi
    c2 = 0.5 * c1 * (c1 - 1.0)
    for i in prange(n):
        if kind[i] == 1:
            continue
        rhoi = rho[i]
        pi = p[i] / (rhoi * rhoi)
        ai = delta_hydro * rhoi * g / (B * (rhoi / rho0) ** xi)
        xi_, zi, ui, wi = x[i], z[i], u[i], w[i]
        sc = 0.0
        sd = 0.0
        sx = 0.0
        sz = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            dx = xi_ - x[j]
            dz = zi - z[j]
            f = f_of_t(pair_t(dx, dz, inv_h), cf)     # the symbol fij, in place
            rhoj = rho[j]
            mj = m[j]
            vj = mj / rhoj
            # continuity (the wall's own velocity u, w)
            sc += vj * ((ui - u[j]) * dx + (wi - w[j]) * dz) * f
            # pressure gradient
            c = mj * (pi + p[j] / (rhoj * rhoj)) * f
            if kind[j] == 1:
                uj = ut[j]
                wj = wt[j]
            else:
                e = ai * (zi - z[j])
                sd += vj * 2.0 * (rhoj - rhoi - rhoi * e * (c1 + c2 * e)) * (-f)
                uj = u[j]
                wj = w[j]
            dvx = ui - uj
            dvz = wi - wj
            if alpha > 0.0:
                vx = dvx * dx + dvz * dz
                if vx < 0.0:
                    mu = h * vx / (dx * dx + dz * dz + eta2)
                    c += mj * (-alpha * c0 * mu / (0.5 * (rhoi + rhoj))) * f
            sx += c * dx
            sz += c * dz
            if nu > 0.0:
                cl = mj * nu * (rhoi + rhoj) / (rhoi * rhoj) * f
                sx -= cl * dvx
                sz -= cl * dvz
        drho[i] += rhoi * sc + coef * sd
        au[i] -= sx
        aw[i] -= sz


FUSED = Unit("wcsph_forces", wcsph_forces, phase="pair",
             reads=("kind", "x", "z", "u", "w", "ut", "wt", "m", "rho", "p"),
             writes=("drho", "au", "aw"),
             params=("delta", "h", "c0", "rho0", "B", "xi", "g", "delta_hydro", "fused_alpha",
                     "fused_nu"), bundles=(ForceArrays, DeltaConsts, FusedVisc), doc=__doc__,
             symbols=False)
