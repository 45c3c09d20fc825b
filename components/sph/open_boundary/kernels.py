"""Numba kernels of the open boundary (arrays and bundles in, preallocated arrays out).

A buffer zone is described by its inner edge ``x_in`` (the interface with the fluid), its
side ``sgn`` (+1: buffer on the left, x < x_in; -1: on the right, x > x_in) and its
thickness ``D``; ``s = sgn (x_in - x)`` is the depth into the buffer (0 < s <= D), fluid
has s <= 0, and s > D is outside the domain. One kernel serves both sides.

Flags (bits, one int8 per particle, shared by all zones in a step):
``DELETE`` with its reason ``OUTER`` (crossed the outer edge X_min), ``SURFACE`` (above the
imposed surface) or ``THIN`` (closer than the minimum spacing to another particle), and
``TO_BUFFER`` (fluid entering the buffer) / ``TO_FLUID`` (buffer particle crossing x_in).

Bundles (``bundles.py`` here and ``components/sph/bundles.py``): ``cg`` a ``CellGrid`` (the
neighbour search's cell grid), ``pf`` a ``PointFields``, ``zone`` a ``ZoneGeom``, ``col`` a
``Column``, ``occ`` an ``Occupancy``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..bundles import PointFields
from ..eos import density_of
from ..free_surface import first_crossing_above_wet
from ..point_sums import point_moments

DELETE, TO_BUFFER, TO_FLUID, OUTER, SURFACE, THIN = 1, 2, 4, 8, 16, 32
# stats slots (per zone, per step, summed into the window by the caller)
S_NF, S_MF, S_NB, S_MB, S_NO, S_MO, S_NS, S_MS, S_NT, S_MT = range(10)
NSTAT = 10


@njit(cache=True, inline="always")
def bed_at(xv, bed_x, bed_z):
    """Piecewise-linear bed z_b(x), constant beyond the ends."""
    m = bed_x.size
    if xv <= bed_x[0]:
        return bed_z[0]
    if xv >= bed_x[m - 1]:
        return bed_z[m - 1]
    k = 0
    while bed_x[k + 1] < xv:
        k += 1
    a = (xv - bed_x[k]) / (bed_x[k + 1] - bed_x[k])
    return (1.0 - a) * bed_z[k] + a * bed_z[k + 1]


@njit(cache=True, inline="always")
def shepard(px, pz, cg, pf, f, kind_min, kind_max, h):
    """(sum V W f, sum V W) over particles with kind_min <= kind <= kind_max, kind != 1."""
    mo = point_moments(px, pz, cg, pf, f, f, f, kind_min, kind_max, 0, 0, h)
    return mo.a0, mo.s


@njit(cache=True, inline="always")
def hydrostatic(zv, level, rho0, B, xi, g):
    """(p, rho) of a hydrostatic column with surface ``level`` (inverse Tait)."""
    pr = rho0 * g * (level - zv)
    return pr, density_of(pr, rho0, B, xi)


@njit(cache=True, parallel=True, nogil=True)
def buffer_state(n, f, cg, zone, col, density_mode, passive, h):
    """Density/pressure (and, for a passive zone, velocity) of the zone's buffer particles
    (``f`` a ``BufferFields``: p, rho and, passive, u, w are written).

    density_mode 0: hydrostatic of ``zone.level``; 1: the fluid pressure at the mirror
    point (2 x_in - x, z) (Shepard over fluid), hydrostatic where the mirror point is dry.
    A passive zone takes u, w from the mirror point too (zero-gradient outlet).
    """
    kind = f.kind
    x = f.x
    z = f.z
    rho = f.rho
    p = f.p
    u = f.u
    w = f.w
    pf = PointFields(f.kind, f.x, f.z, f.m, f.rho)
    x_in = zone.x_in
    sgn = zone.sgn
    D = zone.D
    level = zone.level
    for i in prange(n):
        if kind[i] != 2:
            continue
        s = sgn * (x_in - x[i])
        if s <= 0.0 or s > D:
            continue
        xm = 2.0 * x_in - x[i]
        ph, rh = hydrostatic(z[i], level, col.rho0, col.B, col.xi, col.g)
        if density_mode == 1 or passive:
            # fluid sums of 1, p, u, w at the mirror point in one pass over the cells
            mo = point_moments(xm, z[i], cg, pf, p, u, w, 0, 0, 0, 0, h)
            sw = mo.s
            ok = sw > 0.3
            if density_mode == 1 and ok:
                ph = mo.a0 / sw
                rh = density_of(ph, col.rho0, col.B, col.xi)
            if passive and ok:
                u[i] = mo.b0 / sw
                w[i] = mo.c0 / sw
        p[i] = ph
        rho[i] = rh


@njit(cache=True, parallel=True, nogil=True)
def classify(n, kind, ids, x, z, nbr_start, nbr_j, flags, x_in, sgn, D, level, dmin2):
    """Set the zone's flags (see module docstring); reads positions only."""
    for i in prange(n):
        k = kind[i]
        if k == 1:
            continue
        s = sgn * (x_in - x[i])
        if s <= -D:
            continue
        f = 0
        if s <= 0.0:
            if k == 2:
                f = TO_FLUID
            flags[i] |= f
            continue
        if k == 0:
            f = TO_BUFFER
        if s > D:
            f |= DELETE | OUTER
        elif z[i] > level:
            f |= DELETE | SURFACE
        else:
            for kk in range(nbr_start[i], nbr_start[i + 1]):
                j = nbr_j[kk]
                if kind[j] == 1:
                    continue
                ex = x[i] - x[j]
                ez = z[i] - z[j]
                if ex * ex + ez * ez >= dmin2:
                    continue
                sj = sgn * (x_in - x[j])
                # keep fluid (or particles leaving the buffer) and the older buffer particle
                if sj <= 0.0 or ids[j] < ids[i]:
                    f |= DELETE | THIN
                    break
        flags[i] |= f


@njit(cache=True)
def collect(n, kind, x, z, m, flags, x_in, sgn, D, stats, cand_x, cand_z):
    """Sum the zone's stats for this step; translated candidates T(r) (eq. 9); their count."""
    nc = 0
    for i in range(n):
        f = flags[i]
        if f == 0 or kind[i] == 1:
            continue
        s = sgn * (x_in - x[i])
        if s <= -D:
            continue
        mi = m[i]
        if f & TO_FLUID:
            stats[S_NF] += 1.0
            stats[S_MF] += mi
            if nc < cand_x.size:
                cand_x[nc] = x[i] - sgn * D
                cand_z[nc] = z[i]
                nc += 1
        if f & TO_BUFFER:
            stats[S_NB] += 1.0
            stats[S_MB] += mi
        if f & OUTER:
            stats[S_NO] += 1.0
            stats[S_MO] += mi
        elif f & SURFACE:
            stats[S_NS] += 1.0
            stats[S_MS] += mi
        elif f & THIN:
            stats[S_NT] += 1.0
            stats[S_MT] += mi
    return nc


@njit(cache=True)
def _nearest2(px, pz, cg, occ, d2, stop2):
    """min(d2, squared distance from (px, pz) to the nearest surviving non-wall particle in
    the 3 x 3 cells around it); returns as soon as the value falls below ``stop2``."""
    grid = cg.grid
    cell_start = cg.cell_start
    order = cg.cell_order
    kind = occ.kind
    x = occ.x
    z = occ.z
    flags = occ.flags
    x0, z0, cs, ncx, ncz = grid[0], grid[1], grid[2], int(grid[3]), int(grid[4])
    cx = int(math.floor((px - x0) / cs))
    cz = int(math.floor((pz - z0) / cs))
    for dz in range(-1, 2):
        jz = cz + dz
        if jz < 0 or jz >= ncz:
            continue
        for dx in range(-1, 2):
            jx = cx + dx
            if jx < 0 or jx >= ncx:
                continue
            kk = jx + ncx * jz
            for s in range(cell_start[kk], cell_start[kk + 1]):
                j = order[s]
                if kind[j] == 1 or (flags[j] & DELETE):
                    continue
                ex = x[j] - px
                ez = z[j] - pz
                d2 = min(d2, ex * ex + ez * ez)
                if d2 < stop2:
                    return d2
    return d2


@njit(cache=True)
def _free(px, pz, cg, occ, tau2):
    """True when no surviving non-wall particle lies within sqrt(tau2) of (px, pz)."""
    return _nearest2(px, pz, cg, occ, tau2, tau2) >= tau2


@njit(cache=True)
def fill_holes(cand, sites, cg, occ, zone, bed, radii, out, n_out):
    """Eq. (11): create at translated candidates, then lattice sites, that are holes (eq. 10).

    A candidate (``cand`` a ``Candidates``, ``sites`` a ``Sites``) is accepted when it lies
    in the buffer (0 < s <= D), below the imposed surface ``zone.level``, at least
    ``radii.zmin_bed`` above the bed, and no surviving particle nor an already accepted
    candidate lies within sqrt(tau2_t) (translations, ~dr/sqrt 2: a particle leaving the
    buffer is replaced unless its copy would fall where a full lattice already has a
    particle) or sqrt(tau2) (lattice sites: the hole radius). Appends to ``out`` (a
    ``Created``) from ``n_out``; returns (new n_out, accepted translated, accepted lattice).
    """
    cand_x = cand.cand_x
    cand_z = cand.cand_z
    n_cand = cand.n
    site_x = sites.site_x
    site_z = sites.site_z
    out_x = out.out_x
    out_z = out.out_z
    bed_x = bed.bed_x
    bed_z = bed.bed_z
    x_in = zone.x_in
    sgn = zone.sgn
    D = zone.D
    level = zone.level
    zmin_bed = radii.zmin_bed
    tau2_t = radii.tau2_t
    tau2 = radii.tau2
    a_t = 0
    a_l = 0
    total = n_cand + site_x.size
    for c in range(total):
        if c < n_cand:
            px = cand_x[c]
            pz = cand_z[c]
        else:
            px = site_x[c - n_cand]
            pz = site_z[c - n_cand]
        s = sgn * (x_in - px)
        if s <= 0.0 or s > D or pz >= level:
            continue
        if pz < bed_at(px, bed_x, bed_z) + zmin_bed:
            continue
        if n_out >= out_x.size:
            break
        r2 = tau2_t if c < n_cand else tau2
        ok = _free(px, pz, cg, occ, r2)
        if ok:
            for q in range(n_out):
                ex = out_x[q] - px
                ez = out_z[q] - pz
                if ex * ex + ez * ez < r2:
                    ok = False
                    break
        if ok:
            out_x[n_out] = px
            out_z[n_out] = pz
            n_out += 1
            if c < n_cand:
                a_t += 1
            else:
                a_l += 1
    return n_out, a_t, a_l


@njit(cache=True, parallel=True, nogil=True)
def apply_kinds(n, flags, kind, mask):
    """Kind changes from the flags; ``mask`` = rows to delete; returns their count."""
    c = 0
    for i in prange(n):
        f = flags[i]
        mask[i] = (f & DELETE) != 0
        if f & DELETE:
            c += 1
        if f & TO_FLUID:
            kind[i] = 0
        elif f & TO_BUFFER:
            kind[i] = 2
        flags[i] = 0
    return c


@njit(cache=True, parallel=True, nogil=True)
def clear_flags(n, flags):
    for i in prange(n):
        flags[i] = 0


@njit(cache=True, parallel=True, nogil=True)
def impose_velocity(n, kind, x, z, u, w, x_in, sgn, D, zp0, dzp, prof, w_on):
    """u, w of the zone's buffer particles: profile prof[0|1, p] linear in z (step 10);
    w times ``w_on`` (0: the buffer moves horizontally and carries the w it moves with)."""
    npt = prof.shape[1]
    for i in prange(n):
        if kind[i] != 2:
            continue
        s = sgn * (x_in - x[i])
        if s <= 0.0 or s > D:
            continue
        q = (z[i] - zp0) / dzp
        k = int(math.floor(q))
        if k < 0:
            k = 0
            a = 0.0
        elif k >= npt - 1:
            k = npt - 2
            a = 1.0
        else:
            a = q - k
        u[i] = (1.0 - a) * prof[0, k] + a * prof[0, k + 1]
        w[i] = w_on * ((1.0 - a) * prof[1, k] + a * prof[1, k + 1])


@njit(cache=True)
def profile_flux(zp, up, z_bed, z_top, level, rho0, B, xi, g):
    """Mass flux (kg/m/s) of the profile u(z) (linear between the points zp, constant
    above the last) through a vertical from the bed to ``z_top``, with the hydrostatic
    density of the surface ``level``."""
    q = 0.0
    for k in range(zp.size - 1):
        za = max(zp[k], z_bed)
        zb = min(zp[k + 1], z_top)
        if zb <= za:
            continue
        h = zp[k + 1] - zp[k]
        for zz in (za, zb):
            a = (zz - zp[k]) / h
            _, rh = hydrostatic(zz, level, rho0, B, xi, g)
            q += 0.5 * (zb - za) * rh * ((1.0 - a) * up[k] + a * up[k + 1])
    za = max(zp[zp.size - 1], z_bed)
    if z_top > za:
        for zz in (za, z_top):
            _, rh = hydrostatic(zz, level, rho0, B, xi, g)
            q += 0.5 * (z_top - za) * rh * up[up.size - 1]
    return q


@njit(cache=True, inline="always")
def _weight(s, D, dr):
    """Buffer weight of the smoothed count: 0 at both faces, 1 from dr inside them."""
    return min(1.0, s / dr, (D - s) / dr)


@njit(cache=True)
def ledger_terms(n, kind, x, m, flags, x_in, sgn, D, dr, out_x, a, b, m_new):
    """(face, count) of the mass-flux controller after this step's flags and creations.

    ``face``: the half-hat sum over particles within dr of x_in, + m (1 - s/dr)/2 on the
    buffer side, - m (1 + s/dr)/2 on the fluid side; added to the transferred mass it makes
    the transfer continuous in time (a lattice column crossing x_in adds its mass in one
    step; with the face term it arrives linearly while the column travels dr).
    ``count``: buffer particles weighted by ``_weight`` (a column entering or leaving at
    either face counts in as it travels its last dr). Created rows a..b of out_x count,
    with mass ``m_new`` in the face term.
    """
    face = 0.0
    cnt = 0.0
    for i in range(n):
        k = kind[i]
        if k == 1:
            continue
        s = sgn * (x_in - x[i])
        if s <= -dr or s > D:
            continue
        f = flags[i]
        if f & DELETE:
            continue
        if s <= 0.0:
            face -= 0.5 * m[i] * (1.0 + s / dr)
            continue
        if (k == 2 and not (f & TO_FLUID)) or (k == 0 and (f & TO_BUFFER)):
            if s < dr:
                face += 0.5 * m[i] * (1.0 - s / dr)
            cnt += _weight(s, D, dr)
    for q in range(a, b):
        s = sgn * (x_in - out_x[q])
        if s < dr:
            face += 0.5 * m_new * (1.0 - s / dr)
        cnt += _weight(s, D, dr)
    return face, cnt


@njit(cache=True)
def site_target(site_x, site_z, x_in, sgn, D, dr, level):
    """The smoothed count of a full lattice below ``level``."""
    c = 0.0
    for q in range(site_x.size):
        if site_z[q] < level:
            c += _weight(sgn * (x_in - site_x[q]), D, dr)
    return c


@njit(cache=True)
def best_site(sites, cg, occ, level, out, n_out, c2min):
    """Index of the lattice site below ``level`` farthest from every surviving particle
    and created row (the first ``n_out`` of ``out``), or -1 when none is farther than
    sqrt(c2min)."""
    site_x = sites.site_x
    site_z = sites.site_z
    out_x = out.out_x
    out_z = out.out_z
    cs = cg.grid[2]
    best = -1
    bd = c2min
    for q in range(site_x.size):
        px = site_x[q]
        pz = site_z[q]
        if pz >= level:
            continue
        d2 = cs * cs
        for r in range(n_out):
            ex = out_x[r] - px
            ez = out_z[r] - pz
            d2 = min(d2, ex * ex + ez * ez)
        # stop once this site cannot beat the best so far
        d2 = _nearest2(px, pz, cg, occ, d2, bd)
        if d2 > bd:
            bd = d2
            best = q
    return best


@njit(cache=True)
def most_crowded(n, kind, x, z, flags, nbr_start, nbr_j, x_in, sgn, D, dr):
    """Index of the buffer particle (at least dr inside both faces) nearest to another
    surviving particle, or -1."""
    best = -1
    bd = math.inf
    for i in range(n):
        if kind[i] != 2 or flags[i] != 0:
            continue
        s = sgn * (x_in - x[i])
        if s < dr or s > D - dr:
            continue
        for kk in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[kk]
            if j == i or kind[j] == 1 or (flags[j] & DELETE):
                continue
            ex = x[i] - x[j]
            ez = z[i] - z[j]
            d2 = ex * ex + ez * ez
            if d2 < bd:
                bd = d2
                best = i
    return best


@njit(cache=True)
def mark_rows(n, kind, x, z, x_in, sgn, D, idx, zs, c):
    """Append the zone's buffer rows and their z to idx/zs from ``c``; the new count."""
    for i in range(n):
        if kind[i] != 2:
            continue
        s = sgn * (x_in - x[i])
        if s > 0.0 and s <= D:
            idx[c] = i
            zs[c] = z[i]
            c += 1
    return c


@njit(cache=True, parallel=True, nogil=True)
def restore_rows(c, idx, zs, z):
    """Put the marked particles back on their rows (z) after the drift."""
    for k in prange(c):
        z[idx[k]] = zs[k]


@njit(cache=True, parallel=True, nogil=True)
def init_new(a, b, z, rho, p, m, level, rho0, B, xi, g, dr):
    """Hydrostatic density, pressure and mass rho dr^2 of new rows [a, b)."""
    for i in prange(a, b):
        ph, rh = hydrostatic(z[i], level, rho0, B, xi, g)
        p[i] = ph
        rho[i] = rh
        m[i] = rh * dr * dr


@njit(cache=True, parallel=True, nogil=True)
def column_height(n, kind, x, z, x_in, sgn, width, bed_x, bed_z):
    """Weighted (sum of wt (z - z_b), sum of wt) over fluid particles with 0 <= -s < width
    (the column next to the buffer), wt = sin^2(pi s / width): a particle enters and leaves
    the column with zero weight, so the mean height does not jump when one crosses an
    edge (a hard window made the 2 x mean estimator noisy by up to 0.5 dr)."""
    sh = 0.0
    c = 0.0
    for i in prange(n):
        if kind[i] != 0:
            continue
        s = -sgn * (x_in - x[i])
        if s >= 0.0 and s < width:
            wt = math.sin(math.pi * s / width) ** 2
            sh += wt * (z[i] - bed_at(x[i], bed_x, bed_z))
            c += wt
    return sh, c


@njit(cache=True)
def surface_and_velocity(px, zb, z_top, dz, z_alpha, cg, pf, u, h):
    """The surface of the column standing on the bed at px (first_crossing_above_wet of
    the fluid fraction sampled every dz from zb + dz/2 to z_top) and u(px, z_alpha).
    u is the fluid's alone: the driven buffer within the kernel's reach carries the
    imposed velocity, which would feed the wave model's own state back to it."""
    su, sw = shepard(px, z_alpha, cg, pf, u, 0, 0, h)
    ua = su / sw if sw > 0.0 else np.nan
    k = 0
    zq = zb + 0.5 * dz
    while zq <= z_top:
        k += 1
        zq += dz
    zs = np.empty(k)
    cs = np.empty(k)
    zq = zb + 0.5 * dz
    for i in range(k):
        zs[i] = zq
        _, cs[i] = shepard(px, zq, cg, pf, u, 0, 2, h)
        zq += dz
    return first_crossing_above_wet(zs, cs, dz, zb), ua


@njit(cache=True, parallel=True, nogil=True)
def damp(n, kind, x, u, w, xa, length, sigma, dt):
    """Velocity relaxation u /= 1 + sigma ((x - xa)/L)^2 dt in the zone [xa, xa + L]."""
    for i in prange(n):
        if kind[i] != 0:
            continue
        q = (x[i] - xa) / length
        if q <= 0.0:
            continue
        if q > 1.0:
            q = 1.0
        f = 1.0 / (1.0 + sigma * q * q * dt)
        u[i] *= f
        w[i] *= f


@njit(cache=True, parallel=True, nogil=True)
def column_velocity(n, kind, x, u, x_in, sgn, width):
    """(sum of u, count) over fluid particles with 0 <= -s < width (next to the zone)."""
    su = 0.0
    c = 0
    for i in prange(n):
        if kind[i] != 0:
            continue
        s = -sgn * (x_in - x[i])
        if s >= 0.0 and s < width:
            su += u[i]
            c += 1
    return su, c
