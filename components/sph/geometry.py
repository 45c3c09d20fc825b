"""Wall geometry from the scene, its checks, and the initial particle lattice.

The fluid region is {x0 < x < x1 (where an end is a wall), z > z_b(x)} minus the
obstacle polygons; z_b is the piecewise-linear bed of [bathymetry]; vertical side walls rise
from the bed to ``sph.z1``. The particles start on one lattice of pitch dr with nodes at
x0 + (i + 1/2) dr and z_ref + (j + 1/2) dr, z_ref the lowest bed point, so a flat bed
and the side walls lie half-way between fluid and wall rows (the bed's wall particles on a
slope: see below).

* fluid particles: lattice nodes inside a ``[[sph.fluid]]`` box, in the fluid region and at
  least 0.45 dr from every wall segment; hydrostatic initial density below the box top;
* dummy wall particles: nodes in the solid within ``layers * dr`` of a wall segment,
  ``layers = ceil(2 h / dr)`` (the kernel support): the lattice's, or under the bed and in
  the side walls the lattice's columns each moved up to put the bed on a particle face at
  the column's centre (``sph.bed_layout``, :func:`wall_particles`).

Checks reject an overhanging/self-intersecting bed, self-intersecting obstacles and
geometry too small for dr (an obstacle thinner than 2 dr, a domain narrower than 10 dr).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

SOLID_DISTANCE_MIN = 0.45  # fluid nodes closer than this (in dr) to a wall are dropped
# a fluid box's top may lie this far (in dr) off the particle rows: each row carries dr of
# depth, so the filled water ends on a row face, up to dr / 2 from the top asked for
LEVEL_TOLERANCE = 0.1


@dataclass
class Geometry:
    bed_x: np.ndarray
    bed_z: np.ndarray
    seg: np.ndarray          # wall segments (m, 4): xa, za, xb, zb
    vertices: np.ndarray     # (k, 2)
    segments: np.ndarray     # (m, 2) vertex indices
    poly: np.ndarray         # obstacle vertices concatenated (k, 2)
    poly_start: np.ndarray   # (n_obst + 1,)
    x0: float
    x1: float
    left_wall: bool
    right_wall: bool
    z1: float
    z_ref: float


def _segments_cross(a, b, c, d) -> bool:
    def orient(p, q, r):
        return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    o1, o2 = orient(a, b, c), orient(a, b, d)
    o3, o4 = orient(c, d, a), orient(c, d, b)
    return (o1 * o2 < 0) and (o3 * o4 < 0)


def polygon_self_intersects(pts) -> bool:
    n = len(pts)
    for i in range(n):
        a, b = pts[i], pts[(i + 1) % n]
        for j in range(i + 1, n):
            if j == i or (j + 1) % n == i or (i + 1) % n == j:
                continue
            if _segments_cross(a, b, pts[j], pts[(j + 1) % n]):
                return True
    return False


MIN_GAP_DR = 3.0    # water between two walls needs this many spacings (2.5 failed: case B)


def polyline_gap(a: list, a_closed: bool, b: list, b_closed: bool) -> float:
    """Smallest distance between two polylines (0 where they touch or cross): the closest
    pair of two segments always has a vertex of one of them at one end, so it is the
    nearest distance of either polyline's vertices to the other's segments."""
    def segs(pts: list, closed: bool) -> list:
        n = len(pts)
        return [(pts[k], pts[(k + 1) % n]) for k in range(n if closed else n - 1)]

    sa, sb = segs(a, a_closed), segs(b, b_closed)
    if any(_segments_cross(p0, p1, q0, q1) for p0, p1 in sa for q0, q1 in sb):
        return 0.0
    best = math.inf
    for pts, other in ((a, sb), (b, sa)):
        v = np.asarray(pts, dtype=float)
        seg = np.array([[*q0, *q1] for q0, q1 in other], dtype=float)
        qx, qz = nearest_on_segments(v[:, 0], v[:, 1], seg)
        best = min(best, float(np.hypot(qx - v[:, 0], qz - v[:, 1]).min()))
    return best


def check_geometry(p) -> list[str]:
    """Geometry violations for SPHParams ``p`` (messages name the scene key)."""
    e: list[str] = []
    bx = [q[0] for q in p.bed]
    if any(b <= a for a, b in zip(bx, bx[1:], strict=False)):
        e.append("bathymetry.points: x must increase strictly (an overhanging or "
                 "self-intersecting bed cannot be a function z_b(x))")
        return e
    if p.x1 - p.x0 < 10 * p.dr:
        e.append(f"sph.x0={p.x0}, sph.x1={p.x1}: the domain is narrower than 10 dr "
                 f"(dr={p.dr}); dr is too large for the geometry")
    if bx[0] > p.x0 or bx[-1] < p.x1:
        e.append(f"bathymetry.points: must cover sph.x0..sph.x1 = {p.x0}..{p.x1}")
        return e
    zb = np.interp([p.x0, p.x1], bx, [q[1] for q in p.bed])
    if p.z1 <= max(zb) + 2 * p.dr:
        e.append(f"sph.z1={p.z1}: side walls must rise above the bed by more than 2 dr")
    for i, poly in enumerate(p.obstacles):
        if len(poly) < 3:
            e.append(f"obstacles[{i}].polygon: needs at least 3 vertices")
            continue
        if polygon_self_intersects(poly):
            e.append(f"obstacles[{i}].polygon: self-intersecting polygon")
        xs = [q[0] for q in poly]
        zs = [q[1] for q in poly]
        area = 0.5 * abs(sum(xs[k] * zs[(k + 1) % len(xs)] - xs[(k + 1) % len(xs)] * zs[k]
                             for k in range(len(xs))))
        if min(max(xs) - min(xs), max(zs) - min(zs)) < 2 * p.dr or area < 4 * p.dr ** 2:
            e.append(f"obstacles[{i}].polygon: smaller than 2 dr (dr={p.dr}); too coarse "
                     "to resolve, refine sph.dr")
    bed = [(float(q[0]), float(q[1])) for q in p.bed]
    for i, poly in enumerate(p.obstacles):
        if len(poly) < 3:
            continue
        others = [("the bed", bed, False)] + [(f"obstacles[{j}]", o, True)
                                              for j, o in enumerate(p.obstacles) if j > i]
        shape = [(float(x), float(z)) for x, z in poly]
        gaps = [(polyline_gap(shape, True, other, closed), name)
                for name, other, closed in others]
        narrow = [(g, n) for g, n in gaps if 1e-9 < g < MIN_GAP_DR * p.dr]
        if narrow:
            gap, name = min(narrow)
            e.append(f"obstacles[{i}].polygon: the water gap to {name} is {gap:.4g} m, "
                     f"fewer than {MIN_GAP_DR:g} particle spacings (dr={p.dr}): the fluid "
                     "there cannot be resolved and is squeezed into the walls; refine sph.dr "
                     "or widen the gap")
    for i, b in enumerate(p.fluid):
        if b[2] - b[0] < 2 * p.dr or b[3] - b[1] < 2 * p.dr:
            e.append(f"sph.fluid[{i}].box={list(b)}: thinner than 2 dr (dr={p.dr})")
    return e


def level_warnings(p) -> list[str]:
    """A fluid box top (a coupled scene's still level) more than LEVEL_TOLERANCE dr off the
    particle rows: the SPH water starts that much too low or high. A warning, not an error:
    obstacles laid out on the lattice of the scene's dr (seed case B's blocks at dr = 0.01)
    move off it at a spacing that fits the depth, which is worse (the 0.05 m gaps between
    the blocks kept 3 of their 5 columns at 0.465 / 46 m and the run failed at 0.19 s).
    ``p`` must have passed ``check_params`` (the service's setup and ``warn_scene`` do)."""
    if not p.fluid:
        return []
    z_ref = build_geometry(p).z_ref
    out = []
    for i, b in enumerate(p.fluid):
        off = level_offset(b[3], z_ref, p.dr)
        if b[3] > z_ref and abs(off) > LEVEL_TOLERANCE * p.dr:
            lo, hi = fitting_dr(b[3] - z_ref, p.dr)
            out.append(f"sph.fluid[{i}] top z = {b[3]:g} m (coupled scenes without "
                       "[[sph.fluid]] fill to the still-water level) is "
                       f"{off / p.dr:+.2f} dr off the particle rows (nodes at z_ref + "
                       f"(j + 1/2) dr, z_ref = {z_ref:g} m the lowest bed point): the SPH "
                       f"water starts {abs(off) * 1e3:.3g} mm too "
                       f"{'low' if off < 0 else 'high'} (tolerance {LEVEL_TOLERANCE:g} dr); "
                       f"sph.dr = {lo:.6g} or {hi:.6g} fits")
    return out


def level_offset(top: float, z_ref: float, dr: float) -> float:
    """Where the water a box fills up to ``top`` really ends, minus ``top`` (m): the box
    keeps lattice nodes z_ref + (j + 1/2) dr below its top, and each carries dr of depth,
    so the filled water ends at z_ref + (j_max + 1) dr; |offset| <= dr / 2."""
    j = math.floor((top - z_ref) / dr - 0.5 - 1e-9)
    return z_ref + (j + 1) * dr - top


def fitting_dr(depth: float, dr: float) -> tuple[float, float]:
    """The spacings nearest ``dr`` (>= and < it when depth >= dr) that put a whole number
    of rows in ``depth`` > 0: depth / n and depth / (n + 1), n = max(floor(depth / dr), 1)."""
    n = max(math.floor(depth / dr), 1)
    return depth / n, depth / (n + 1)


def fit_dr(depth: float, dr: float) -> float:
    """The spacing nearest ``dr`` that puts a whole number of rows in ``depth`` (``dr``
    itself when there is no water: depth <= 0)."""
    return depth / max(round(depth / dr), 1) if depth > 0 else dr


def build_geometry(p) -> Geometry:
    bx = np.array([q[0] for q in p.bed])
    bz = np.array([q[1] for q in p.bed])
    left = p.left == "wall"
    right = p.right == "wall"
    # bed clipped to the SPH domain (extended by the kernel support at non-wall ends)
    ext = math.ceil(2 * p.h_over_dr) * p.dr + p.dr
    xa = p.x0 if left else p.x0 - ext
    xb = p.x1 if right else p.x1 + ext
    inner = (bx > xa) & (bx < xb)
    ex = np.concatenate([[xa], bx[inner], [xb]])
    ez = np.interp(ex, bx, bz)
    verts = [(float(a), float(b)) for a, b in zip(ex, ez, strict=True)]
    segs = [(k, k + 1) for k in range(len(verts) - 1)]
    if left:
        verts.append((p.x0, p.z1))
        segs.append((len(verts) - 1, 0))
    if right:
        verts.append((p.x1, p.z1))
        segs.append((len(ex) - 1, len(verts) - 1))
    poly, start = [], [0]
    for ob in p.obstacles:
        k0 = len(verts)
        for q in ob:
            verts.append((float(q[0]), float(q[1])))
            poly.append((float(q[0]), float(q[1])))
        for k in range(len(ob)):
            segs.append((k0 + k, k0 + (k + 1) % len(ob)))
        start.append(len(poly))
    V = np.array(verts, dtype=np.float64)
    S = np.array(segs, dtype=np.int64)
    seg = np.concatenate([V[S[:, 0]], V[S[:, 1]]], axis=1)
    return Geometry(bed_x=ex, bed_z=ez, seg=seg, vertices=V, segments=S,
                    poly=np.array(poly, dtype=np.float64).reshape(-1, 2),
                    poly_start=np.array(start, dtype=np.int64), x0=p.x0, x1=p.x1,
                    left_wall=left, right_wall=right, z1=p.z1, z_ref=float(ez.min()))


@njit(cache=True)
def _seg_dist(px, pz, seg):
    best = np.inf
    for s in range(seg.shape[0]):
        ax, az, bx, bz = seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3]
        dx, dz = bx - ax, bz - az
        L2 = dx * dx + dz * dz
        t = 0.0 if L2 == 0.0 else ((px - ax) * dx + (pz - az) * dz) / L2
        t = min(max(t, 0.0), 1.0)
        ex, ez = ax + t * dx - px, az + t * dz - pz
        d = math.sqrt(ex * ex + ez * ez)
        if d < best:
            best = d
    return best


@njit(cache=True)
def _in_poly(px, pz, poly, a, b):
    inside = False
    j = b - 1
    for i in range(a, b):
        xi, zi, xj, zj = poly[i, 0], poly[i, 1], poly[j, 0], poly[j, 1]
        if (zi > pz) != (zj > pz):
            xc = xi + (pz - zi) * (xj - xi) / (zj - zi)
            if px < xc:
                inside = not inside
        j = i
    return inside


@njit(cache=True)
def is_solid(px, pz, bed_x, bed_z, x0, x1, left, right, z1, poly, poly_start):
    if pz < np.interp(px, bed_x, bed_z):
        return True
    if left and px < x0 and pz <= z1:
        return True
    if right and px > x1 and pz <= z1:
        return True
    for k in range(poly_start.size - 1):
        if _in_poly(px, pz, poly, poly_start[k], poly_start[k + 1]):
            return True
    return False


@njit(cache=True)
def classify(px, pz, bed_x, bed_z, x0, x1, left, right, z1, poly, poly_start, seg, out_s,
             out_d):
    for i in range(px.size):
        out_s[i] = is_solid(px[i], pz[i], bed_x, bed_z, x0, x1, left, right, z1, poly,
                            poly_start)
        out_d[i] = _seg_dist(px[i], pz[i], seg)


@njit(cache=True)
def bed_wall_top(px, bed_x, bed_z, x0, z_ref, dr, columns):
    """The top dummy particle of the bed in the lattice column of px. ``columns``
    (``bed_layout = "columns"``): dr / 2 below the bed at the column's centre. Else the
    highest lattice node below the bed there: on a sloping bed the dummy particles are a
    staircase whose top lies 0 to 1 dr below the polyline; on a flat bed on the lattice,
    dr / 2 below it."""
    col = math.floor((px - x0) / dr)
    zc = np.interp(x0 + (col + 0.5) * dr, bed_x, bed_z)
    if columns:
        return zc - 0.5 * dr
    return z_ref + (math.ceil((zc - z_ref) / dr - 0.5) - 0.5) * dr


@njit(cache=True)
def _below_bed_face(px, pz, bed_x, bed_z, x0, z_ref, dr, columns):
    """pz lies below the face of the bed's dummy particles in px's lattice column."""
    return pz < bed_wall_top(px, bed_x, bed_z, x0, z_ref, dr, columns) + 0.5 * dr


@njit(cache=True, inline="always")
def _escaped(xi, zi, bed_x, bed_z, x0, x1, left, right, z1, poly, poly_start, margin, z_ref,
             dr, columns):
    """The points ``margin`` above, left and right of (xi, zi) all lie in the solid; in the
    bed, below the face of the dummy particles' cells (see :func:`count_escaped`)."""
    if not (is_solid(xi, zi + margin, bed_x, bed_z, x0, x1, left, right, z1, poly,
                     poly_start) and
            is_solid(xi + margin, zi, bed_x, bed_z, x0, x1, left, right, z1, poly,
                     poly_start) and
            is_solid(xi - margin, zi, bed_x, bed_z, x0, x1, left, right, z1, poly,
                     poly_start)):
        return False
    # the bed: the square of half-side margin around the particle inside every column it
    # overlaps (x - margin, x, x + margin: at most two when margin <= dr / 2), its top
    # edge below each column's face
    zt = zi + margin
    return not (zi < np.interp(xi, bed_x, bed_z) and x0 <= xi <= x1 and not (
        _below_bed_face(xi, zt, bed_x, bed_z, x0, z_ref, dr, columns) and
        _below_bed_face(xi + margin, zt, bed_x, bed_z, x0, z_ref, dr, columns) and
        _below_bed_face(xi - margin, zt, bed_x, bed_z, x0, z_ref, dr, columns)))


@njit(cache=True, parallel=True, nogil=True)
def count_escaped(n, kind, x, z, bed_x, bed_z, x0, x1, left, right, z1, poly, poly_start,
                  margin, z_ref, dr, columns):
    """Fluid particles inside the solid by more than ``margin`` (penetrated a wall): the
    points ``margin`` above, left and right of the particle all lie in it. In the bed the
    solid is the cells of its dummy particles (each column's top node + dr/2,
    :func:`bed_wall_top`), which on a slope is not the polyline: with the lattice layout a
    particle resting on a step a dr below the polyline, or in a step's corner against its
    riser (below the next column's face, beside it), is not inside the wall; with the
    columns layout the faces lie up to dr / (2 s) off a 1:s slope."""
    c = 0
    for i in prange(n):
        if kind[i] == 0 and _escaped(x[i], z[i], bed_x, bed_z, x0, x1, left, right, z1,
                                     poly, poly_start, margin, z_ref, dr, columns):
            c += 1
    return c


@njit(cache=True, nogil=True)
def first_escaped(n, kind, x, z, bed_x, bed_z, x0, x1, left, right, z1, poly, poly_start,
                  margin, z_ref, dr, columns):
    """The row of the first particle :func:`count_escaped` counts (-1: none)."""
    for i in range(n):
        if kind[i] == 0 and _escaped(x[i], z[i], bed_x, bed_z, x0, x1, left, right, z1,
                                     poly, poly_start, margin, z_ref, dr, columns):
            return i
    return -1


def classify_points(g: Geometry, px: np.ndarray, pz: np.ndarray):
    solid = np.zeros(px.size, dtype=np.bool_)
    dist = np.zeros(px.size)
    classify(px, pz, g.bed_x, g.bed_z, g.x0, g.x1, g.left_wall, g.right_wall, g.z1, g.poly,
             g.poly_start, g.seg, solid, dist)
    return solid, dist


def lattice(g: Geometry, dr: float, xa: float, za: float, xb: float, zb: float):
    i0 = math.floor((xa - g.x0) / dr - 0.5) - 1
    i1 = math.ceil((xb - g.x0) / dr - 0.5) + 1
    j0 = math.floor((za - g.z_ref) / dr - 0.5) - 1
    j1 = math.ceil((zb - g.z_ref) / dr - 0.5) + 1
    xs = g.x0 + (np.arange(i0, i1 + 1) + 0.5) * dr
    zs = g.z_ref + (np.arange(j0, j1 + 1) + 0.5) * dr
    X, Z = np.meshgrid(xs, zs)
    X, Z = X.ravel(), Z.ravel()
    keep = (X >= xa) & (X <= xb) & (Z >= za) & (Z <= zb)
    return X[keep], Z[keep]


def fluid_particles(g: Geometry, p) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(x, z, z_top) of fluid particles from the [[sph.fluid]] boxes (z_top: box top)."""
    xs, zs, tops = [], [], []
    eps = 1e-9 * p.dr
    for (bx0, bz0, bx1, bz1) in p.fluid:
        x, z = lattice(g, p.dr, bx0 + eps, bz0 + eps, bx1 - eps, bz1 - eps)
        solid, dist = classify_points(g, x, z)
        keep = ~solid & (dist >= SOLID_DISTANCE_MIN * p.dr)
        if not g.left_wall:
            keep &= x >= g.x0
        if not g.right_wall:
            keep &= x < g.x1
        xs.append(x[keep])
        zs.append(z[keep])
        tops.append(np.full(int(keep.sum()), bz1))
    if not xs:
        return np.zeros(0), np.zeros(0), np.zeros(0)
    x, z, t = np.concatenate(xs), np.concatenate(zs), np.concatenate(tops)
    # overlapping boxes: keep one particle per lattice node
    key = np.floor((x - g.x0) / p.dr).astype(np.int64) * 10_000_019 + np.floor(
        (z - g.z_ref) / p.dr).astype(np.int64)
    _, first = np.unique(key, return_index=True)
    first.sort()
    return x[first], z[first], t[first]


def column_shift(g: Geometry, x: np.ndarray, dr: float) -> np.ndarray:
    """How far the ``bed_layout = "columns"`` layout moves the lattice column of each x
    (a column centre) up: the bed at the column's centre minus the nearest row face of the
    lattice there, in [-dr/2, dr/2); 0 on a flat bed at the lowest bed point."""
    zc = np.interp(x, g.bed_x, g.bed_z) - g.z_ref
    return zc - dr * np.floor(zc / dr + 0.5)


def wall_particles(g: Geometry, p, layers: int) -> tuple[np.ndarray, np.ndarray]:
    """Dummy wall particles: solid nodes within ``layers * dr`` of a wall segment.

    ``p.bed_layout = "lattice"``: nodes of the lattice. ``"columns"``: the bed and the side
    walls take the nodes of each lattice column moved up by :func:`column_shift`, so that
    the bed lies on the top face of the column's dummy particles at its centre: on a slope
    of 1:s the faces step by dr / s from column to column instead of a dr every s columns.
    The obstacles keep the lattice's nodes above the bed (below it the bed's columns
    go on)."""
    L = layers * p.dr
    V = g.vertices
    box = (V[:, 0].min() - L, V[:, 1].min() - L - p.dr, V[:, 0].max() + L,
           V[:, 1].max() + L + p.dr)
    columns = p.bed_columns
    x, z = lattice(g, p.dr, *box)
    if columns:
        z = z + column_shift(g, x, p.dr)
    solid, dist = classify_points(g, x, z)
    keep = solid & (dist <= L) & (z >= box[1] + p.dr) & (z <= box[3] - p.dr)
    if columns and g.poly_start.size > 1:
        # above the bed the moved nodes inside an obstacle give way to the obstacle's
        # lattice nodes (same columns); those within dr/4 above the bed are dropped, so
        # that none comes closer than 0.75 dr to its column's top bed particle
        keep &= ~(in_obstacles(g, x, z) & (z >= np.interp(x, g.bed_x, g.bed_z)))
        xo, zo = lattice(g, p.dr, *box)
        inside = in_obstacles(g, xo, zo) & (zo >= np.interp(xo, g.bed_x, g.bed_z)
                                            + 0.25 * p.dr)
        xo, zo = xo[inside], zo[inside]
        ko = classify_points(g, xo, zo)[1] <= L
        x, z = np.concatenate([x[keep], xo[ko]]), np.concatenate([z[keep], zo[ko]])
        keep = np.ones(x.size, dtype=np.bool_)
    if p.left == "periodic":
        keep &= (x >= g.x0) & (x < g.x1)
    return x[keep], z[keep]


@njit(cache=True)
def _in_obstacles(px, pz, poly, poly_start, out):
    for i in range(px.size):
        for k in range(poly_start.size - 1):
            if _in_poly(px[i], pz[i], poly, poly_start[k], poly_start[k + 1]):
                out[i] = True
                break


def in_obstacles(g: Geometry, px: np.ndarray, pz: np.ndarray) -> np.ndarray:
    """Whether each point lies inside an obstacle polygon."""
    out = np.zeros(px.size, dtype=np.bool_)
    _in_obstacles(np.ascontiguousarray(px), np.ascontiguousarray(pz), g.poly, g.poly_start,
                  out)
    return out


@njit(cache=True)
def _nearest(px, pz, seg, qx, qz):
    for i in range(px.size):
        best = np.inf
        for s in range(seg.shape[0]):
            ax, az, bx, bz = seg[s, 0], seg[s, 1], seg[s, 2], seg[s, 3]
            dx, dz = bx - ax, bz - az
            L2 = dx * dx + dz * dz
            t = 0.0 if L2 == 0.0 else ((px[i] - ax) * dx + (pz[i] - az) * dz) / L2
            t = min(max(t, 0.0), 1.0)
            cx, cz = ax + t * dx, az + t * dz
            d = (cx - px[i]) ** 2 + (cz - pz[i]) ** 2
            if d < best:
                best = d
                qx[i] = cx
                qz[i] = cz


def nearest_on_segments(px: np.ndarray, pz: np.ndarray, seg: np.ndarray):
    """Nearest point on any wall segment for each point."""
    qx = np.zeros(px.size)
    qz = np.zeros(px.size)
    _nearest(np.ascontiguousarray(px), np.ascontiguousarray(pz), seg, qx, qz)
    return qx, qz
