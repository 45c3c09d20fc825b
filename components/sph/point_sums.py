"""Kernel sums at a point: the one cell-list loop behind every Shepard / MLS point query.

For a point r = (px, pz) and the particles j within the support (the 3 x 3 cells of side
``cs = 2h`` around it, from the current cell lists), with V_j W_j = m_j / rho_j W(|r - r_j|)
and e_j = r_j - r:

    S = sum V W,  (Sx, Sz) = sum V W e,  (Sxx, Sxz, Szz) = sum V W e e
    (A0, Ax, Az) = sum V W fa (1, e),  (B0, Bx, Bz) = sum V W fb (1, e),  C0 = sum V W fc

over particles with ``kind_lo <= kind_j <= kind_hi``, walls (kind 1) only when
``walls != 0``; the first moments (Sx ... Szz, Ax, Az, Bx, Bz) only when ``linear != 0``
(else they are returned as 0). Shepard ratios are A0/S, B0/S, C0/S; the fluid fraction is
S; a linear moving-least-squares fit solves the 3 x 3 moment system
(dummy_walls.mirror_velocity).

The function is inlined into each kernel (``inline="always"``) and callers pass
``linear`` as a literal, so the branch folds away: a Shepard query costs about what the
hand-written loop it replaced cost (timed before/after, docs/results/sph.md section
"Shared point sums").

:func:`point_moments` arguments (``bundles.py``): ``cg`` a ``CellGrid`` (grid = the
``NeighbourSearch.grid_params`` x0, z0, cs, ncx, ncz; cell_start; cell_order), ``pf`` a
``PointFields`` (kind x z m rho of the particles); it returns a ``Moments``.
"""

from __future__ import annotations

import math

from numba import njit

from .bundles import Moments
from .kernel import w_of_r


@njit(cache=True, inline="always")
def point_moments(px, pz, cg, pf, fa, fb, fc, kind_lo, kind_hi, walls, linear, h):
    """Moments (S, Sx, Sz, Sxx, Sxz, Szz, A0, Ax, Az, B0, Bx, Bz, C0) at (px, pz), see the
    module doc."""
    grid = cg.grid
    cell_start = cg.cell_start
    order = cg.cell_order
    kind = pf.kind
    x = pf.x
    z = pf.z
    m = pf.m
    rho = pf.rho
    x0, z0, cs, ncx, ncz = grid[0], grid[1], grid[2], int(grid[3]), int(grid[4])
    cx = int(math.floor((px - x0) / cs))
    cz = int(math.floor((pz - z0) / cs))
    rc2 = cs * cs
    s0 = sx = sz = sxx = sxz = szz = 0.0
    a0 = ax = az = b0 = bx = bz = c0 = 0.0
    for dz in range(-1, 2):
        jz = cz + dz
        if jz < 0 or jz >= ncz:
            continue
        for dx in range(-1, 2):
            jx = cx + dx
            if jx < 0 or jx >= ncx:
                continue
            kk = jx + ncx * jz
            for q in range(cell_start[kk], cell_start[kk + 1]):
                j = order[q]
                ex = x[j] - px
                ez = z[j] - pz
                r2 = ex * ex + ez * ez
                if r2 >= rc2:
                    continue
                kj = kind[j]
                if kj < kind_lo or kj > kind_hi or (kj == 1 and walls == 0):
                    continue
                wk = w_of_r(math.sqrt(r2), h) * m[j] / rho[j]
                wa = wk * fa[j]
                wb = wk * fb[j]
                s0 += wk
                a0 += wa
                b0 += wb
                c0 += wk * fc[j]
                if linear != 0:
                    sx += wk * ex
                    sz += wk * ez
                    sxx += wk * ex * ex
                    sxz += wk * ex * ez
                    szz += wk * ez * ez
                    ax += wa * ex
                    az += wa * ez
                    bx += wb * ex
                    bz += wb * ez
    return Moments(s0, sx, sz, sxx, sxz, szz, a0, ax, az, b0, bx, bz, c0)
