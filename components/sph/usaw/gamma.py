"""USAW renormalisation factor gamma_a and its per-segment gradients (seed eqs. 7-8).

Kernels (numba, on plain arrays, parallel over particles):

* :func:`segment_pairs` — for every particle, the segments within the kernel
  support (through the segment cell list), with ``|grad gamma_as|`` and the signed
  distance per pair stored in preallocated ``(N, K)`` arrays, and the total
  ``grad gamma_a`` (this is also the USAW_PAIRS unit, see operators.py).
* :func:`gamma_exact` — the exact gamma_a = chi_a + sum_s g_as (closed form, see
  :mod:`wendland_integrals`), used for the initial value.
* :func:`gamma_trapezoid` — the ODE (8) d gamma_a/dt = sum_s grad gamma_as . u_as
  integrated over one step for fixed walls with the trapezoidal rule in the
  displacement (the form Ferrand et al. 2013 use for fixed walls):
  gamma^{n+1} = gamma^n + (grad gamma^n + grad gamma^{n+1}) / 2 . (r^{n+1} - r^n).
* :func:`gamma_rate` — the right-hand side of (8) with segment velocities (moving
  walls). Inside the core scheme the rate for fixed walls is computed by USAW_RENORM and
  gamma is integrated by the kick-drift-kick stepper like rho.

Arguments (``components/sph/bundles.py``): ``sg`` a ``SegGrid`` (the segment cell list:
grid = x0, z0, cs, ncx, ncz; cell start; segment indices), ``seg`` the ``Segments`` (end
points, inward normals, lengths), ``out`` the ``SegPairs`` store filled by
:func:`segment_pairs`.

Units: lengths in m, gamma dimensionless, |grad gamma_as| in 1/m.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from components.sph.usaw.wendland_integrals import (
    point_segment_distance,
    segment_integrals,
    segment_local,
)

ON_WALL_TOL = 1e-9  # |delta| (in h) below which a point counts as lying on a segment


@njit(cache=True, inline="always")
def _cell_of(x, z, grid):
    ncx = int(grid[3])
    ncz = int(grid[4])
    ix = min(max(int(math.floor((x - grid[0]) / grid[2])), 0), ncx - 1)
    iz = min(max(int(math.floor((z - grid[1]) / grid[2])), 0), ncz - 1)
    return ix, iz, ncx, ncz


@njit(cache=True, nogil=True, parallel=True)
def segment_pairs(n, kind, x, z, sg, seg, out, ggx, ggz, stats, h):
    """Particle unit (``walls`` stage): for each non-wall particle the segments within
    2h, with |grad gamma_as| (1/m) and the signed distance d_as (m) per pair (into ``out``),
    and the total grad gamma_a = (ggx, ggz). Wall/vertex particles (kind 1) get no pairs.
    ``stats[0]`` accumulates the number of particles whose list overflowed the K
    columns (their extra segments are dropped: a nonzero value is an error)."""
    grid = sg.usaw_grid
    cstart = sg.usaw_cstart
    csegs = sg.usaw_csegs
    sx0 = seg.usaw_sx0
    sz0 = seg.usaw_sz0
    sx1 = seg.usaw_sx1
    sz1 = seg.usaw_sz1
    snx = seg.usaw_snx
    snz = seg.usaw_snz
    slen = seg.usaw_slen
    pair_seg = out.usaw_pair_seg
    pair_gw = out.usaw_pair_gw
    pair_dist = out.usaw_pair_dist
    pair_count = out.usaw_pair_count
    if n > pair_seg.shape[0] or n > pair_count.shape[0]:
        raise ValueError("USAW pair arrays have fewer rows than particles (grow them first)")
    kmax = pair_seg.shape[1]
    inv_h = 1.0 / h
    two_h = 2.0 * h
    overflow = 0
    for a in prange(n):
        cnt = 0
        gx = 0.0
        gz = 0.0
        over = 0
        if kind[a] != 1:
            xa = x[a]
            za = z[a]
            ix, iz, ncx, ncz = _cell_of(xa, za, grid)
            for cx in range(max(ix - 1, 0), min(ix + 2, ncx)):
                for cz in range(max(iz - 1, 0), min(iz + 2, ncz)):
                    c = cx * ncz + cz
                    for k in range(cstart[c], cstart[c + 1]):
                        s = csegs[k]
                        dist = point_segment_distance(xa, za, sx0[s], sz0[s], sx1[s], sz1[s])
                        if dist >= two_h:
                            continue
                        delta, s0, s1 = segment_local(
                            xa, za, sx0[s], sz0[s], sx1[s], sz1[s], snx[s], snz[s], slen[s],
                            inv_h,
                        )
                        gw, _ = segment_integrals(delta, s0, s1)
                        gw *= inv_h
                        if gw == 0.0:
                            continue
                        gx += gw * snx[s]
                        gz += gw * snz[s]
                        if cnt < kmax:
                            pair_seg[a, cnt] = s
                            pair_gw[a, cnt] = gw
                            pair_dist[a, cnt] = delta * h
                            cnt += 1
                        else:
                            over = 1
        pair_count[a] = cnt
        ggx[a] = gx
        ggz[a] = gz
        overflow += over
    stats[0] += overflow
    return overflow


@njit(cache=True, nogil=True, parallel=True)
def gamma_exact(n, kind, x, z, sg, seg, sv0, sv1, v_angle, gamma, h):
    """Exact gamma_a = chi_a + sum_s g_as for the non-wall particles (fluid side assumed).

    chi_a is 1 inside the fluid, 1/2 on a segment interior, theta_v / 2 pi on a vertex
    (within ON_WALL_TOL * h); ``sv0``, ``sv1`` the end vertices of each segment and
    ``v_angle`` the fluid angle at each vertex."""
    grid = sg.usaw_grid
    cstart = sg.usaw_cstart
    csegs = sg.usaw_csegs
    sx0 = seg.usaw_sx0
    sz0 = seg.usaw_sz0
    sx1 = seg.usaw_sx1
    sz1 = seg.usaw_sz1
    snx = seg.usaw_snx
    snz = seg.usaw_snz
    slen = seg.usaw_slen
    inv_h = 1.0 / h
    two_h = 2.0 * h
    for a in prange(n):
        if kind[a] == 1:
            continue
        xa = x[a]
        za = z[a]
        ix, iz, ncx, ncz = _cell_of(xa, za, grid)
        g = 0.0
        chi = 1.0
        for cx in range(max(ix - 1, 0), min(ix + 2, ncx)):
            for cz in range(max(iz - 1, 0), min(iz + 2, ncz)):
                c = cx * ncz + cz
                for k in range(cstart[c], cstart[c + 1]):
                    s = csegs[k]
                    dist = point_segment_distance(xa, za, sx0[s], sz0[s], sx1[s], sz1[s])
                    if dist >= two_h:
                        continue
                    delta, s0, s1 = segment_local(
                        xa, za, sx0[s], sz0[s], sx1[s], sz1[s], snx[s], snz[s], slen[s], inv_h
                    )
                    if abs(delta) < ON_WALL_TOL:
                        if abs(s0) < ON_WALL_TOL:
                            chi = v_angle[sv0[s]] / (2.0 * math.pi)
                        elif abs(s1) < ON_WALL_TOL:
                            chi = v_angle[sv1[s]] / (2.0 * math.pi)
                        elif s0 < 0.0 < s1:
                            chi = 0.5
                        continue
                    _, ga = segment_integrals(delta, s0, s1)
                    g += ga
        gamma[a] = chi + g


@njit(cache=True, nogil=True, parallel=True)
def gamma_trapezoid(gamma, n, ggx_old, ggz_old, ggx_new, ggz_new, dx, dz):
    """gamma += (grad gamma_old + grad gamma_new) / 2 . (dx, dz), fixed walls."""
    for a in prange(n):
        gamma[a] += 0.5 * ((ggx_old[a] + ggx_new[a]) * dx[a] + (ggz_old[a] + ggz_new[a]) * dz[a])


@njit(cache=True, nogil=True, parallel=True)
def gamma_rate(n, ux, uz, pair_seg, pair_gw, pair_count, snx, snz, sux, suz, out):
    """out[a] = sum_s |grad gamma_as| n_s . (u_a - u_s)   (seed eq. 8)."""
    for a in prange(n):
        acc = 0.0
        for k in range(pair_count[a]):
            s = pair_seg[a, k]
            acc += pair_gw[a, k] * (snx[s] * (ux[a] - sux[s]) + snz[s] * (uz[a] - suz[s]))
        out[a] = acc


class WallPairs:
    """Preallocated (particle, segment) pair store for up to ``capacity`` particles."""

    def __init__(self, capacity: int, max_segments: int = 32) -> None:
        if capacity < 0 or max_segments < 1:
            raise ValueError("WallPairs: capacity >= 0 and max_segments >= 1 expected")
        self.seg = np.zeros((capacity, max_segments), dtype=np.int64)
        self.gw = np.zeros((capacity, max_segments), dtype=np.float64)
        self.dist = np.zeros((capacity, max_segments), dtype=np.float64)
        self.count = np.zeros(capacity, dtype=np.int64)
        self.ggx = np.zeros(capacity, dtype=np.float64)
        self.ggz = np.zeros(capacity, dtype=np.float64)
        self.stats = np.zeros(4, dtype=np.float64)
