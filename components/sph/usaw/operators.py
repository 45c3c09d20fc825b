"""USAW equation units: segment pairs, boundary values, renormalised operators (seed eq. 5).

Notation: a fluid (or buffer) particle, b its particle neighbours (the set F), s the wall
segments within 2h of a, ``gw_as = |grad gamma_as|`` (1/m) and ``n_s`` the inward normal,
so grad gamma_as = gw_as n_s; ``u_as = u_a - u_s`` (u_s = 0: fixed walls).

Vertex particles (kind 1) carry the boundary values and no volume in the sums: the core
lattice puts the first fluid row at dr/2 from the walls, so the fluid cells already tile
the fluid domain (``geometry.WallGeometry.v_volume`` keeps Ferrand's share for a lattice
that starts at dr instead).

Units, in the order the scheme runs them:

``walls`` stage
  USAW_PAIRS    (particle) (particle, segment) pairs and grad gamma_a, see gamma.py.
  USAW_VERTEX   (pair)     boundary pressure on vertices from the fluid, with the
                hydrostatic term of the wall condition  d/dn (p/rho - g.r) = 0 (eq. 4):
                    p_v = sum_b [p_b + rho_b g.(r_v - r_b)] W_vb / sum_b W_vb,
                rho_v = Tait^-1(p_v); a segment takes the mean of its two vertices
                (``usaw_seg_p``, ``usaw_seg_rho``: the wall pressure for outputs).
``forces`` stage (must be the first unit after the core's CONTINUITY and PRESSURE)
  USAW_RENORM   (particle) turns the core's fluid sums into the gamma operators:
                    a_a    <- a_a / gamma_a + (1/gamma_a) sum_s rho_s (p_a/rho_a^2
                              + p_s/rho_s^2) gw_as n_s                 (pressure, eq. 5 G)
                    drho_a <- drho_a / gamma_a - (rho_a/gamma_a) sum_s gw_as n_s . u_as
                    dgamma_a = sum_s gw_as n_s . u_as                  (eq. 8)
                The continuity wall term uses rho_a: d/dt of gamma_a rho_a = sum_b m_b w_ab
                then holds exactly (``usaw_cwall`` = 1, Ferrand's consistent operator).
                ``usaw_cwall`` = c weights it by (rho_a + (c - 1) rho_s) instead: c = 2 is
                the energy dual of the pressure wall term (for p_s = p_a the wall force's
                power and the compression work cancel), at the price of a doubled wall
                term in the divergence of wall-normal flow (an option, see
                docs/results/sph_usaw.md). ``gamma`` is integrated like ``rho``.
                The wall state (p_s, rho_s) in both terms is the one particle a sees
                through the wall condition, carried from a itself to the foot point of
                the segment: p_s = p_a + rho_a g.(r_s - r_a) = p_a - rho_a d_as g.n_s,
                rho_s = Tait^-1(p_s). Then p_s = p_a up to the hydrostatic term, the
                c = 2 pair balances energy exactly for every particle, and a particle
                squeezed toward a wall raises the pressure that pushes it back. The
                vertex state (a Shepard mean of the neighbours) lags a particle's own
                compression: with it, a particle oscillating normal to the wall gains
                energy each cycle (power - work = (m/gamma)(p_s/rho_s - p_a/rho_a)
                u . grad gamma) and at h = 2 dr the first row drifts into the wall
                (docs/results/sph_usaw.md section 6d).
  USAW_NOSLIP   (particle) laminar no-slip wall shear through the Laplacian wall flux
                (eq. 5 L, eq. 6): a_a -= (1/gamma_a) sum_s gw_as (Q_a + Q_s) / rho_a with
                Q_a = Q_s = mu u_t,as / d_as (u_t: tangential part of u_as, d_as the
                distance to the segment line, at least ``usaw_dmin`` dr). A linear velocity
                profile then has a zero discrete Laplacian at the wall (tested).
                Active when params["usaw_laminar_wall"] = 1 (no-slip walls and no k-epsilon).

Kernel arguments (``components/sph/bundles.py``): ``pairs`` the particle pair arrays;
``a`` the unit's particle arrays (``VertexArrays``, ``RenormArrays``, ``VelAccel``); ``wp``
a ``GammaPairs`` (gamma_a, the (particle, segment) pair store, segment normals); ``c`` a
``Hydro`` (gx gz rho0 B xi); ``wd`` a ``WallDist`` (nu, dr, usaw_dmin); USAW_PAIRS takes
the ``SegGrid``, ``Segments`` and ``SegPairs`` of ``gamma.segment_pairs``.

Units: SI; lengths m, p Pa, rho kg/m3, accelerations m/s2.
"""

from __future__ import annotations

from numba import njit, prange

from components.sph.bundles import (
    GammaPairs,
    Hydro,
    RenormArrays,
    SegGrid,
    Segments,
    SegPairs,
    VelAccel,
    VertexArrays,
    WallDist,
)
from components.sph.eos import density_of
from components.sph.units import Unit
from components.sph.usaw.gamma import segment_pairs


@njit(cache=True, parallel=True, nogil=True)
def vertex_state(n, pairs, a, c):
    nbr_start = pairs.nbr_start
    nbr_j = pairs.nbr_j
    wij = pairs.wij
    kind = a.kind
    x = a.x
    z = a.z
    usaw_vseg_in = a.usaw_vseg_in
    usaw_vseg_out = a.usaw_vseg_out
    p = a.p
    rho = a.rho
    usaw_seg_p = a.usaw_seg_p
    usaw_seg_rho = a.usaw_seg_rho
    gx = c.gx
    gz = c.gz
    rho0 = c.rho0
    B = c.B
    xi = c.xi
    for i in prange(n):
        if kind[i] != 1:
            continue
        sw = 0.0
        sp = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            if kind[j] == 1:
                continue
            wk = wij[k]
            sw += wk
            sp += (p[j] + rho[j] * (gx * (x[i] - x[j]) + gz * (z[i] - z[j]))) * wk
        if sw > 0.0:
            pv = sp / sw
        else:
            pv = 0.0
        rv = density_of(pv, rho0, B, xi)
        p[i] = pv
        rho[i] = rv
        so = int(usaw_vseg_out[i])
        si = int(usaw_vseg_in[i])
        if so >= 0:
            usaw_seg_p[so, 0] = pv
            usaw_seg_rho[so, 0] = rv
        if si >= 0:
            usaw_seg_p[si, 1] = pv
            usaw_seg_rho[si, 1] = rv


@njit(cache=True, parallel=True, nogil=True)
def renormalise(n, a, wp, c, usaw_cwall):
    kind = a.kind
    u = a.u
    w = a.w
    rho = a.rho
    p = a.p
    au = a.au
    aw = a.aw
    drho = a.drho
    dgamma = a.dgamma
    gamma = wp.gamma
    usaw_pair_seg = wp.usaw_pair_seg
    usaw_pair_gw = wp.usaw_pair_gw
    usaw_pair_dist = wp.usaw_pair_dist
    usaw_pair_count = wp.usaw_pair_count
    usaw_snx = wp.usaw_snx
    usaw_snz = wp.usaw_snz
    gx = c.gx
    gz = c.gz
    rho0 = c.rho0
    B = c.B
    xi = c.xi
    if n > usaw_pair_seg.shape[0]:
        raise ValueError("USAW pair arrays are smaller than the particle count: "
                         "re-run the USAW setup after the store grew")
    for a in prange(n):
        if kind[a] == 1:
            continue
        ra = rho[a]
        pa = p[a] / (ra * ra)
        wx = 0.0
        wz = 0.0
        un = 0.0
        uw = 0.0
        for k in range(usaw_pair_count[a]):
            s = usaw_pair_seg[a, k]
            gw = usaw_pair_gw[a, k]
            # the wall state a sees: its own, carried to the foot point r_a - d_as n_s by
            # the wall condition d/dn (p/rho - g.r) = 0 (module docstring)
            ps = p[a] - ra * usaw_pair_dist[a, k] * (gx * usaw_snx[s] + gz * usaw_snz[s])
            rs = density_of(ps, rho0, B, xi)
            c = rs * (pa + ps / (rs * rs)) * gw
            wx += c * usaw_snx[s]
            wz += c * usaw_snz[s]
            ung = gw * (usaw_snx[s] * u[a] + usaw_snz[s] * w[a])
            un += ung
            uw += (ra + (usaw_cwall - 1.0) * rs) * ung
        ig = 1.0 / gamma[a]
        au[a] = (au[a] + wx) * ig
        aw[a] = (aw[a] + wz) * ig
        drho[a] = (drho[a] - uw) * ig
        dgamma[a] += un


@njit(cache=True, parallel=True, nogil=True)
def noslip_wall(n, a, wp, wd, usaw_laminar_wall):
    kind = a.kind
    u = a.u
    w = a.w
    au = a.au
    aw = a.aw
    gamma = wp.gamma
    usaw_pair_seg = wp.usaw_pair_seg
    usaw_pair_gw = wp.usaw_pair_gw
    usaw_pair_dist = wp.usaw_pair_dist
    usaw_pair_count = wp.usaw_pair_count
    usaw_snx = wp.usaw_snx
    usaw_snz = wp.usaw_snz
    nu = wd.nu
    dr = wd.dr
    usaw_dmin = wd.usaw_dmin
    if usaw_laminar_wall == 0.0:
        return
    dmin = usaw_dmin * dr
    for a in prange(n):
        if kind[a] == 1:
            continue
        fx = 0.0
        fz = 0.0
        for k in range(usaw_pair_count[a]):
            s = usaw_pair_seg[a, k]
            nx = usaw_snx[s]
            nz = usaw_snz[s]
            un = u[a] * nx + w[a] * nz
            utx = u[a] - un * nx
            utz = w[a] - un * nz
            d = max(usaw_pair_dist[a, k], dmin)
            c = 2.0 * usaw_pair_gw[a, k] * nu / d
            fx += c * utx
            fz += c * utz
        au[a] -= fx / gamma[a]
        aw[a] -= fz / gamma[a]


def pairs_unit(n, kind, x, z, sg, seg, out, ggx, ggz, stats, h):
    """USAW_PAIRS kernel: grows the (rows, K) pair arrays of ``out`` (a ``SegPairs``) *in
    place* when the store holds more particles than they have rows (open-boundary inflow,
    periodic ghosts), so every unit bound to them sees the new buffers, then calls the numba
    kernel ``gamma.segment_pairs`` (``sg`` a ``SegGrid``, ``seg`` the ``Segments``)."""
    pair_seg = out.usaw_pair_seg
    pair_count = out.usaw_pair_count
    if n > pair_seg.shape[0] or n > pair_count.shape[0]:
        rows = max(n, 2 * pair_seg.shape[0])
        for arr in (pair_seg, out.usaw_pair_gw, out.usaw_pair_dist):
            arr.resize((rows, arr.shape[1]), refcheck=False)
        pair_count.resize(rows, refcheck=False)
        stats[1] += 1.0  # number of growths
    return segment_pairs(n, kind, x, z, sg, seg, out, ggx, ggz, stats, h)


_SEG = ("usaw_sx0", "usaw_sz0", "usaw_sx1", "usaw_sz1", "usaw_snx", "usaw_snz", "usaw_slen")
_PAIRS = ("usaw_pair_seg", "usaw_pair_gw", "usaw_pair_dist", "usaw_pair_count")

USAW_PAIRS = Unit(
    "usaw_pairs", pairs_unit, phase="particle",
    reads=("kind", "x", "z", "usaw_grid", "usaw_cstart", "usaw_csegs", *_SEG),
    writes=(*_PAIRS, "ggx", "ggz", "usaw_stats"), params=("h",),
    fields=(("gamma", 1.0), ("ggx", 0.0), ("ggz", 0.0), ("usaw_vseg_in", -1.0),
            ("usaw_vseg_out", -1.0)),
    bundles=("kind", "x", "z", SegGrid, Segments, SegPairs, "ggx", "ggz", "usaw_stats", "h"),
    doc=__doc__,
)
USAW_VERTEX = Unit(
    "usaw_vertex_state", vertex_state, phase="pair",
    reads=("kind", "x", "z", "usaw_vseg_in", "usaw_vseg_out"),
    writes=("p", "rho", "usaw_seg_p", "usaw_seg_rho"), params=("gx", "gz", "rho0", "B", "xi"),
    bundles=(VertexArrays, Hydro), doc=__doc__,
)
USAW_RENORM = Unit(
    "usaw_renormalise", renormalise, phase="particle",
    reads=("kind", "u", "w", "rho", "p", "gamma", "usaw_pair_seg", "usaw_pair_gw",
           "usaw_pair_dist", "usaw_pair_count", "usaw_snx", "usaw_snz"),
    writes=("au", "aw", "drho", "dgamma"), params=("usaw_cwall", "gx", "gz", "rho0", "B", "xi"),
    integrates=(("gamma", "dgamma"),), bundles=(RenormArrays, GammaPairs, Hydro, "usaw_cwall"),
    doc=__doc__,
)
USAW_NOSLIP = Unit(
    "usaw_noslip_wall", noslip_wall, phase="particle",
    reads=("kind", "u", "w", "gamma", *_PAIRS, "usaw_snx", "usaw_snz"),
    writes=("au", "aw"), params=("nu", "dr", "usaw_dmin", "usaw_laminar_wall"),
    bundles=(VelAccel, GammaPairs, WallDist, "usaw_laminar_wall"), doc=__doc__,
)

