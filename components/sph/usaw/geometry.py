"""USAW wall geometry: segments with inward normals and vertex particles.

The unified semi-analytical wall (USAW) model of Ferrand et al. (2013) replaces
wall particles by straight *segments* ``s`` (with unit normal ``n_s`` pointing
into the fluid) and *vertex particles* ``v`` at the segment ends. The vertex
particles carry the fluid-side share of the wall's volume,

    V_v = (theta_v / 2 pi) * dr * (L_1 + L_2) / 2,

where ``theta_v`` is the fluid angle at the vertex (pi on a flat wall, pi/2 in a
tank corner, 3 pi/2 on a convex step) and ``L_1, L_2`` are the lengths of the
two segments meeting there; on a flat wall discretised with segments of length
``dr`` this is ``dr^2 / 2``: the half cell between the wall and the first fluid
row at distance ``dr``.

Conventions (one for every builder): a polyline is walked so that the fluid is
on its *left*; the inward normal of a segment with direction ``t = (tx, tz)``
is ``n = (-tz, tx)``. A tank (bed profile plus side walls) is therefore walked
from the top of the left wall, down, along the bed left to right, and up the
right wall; a free obstacle polygon is walked clockwise. Builders orient their
input themselves, so callers pass points in any order.

Checks (:func:`check_polylines`) reject, with a ValueError naming the polyline
and edge, geometry that the USAW integrals cannot represent at resolution
``dr``: self-intersecting or crossing edges, edges shorter than ``dr / 2``,
non-adjacent edges closer than ``dr`` (a wall or a gap thinner than one
particle spacing) and fluid angles sharper than ``min_angle_deg``.

References: Ferrand M., Laurence D. R., Rogers B. D., Violeau D., Kassiotis C.
(2013) Int. J. Numer. Meth. Fluids 71:446-472, doi:10.1002/fld.3666.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

FArray = NDArray[np.float64]
IArray = NDArray[np.int64]


@dataclass(frozen=True)
class Polyline:
    """Wall polyline with the fluid on the left of the walking direction."""

    points: FArray  # (M, 2) x, z
    closed: bool = False
    name: str = "wall"


@dataclass(frozen=True)
class WallGeometry:
    """Structure of arrays for USAW segments (length S) and vertices (length V)."""

    dr: float
    # segments
    x0: FArray
    z0: FArray
    x1: FArray
    z1: FArray
    nx: FArray  # inward unit normal
    nz: FArray
    length: FArray
    v0: IArray  # vertex index of the start point
    v1: IArray  # vertex index of the end point
    # vertices
    vx: FArray
    vz: FArray
    v_angle: FArray  # fluid angle at the vertex (rad)
    v_volume: FArray  # fluid-side share of the wall volume (m^2 in 2-D)
    v_nx: FArray  # normalised mean of the adjacent segment normals
    v_nz: FArray

    @property
    def n_segments(self) -> int:
        return int(self.x0.size)

    @property
    def n_vertices(self) -> int:
        return int(self.vx.size)

    @property
    def mid_x(self) -> FArray:
        return 0.5 * (self.x0 + self.x1)

    @property
    def mid_z(self) -> FArray:
        return 0.5 * (self.z0 + self.z1)


# --------------------------------------------------------------------------- checks


def _seg_dist(p0: FArray, p1: FArray, q0: FArray, q1: FArray) -> float:
    """Minimum distance between segments p0p1 and q0q1 (0 if they intersect)."""
    if _seg_intersect(p0, p1, q0, q1):
        return 0.0
    return min(
        _pt_seg(p0, q0, q1), _pt_seg(p1, q0, q1), _pt_seg(q0, p0, p1), _pt_seg(q1, p0, p1)
    )


def _pt_seg(p: FArray, a: FArray, b: FArray) -> float:
    ab = b - a
    t = float(np.clip(np.dot(p - a, ab) / np.dot(ab, ab), 0.0, 1.0))
    return float(np.hypot(*(p - a - t * ab)))


def _cross(o: FArray, a: FArray, b: FArray) -> float:
    return float((a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]))


def _seg_intersect(p0: FArray, p1: FArray, q0: FArray, q1: FArray) -> bool:
    d1, d2 = _cross(q0, q1, p0), _cross(q0, q1, p1)
    d3, d4 = _cross(p0, p1, q0), _cross(p0, p1, q1)
    if ((d1 > 0) != (d2 > 0)) and ((d3 > 0) != (d4 > 0)) and d1 * d2 < 0 and d3 * d4 < 0:
        return True
    scale = max(np.ptp([p0[0], p1[0], q0[0], q1[0]]), np.ptp([p0[1], p1[1], q0[1], q1[1]]), 1.0)
    tol = 1e-12 * scale * scale
    for d, o, a, b in ((d1, q0, q1, p0), (d2, q0, q1, p1), (d3, p0, p1, q0), (d4, p0, p1, q1)):
        if abs(d) <= tol and _pt_seg(b, o, a) <= 1e-12 * scale:
            return True
    return False


def _edges(pl: Polyline) -> list[tuple[FArray, FArray]]:
    p = pl.points
    e = [(p[i], p[i + 1]) for i in range(len(p) - 1)]
    if pl.closed:
        e.append((p[-1], p[0]))
    return e


def _turn(t1: FArray, t2: FArray) -> float:
    """Signed turn angle from direction t1 to t2 (positive = left turn)."""
    return float(np.arctan2(t1[0] * t2[1] - t1[1] * t2[0], t1[0] * t2[0] + t1[1] * t2[1]))


def check_polylines(
    polylines: Sequence[Polyline], dr: float, min_angle_deg: float = 30.0
) -> None:
    """Raise ValueError if the wall geometry cannot be resolved at spacing ``dr``."""
    if not (dr > 0.0 and np.isfinite(dr)):
        raise ValueError(f"sph.dr={dr!r}: expected a positive finite particle spacing")
    all_edges: list[tuple[int, int, FArray, FArray]] = []
    for k, pl in enumerate(polylines):
        p = np.asarray(pl.points, dtype=float)
        if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 2 or not np.all(np.isfinite(p)):
            raise ValueError(f"wall '{pl.name}': expected >= 2 finite (x, z) points, got {p!r}")
        if pl.closed and p.shape[0] < 3:
            raise ValueError(f"wall '{pl.name}': a closed polygon needs >= 3 points")
        edges = _edges(pl)
        for i, (a, b) in enumerate(edges):
            L = float(np.hypot(*(b - a)))
            if L < 0.5 * dr:
                raise ValueError(
                    f"wall '{pl.name}' edge {i} from {tuple(a)} to {tuple(b)} has length "
                    f"{L:.4g} < dr/2 = {0.5 * dr:.4g}: geometry too fine for sph.dr={dr:g} "
                    "(too coarse a particle spacing for this wall)"
                )
            all_edges.append((k, i, a, b))
        n = len(edges)
        for i in range(n if pl.closed else n - 1):
            a0, a1 = edges[i]
            b0, b1 = edges[(i + 1) % n]
            theta = np.pi - _turn(a1 - a0, b1 - b0)
            if np.degrees(theta) < min_angle_deg:
                raise ValueError(
                    f"wall '{pl.name}': fluid angle {np.degrees(theta):.1f} deg at point "
                    f"{tuple(a1)} is sharper than {min_angle_deg:g} deg"
                )
    nl = {k: len(_edges(pl)) for k, pl in enumerate(polylines)}
    for ia in range(len(all_edges)):
        ka, ea, a0, a1 = all_edges[ia]
        for ib in range(ia + 1, len(all_edges)):
            kb, eb, b0, b1 = all_edges[ib]
            if ka == kb:
                n = nl[ka]
                adjacent = abs(ea - eb) == 1 or (polylines[ka].closed and abs(ea - eb) == n - 1)
                if adjacent:
                    continue
            d = _seg_dist(a0, a1, b0, b1)
            if d == 0.0:
                raise ValueError(
                    f"walls self-intersect: '{polylines[ka].name}' edge {ea} crosses "
                    f"'{polylines[kb].name}' edge {eb}"
                )
            if d < dr:
                raise ValueError(
                    f"walls too close for sph.dr={dr:g}: '{polylines[ka].name}' edge {ea} and "
                    f"'{polylines[kb].name}' edge {eb} are {d:.4g} apart (< dr): a wall or gap "
                    "thinner than one particle spacing"
                )


# --------------------------------------------------------------------------- building


def _signed_area(p: FArray) -> float:
    x, z = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x * np.roll(z, -1) - np.roll(x, -1) * z))


def obstacle_polyline(polygon: Sequence[Sequence[float]], name: str = "obstacle") -> Polyline:
    """Closed polyline of a solid obstacle, walked clockwise (fluid outside, on the left)."""
    p = np.asarray(polygon, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 3:
        raise ValueError(f"{name}.polygon: expected >= 3 (x, z) points, got {polygon!r}")
    if np.allclose(p[0], p[-1]):
        p = p[:-1]
    if _signed_area(p) > 0.0:
        p = p[::-1].copy()
    return Polyline(points=p, closed=True, name=name)


def tank_polyline(
    bed: Sequence[Sequence[float]],
    z_top: float,
    left_wall: bool = True,
    right_wall: bool = True,
    name: str = "tank",
) -> Polyline:
    """Open polyline: left wall down from ``z_top``, the bed left to right, right wall up."""
    b = np.asarray(bed, dtype=float)
    if b.ndim != 2 or b.shape[1] != 2 or b.shape[0] < 2:
        raise ValueError(f"bathymetry.points: expected >= 2 (x, z) points, got {bed!r}")
    if np.any(np.diff(b[:, 0]) <= 0.0):
        raise ValueError("bathymetry.points: x must increase strictly")
    if left_wall and z_top <= b[0, 1]:
        raise ValueError(f"sph.z1={z_top:g}: must lie above the bed at the left wall")
    if right_wall and z_top <= b[-1, 1]:
        raise ValueError(f"sph.z1={z_top:g}: must lie above the bed at the right wall")
    pts = []
    if left_wall:
        pts.append([b[0, 0], z_top])
    pts.extend(b.tolist())
    if right_wall:
        pts.append([b[-1, 0], z_top])
    return Polyline(points=np.asarray(pts, dtype=float), closed=False, name=name)


def rest_obstacle_on_bed(
    bed: Polyline, obstacle: Polyline, tol: float = 1e-9
) -> Polyline | None:
    """Splice an obstacle whose bottom edges lie on ``bed`` into the bed polyline.

    Returns the new bed polyline, or None if the obstacle does not rest on it (then it
    stays a free obstacle). The obstacle must touch the bed along one contiguous chain.
    """
    p = obstacle.points  # clockwise, fluid on the left
    bed_edges = _edges(bed)
    contact = _edges_on_bed(p, bed_edges, tol)
    if not any(contact):
        return None
    if all(contact):
        raise ValueError(f"{obstacle.name}: polygon lies entirely on the bed (zero area?)")
    chain = _free_chain(p, contact, obstacle.name)
    # locate both ends on the bed by arc length along the bed
    s_a, s_b = _arc_length(chain[0], bed_edges), _arc_length(chain[-1], bed_edges)
    if s_a >= s_b:
        raise ValueError(f"{obstacle.name}: resting obstacle has inconsistent orientation")
    return Polyline(points=_splice(bed.points, chain, s_a, s_b, tol), closed=False,
                    name=bed.name)


def _edges_on_bed(p: FArray, bed_edges: list[tuple[FArray, FArray]], tol: float) -> list[bool]:
    """For each edge p[i] -> p[i + 1] of a closed polygon: both ends and its midpoint lie
    within ``tol`` of the bed."""
    n = len(p)

    def on_bed(q: FArray) -> bool:
        return min(_pt_seg(q, a, b) for a, b in bed_edges) <= tol

    return [on_bed(p[i]) and on_bed(p[(i + 1) % n]) and on_bed(0.5 * (p[i] + p[(i + 1) % n]))
            for i in range(n)]


def _free_chain(p: FArray, contact: list[bool], name: str) -> FArray:
    """The polygon's points off the bed, from where it leaves the bed to where it returns;
    the contact edges must form one contiguous chain."""
    n = len(p)
    starts = [i for i in range(n) if contact[i - 1] and not contact[i]]
    if len(starts) != 1:
        raise ValueError(f"{name}: touches the bed along more than one chain")
    i0 = starts[0]  # first free edge; free chain runs from p[i0] until contact resumes
    chain = [p[i0]]
    i = i0
    while not contact[i % n]:
        chain.append(p[(i + 1) % n])
        i += 1
    return np.asarray(chain)


def _arc_length(q: FArray, bed_edges: list[tuple[FArray, FArray]]) -> float:
    """Arc length along the bed of the bed point nearest to q."""
    s = 0.0
    best, sbest = np.inf, 0.0
    for a, b in bed_edges:
        L = float(np.hypot(*(b - a)))
        t = float(np.clip(np.dot(q - a, b - a) / (L * L), 0.0, 1.0))
        d = float(np.hypot(*(q - a - t * (b - a))))
        if d < best:
            best, sbest = d, s + t * L
        s += L
    return sbest


def _splice(bp: FArray, chain: FArray, s_a: float, s_b: float, tol: float) -> FArray:
    """The bed's points before arc length s_a, the chain, then the bed's points after s_b."""
    arc = [0.0]
    for j in range(1, len(bp)):
        arc.append(arc[-1] + float(np.hypot(*(bp[j] - bp[j - 1]))))
    pts: list[FArray] = [bp[j] for j in range(len(bp)) if arc[j] < s_a - tol]
    pts.extend(chain)
    pts.extend(bp[j] for j in range(len(bp)) if arc[j] > s_b + tol)
    return np.asarray(pts, dtype=float)


def build_geometry(
    polylines: Sequence[Polyline], dr: float, min_angle_deg: float = 30.0
) -> WallGeometry:
    """Check the polylines and discretise each edge into segments of length ~dr; then the
    segments' lengths and normals and the vertices' angles, volumes and normals."""
    check_polylines(polylines, dr, min_angle_deg)
    vx, vz, (x0, z0, x1, z1), v0, v1 = _discretise(polylines, dr)
    length = np.hypot(x1 - x0, z1 - z0)
    tx, tz = (x1 - x0) / length, (z1 - z0) / length
    nx, nz = -tz, tx
    angle, volume, v_nx, v_nz = _vertex_properties(vx.size, v0, v1, tx, tz, length, dr)
    return WallGeometry(
        dr=float(dr), x0=x0, z0=z0, x1=x1, z1=z1, nx=nx, nz=nz, length=length, v0=v0, v1=v1,
        vx=vx, vz=vz, v_angle=angle, v_volume=volume, v_nx=v_nx, v_nz=v_nz,
    )


def _discretise(polylines: Sequence[Polyline], dr: float
                ) -> tuple[FArray, FArray, tuple[FArray, ...], IArray, IArray]:
    """Vertices (x, z) every ~dr along the polylines' edges, the segments' end points
    (x0, z0, x1, z1) and the vertex numbers v0, v1 at each segment's start and end."""
    xs0, zs0, xs1, zs1, vv0, vv1 = [], [], [], [], [], []
    vx: list[float] = []
    vz: list[float] = []
    for pl in polylines:
        p = np.asarray(pl.points, dtype=float)
        base = len(vx)
        pts = [p[0]]
        for a, b in _edges(pl):
            m = max(1, int(round(float(np.hypot(*(b - a))) / dr)))
            t = np.arange(1, m + 1) / m
            pts.extend(a + t[:, None] * (b - a))
        if pl.closed:
            pts = pts[:-1]  # last point repeats the first
        nv = len(pts)
        for q in pts:
            vx.append(float(q[0]))
            vz.append(float(q[1]))
        nseg = nv if pl.closed else nv - 1
        for i in range(nseg):
            j = (i + 1) % nv
            xs0.append(pts[i][0])
            zs0.append(pts[i][1])
            xs1.append(pts[j][0])
            zs1.append(pts[j][1])
            vv0.append(base + i)
            vv1.append(base + j)
    ends = tuple(np.asarray(a, dtype=float) for a in (xs0, zs0, xs1, zs1))
    return (np.asarray(vx), np.asarray(vz), ends, np.asarray(vv0, dtype=np.int64),
            np.asarray(vv1, dtype=np.int64))


def _vertex_properties(nvert: int, v0: IArray, v1: IArray, tx: FArray, tz: FArray,
                       length: FArray, dr: float) -> tuple[FArray, FArray, FArray, FArray]:
    """Each vertex's fluid-side angle (pi at an open end), its wall volume (angle / 2 pi
    times dr times half of each adjoining segment) and its unit normal (the mean of the
    adjoining segments' normals)."""
    seg_in = np.full(nvert, -1, dtype=np.int64)  # segment ending at the vertex
    seg_out = np.full(nvert, -1, dtype=np.int64)  # segment starting at the vertex
    seg_in[v1] = np.arange(v1.size)
    seg_out[v0] = np.arange(v0.size)
    angle = np.full(nvert, np.pi)
    both = (seg_in >= 0) & (seg_out >= 0)
    si, so = seg_in[both], seg_out[both]
    turn = np.arctan2(tx[si] * tz[so] - tz[si] * tx[so], tx[si] * tx[so] + tz[si] * tz[so])
    angle[both] = np.pi - turn
    lsum = np.zeros(nvert)
    np.add.at(lsum, v1, 0.5 * length)
    np.add.at(lsum, v0, 0.5 * length)
    volume = angle / (2.0 * np.pi) * dr * lsum
    nx, nz = -tz, tx
    vnx = np.zeros(nvert)
    vnz = np.zeros(nvert)
    np.add.at(vnx, v1, nx)
    np.add.at(vnx, v0, nx)
    np.add.at(vnz, v1, nz)
    np.add.at(vnz, v0, nz)
    nn = np.hypot(vnx, vnz)
    nn[nn == 0.0] = 1.0
    return angle, volume, vnx / nn, vnz / nn


def geometry_from_scene(scene: dict, dr: float | None = None) -> WallGeometry:
    """USAW walls of an SPH scene: bed and side walls from ``[bathymetry]``/``[sph]``,
    obstacles from ``[[obstacles]]`` (those resting on the bed are spliced into it)."""
    sph = scene.get("sph", {}) or {}
    dr = float(sph.get("dr", 0.01) if dr is None else dr)
    bath = scene.get("bathymetry", {}) or {}
    if "points" not in bath:
        raise ValueError("bathymetry.points: required to build the SPH walls")
    b = np.asarray(bath["points"], dtype=float)
    x0 = float(sph.get("x0", b[0, 0]))
    x1 = float(sph.get("x1", b[-1, 0]))
    if not x1 > x0:
        raise ValueError(f"sph.x1={x1:g} must exceed sph.x0={x0:g}")
    xs = np.concatenate([[x0], b[(b[:, 0] > x0) & (b[:, 0] < x1), 0], [x1]])
    bed = np.column_stack([xs, np.interp(xs, b[:, 0], b[:, 1])])
    z_top = float(sph.get("z1", 0.3))
    tank = tank_polyline(
        bed, z_top, left_wall=sph.get("left", "wall") == "wall",
        right_wall=sph.get("right", "wall") == "wall",
    )
    free: list[Polyline] = []
    for k, ob in enumerate(scene.get("obstacles", []) or []):
        if "polygon" not in ob:
            raise ValueError(f"obstacles[{k}].polygon: required")
        poly = obstacle_polyline(ob["polygon"], name=f"obstacles[{k}]")
        spliced = rest_obstacle_on_bed(tank, poly, tol=1e-9 * max(1.0, abs(x1 - x0)))
        if spliced is None:
            free.append(poly)
        else:
            tank = spliced
    return build_geometry([tank, *free], dr)
