"""The USAW wall model as a scheme plug-in (``sph.walls = "usaw"``): ``MODEL``.

``setup(store, geometry, params)`` (called once by ``Scheme.setup_models`` after the
particles exist):

1. builds the USAW segments from the core geometry (bed + side walls + obstacles; an
   obstacle resting on the bed is spliced into it) or takes a ready ``WallGeometry``;
2. removes the dummy wall particles the core solver created (kind 1) and adds one vertex
   particle (kind 1, mass 0, see operators.py) per segment end;
3. bins the segments into their cell list, allocates the (particle, segment) pair arrays
   for the store capacity, and sets the exact initial gamma of every fluid particle.

Global arrays it registers (``Scheme.arrays``): ``usaw_grid usaw_cstart usaw_csegs``
(segment cell list), ``usaw_sx0 usaw_sz0 usaw_sx1 usaw_sz1 usaw_snx usaw_snz usaw_slen``
(segments), ``usaw_pair_seg usaw_pair_gw usaw_pair_dist usaw_pair_count`` (pairs, shape
(capacity, K)), ``usaw_seg_p usaw_seg_rho`` (segment end values, shape (S, 2)),
``usaw_stats`` ([0]: particles whose pair list overflowed K, cumulative).

Parameters (``derive``): ``usaw_max_segments`` (K, default 32), ``usaw_dmin`` (smallest
wall distance in wall fluxes, in dr, default 0.25), ``usaw_cwall`` (continuity wall-term
weight, 1 = Ferrand's consistent form, 2 = energy-balanced, the default: with 1 the walls
inject energy and a hydrostatic column keeps a +-6 % acoustic oscillation, see
docs/results/sph_usaw.md),
``usaw_laminar_wall`` (1: laminar no-slip wall shear; the k-epsilon model sets 0 and
applies its wall function); ``cfl`` capped at ``wall_cfl(usaw_cwall)``.

Time step. A particle next to a wall with few fluid neighbours (the tip of a sheet
running along the bed) is held by the wall terms alone: displaced by dz toward the wall
its density rises by c G dz (c = ``usaw_cwall``, G = |grad gamma_a| / gamma_a) and the
pressure wall term pushes it back with 2 c0^2 G^2 c dz, a spring of frequency
omega = sqrt(2 c) c0 G. The kick-drift-kick step integrates (u, rho) like a second-order
Runge-Kutta pair, whose oscillation amplitude grows by ~(omega dt)^4 / 8 a step, and the
wall mode has no pair damping (artificial viscosity and delta-SPH act between fluid
particles only). G is largest on the wall, G0 = 2 |grad gamma|(0) = 1.485 / h for the
Wendland C2 kernel on a flat wall, so omega dt <= sqrt(2 c) 1.485 cfl. The dam break at
the defaults (c = 2, h = 2 dr) leaves the density band during the surge at cfl 0.25
(omega dt = 0.74) at L/20 and L/40, and runs clean at cfl 0.2, 0.15 and 0.1 with the same
front (docs/results/sph_usaw.md section 6e): ``wall_cfl`` keeps omega dt <= 0.6.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from components.sph.bundles import SegGrid, Segments
from components.sph.options import USAW, plugin_defaults
from components.sph.units import Model
from components.sph.usaw.gamma import gamma_exact
from components.sph.usaw.geometry import (
    Polyline,
    WallGeometry,
    build_geometry,
    obstacle_polyline,
    rest_obstacle_on_bed,
    tank_polyline,
)
from components.sph.usaw.operators import USAW_NOSLIP, USAW_PAIRS, USAW_RENORM, USAW_VERTEX
from components.sph.usaw.segment_cells import build_segment_grid

WALL = 1
DEFAULTS = plugin_defaults(USAW)  # usaw_max_segments, usaw_dmin, usaw_cwall
WALL_HG0 = 1.485  # h G0 = 2 h |grad gamma| on a flat wall (Wendland C2: 7/(4 pi) 8/3 1/2)
WALL_THETA = 0.6  # largest omega dt of the wall mode (module docstring)


def wall_cfl(cwall: float) -> float:
    """The largest cfl (dt = cfl h / (c0 + |v|)) keeping the wall mode's omega dt <= 0.6."""
    return WALL_THETA / (math.sqrt(2.0 * cwall) * WALL_HG0)


def polylines_from_core(g) -> list[Polyline]:
    """USAW polylines from ``components.sph.geometry.Geometry``."""
    bed = np.column_stack([g.bed_x, g.bed_z])
    tank = tank_polyline(bed, g.z1, left_wall=bool(g.left_wall), right_wall=bool(g.right_wall))
    free = []
    starts = np.asarray(g.poly_start)
    for k in range(starts.size - 1):
        poly = obstacle_polyline(g.poly[starts[k]:starts[k + 1]], name=f"obstacles[{k}]")
        tol = 1e-9 * max(1.0, float(np.ptp(g.bed_x)))
        spliced = rest_obstacle_on_bed(tank, poly, tol=tol)
        if spliced is None:
            free.append(poly)
        else:
            tank = spliced
    return [tank, *free]


def wall_geometry(geometry, dr: float) -> WallGeometry:
    if isinstance(geometry, WallGeometry):
        return geometry
    if isinstance(geometry, list | tuple):
        return build_geometry(list(geometry), dr)
    return build_geometry(polylines_from_core(geometry), dr)


def derive(params: Mapping[str, float]) -> dict[str, float]:
    out = {k: float(params.get(k, v)) for k, v in DEFAULTS.items()}
    out["usaw_laminar_wall"] = float(params.get("noslip", 1.0))
    if "cfl" in params:
        out["cfl"] = min(float(params["cfl"]), wall_cfl(out["usaw_cwall"]))
    return out


def check(params: Mapping[str, float]) -> list[str]:
    e = []
    hr = params["h"] / params["dr"]
    if not 1.0 <= hr <= 2.0:
        e.append(f"sph.h_over_dr={hr:g}: USAW segments of length dr need 1 <= h/dr <= 2 "
                 "(pair lists hold at most usaw_max_segments segments)")
    return e


def setup(store, geometry, params: Mapping[str, float]) -> dict[str, np.ndarray]:
    dr = float(params["dr"])
    h = float(params["h"])
    geom = wall_geometry(geometry, dr)
    n = store.n
    walls = store.kind[:n] == WALL
    if walls.any():
        store.remove(walls)
    nseg = geom.n_segments
    vin = np.full(geom.n_vertices, -1.0)
    vout = np.full(geom.n_vertices, -1.0)
    vin[geom.v1] = np.arange(nseg)
    vout[geom.v0] = np.arange(nseg)
    rho0 = float(params["rho0"])
    store.add(WALL, x=geom.vx, z=geom.vz, m=0.0, rho=rho0, p=0.0,
              usaw_vseg_in=vin, usaw_vseg_out=vout)
    grid = build_segment_grid(geom, h)
    cap = store.capacity
    K = int(params.get("usaw_max_segments", DEFAULTS["usaw_max_segments"]))
    arrays = {
        "usaw_grid": grid.as_array(), "usaw_cstart": grid.start, "usaw_csegs": grid.segs,
        "usaw_sx0": geom.x0, "usaw_sz0": geom.z0, "usaw_sx1": geom.x1, "usaw_sz1": geom.z1,
        "usaw_snx": geom.nx, "usaw_snz": geom.nz, "usaw_slen": geom.length,
        "usaw_sv0": geom.v0, "usaw_sv1": geom.v1, "usaw_vangle": geom.v_angle,
        "usaw_pair_seg": np.zeros((cap, K), dtype=np.int64),
        "usaw_pair_gw": np.zeros((cap, K)),
        "usaw_pair_dist": np.zeros((cap, K)),
        "usaw_pair_count": np.zeros(cap, dtype=np.int64),
        "usaw_seg_p": np.zeros((nseg, 2)),
        "usaw_seg_rho": np.full((nseg, 2), rho0),
        "usaw_stats": np.zeros(4),
    }
    gamma = store.add_field("gamma", 1.0)
    gamma_exact(store.n, store.kind, store["x"], store["z"],
                SegGrid(arrays["usaw_grid"], grid.start, grid.segs),
                Segments(geom.x0, geom.z0, geom.x1, geom.z1, geom.nx, geom.nz, geom.length),
                geom.v0, geom.v1, geom.v_angle, gamma, h)
    if "gamma_h" in store.f:
        store["gamma_h"][:] = gamma
    store.usaw_geometry = geom  # for outputs (walls.vtu) and diagnostics
    return arrays


MODEL = Model(
    "usaw",
    units={"walls": (USAW_PAIRS, USAW_VERTEX), "forces": (USAW_RENORM, USAW_NOSLIP)},
    setup=setup, derive=derive, check=check,
)
