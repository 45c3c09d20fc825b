"""Wall friction of the dummy-particle walls (``sph.wall_friction``), for free-slip walls.

A free-slip dummy wall exerts no shear; a no-slip one shears the fluid through the mirrored
velocity, at the particle scale, which a run-up tongue one or two particles thick cannot
resolve (its boundary layer is millimetres thin): the first leaves the tongue only gravity
to brake it, the second, with artificial viscosity, brakes it several times too hard
(docs/results/sph.md, "Solitary-wave run-up"). This unit applies the wall's shear stress
of the wall law instead, the way wall functions of turbulence models and the bed friction
of shallow-water run-up models do:

    tau_w / rho = u*^2,   u* = friction_velocity(u_t, d)   (turbulence/wall_function.py:
                           the smooth or rough log law, the viscous sublayer below y+ 11)

with u_t the particle's speed along the wall relative to the wall, d its distance to the
wall (at least d_min = dr/4) and nu the molecular viscosity ``sph.nu``. The stress is
spread over the fluid next to the wall by each particle's wall fraction

    omega_i = sum_{j wall} (m_j / rho0) W_ij        (0.5 on the wall, 0 beyond 2h)

    a_i -= u*^2 (omega_i / L_w) t_i,   L_w = dr sum_k omega((k + 1/2) dr)

t_i the unit tangential velocity and L_w the sum of omega over a column of a lattice at
rest on a flat wall (``derive``), so a column of fluid of width dr receives the force
rho u*^2 dr: the wall law's stress on each dr of wall. A film thinner than the kernel
receives the part of it its particles carry (a lattice film one particle thick 0.80, two
0.99 at h/dr = 2). The wall and the normal come from the nearest wall point of the fluid's
wall neighbours: wall particle j's point on the wall is the midpoint of j and its mirror
image (``dummy_walls.setup``), its normal points from j to its image, and d is the
distance to the wall line through the nearest such point.

The force only opposes u_t, and its rate u*^2 omega / (L_w u_t) is ~1/s in the log region
and nu / (d L_w) in the sublayer, both far below 1/dt, so the explicit step cannot reverse
the flow. With sph.slip = 'no-slip' the mirrored velocity shears the fluid already:
``check`` rejects the pair.

``wall_friction`` arguments (``bundles.py``): ``pairs`` the pair arrays; ``a`` a
``FrictionArrays`` (kind x z u w m xm zm read, au aw added to); ``c`` a ``FrictionConsts``
(friction_on friction_norm friction_ks nu dr h rho0).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numba import njit, prange

from .bundles import FrictionArrays, FrictionConsts
from .kernel import pair_t, symbol_constants, w_of_r, w_of_t
from .turbulence.wall_function import B_ROUGH, B_SMOOTH, KAPPA, friction_velocity
from .units import Unit

D_MIN = 0.25  # dr: the smallest wall distance the wall law is evaluated at


@njit(cache=True, parallel=True, nogil=True)
def wall_friction(n, pairs, a, c):
    if c.friction_on == 0.0:
        return
    nbr_start = pairs.nbr_start
    nbr_j = pairs.nbr_j
    kind = a.kind
    x = a.x
    z = a.z
    u = a.u
    w = a.w
    m = a.m
    xm = a.xm
    zm = a.zm
    au = a.au
    aw = a.aw
    inv_h, cw, _ = symbol_constants(c.h)
    dmin = D_MIN * c.dr
    for i in prange(n):
        if kind[i] != 0:
            continue
        omega = 0.0
        best = np.inf
        jw = -1
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            if kind[j] != 1:
                continue
            dx = x[i] - x[j]
            dz = z[i] - z[j]
            omega += m[j] * w_of_t(pair_t(dx, dz, inv_h), cw)
            ex = x[i] - 0.5 * (x[j] + xm[j])
            ez = z[i] - 0.5 * (z[j] + zm[j])
            r2 = ex * ex + ez * ez
            if r2 < best:
                best = r2
                jw = j
        if jw < 0:
            continue
        nx = xm[jw] - x[jw]
        nz = zm[jw] - z[jw]
        ln = math.sqrt(nx * nx + nz * nz)
        if ln == 0.0:
            continue
        nx /= ln
        nz /= ln
        d = (x[i] - 0.5 * (x[jw] + xm[jw])) * nx + (z[i] - 0.5 * (z[jw] + zm[jw])) * nz
        d = max(d, dmin)
        vx = u[i] - u[jw]
        vz = w[i] - w[jw]
        vn = vx * nx + vz * nz
        tx = vx - vn * nx
        tz = vz - vn * nz
        ut = math.sqrt(tx * tx + tz * tz)
        if ut == 0.0:
            continue
        us = friction_velocity(ut, d, c.nu, KAPPA, B_SMOOTH, c.friction_ks, B_ROUGH)
        s = us * us * (omega / c.rho0) * c.friction_norm / ut
        au[i] -= s * tx
        aw[i] -= s * tz


def column_length(h: float, dr: float) -> float:
    """L_w (m): dr times the sum of the wall fraction omega over a column of fluid rows at
    (k + 1/2) dr above a flat wall of lattice particles at -(l + 1/2) dr."""
    reach = int(math.ceil(2.0 * h / dr)) + 1
    cols = np.arange(-reach, reach + 1) * dr
    total = 0.0
    for k in range(reach):
        zf = (k + 0.5) * dr
        for layer in range(reach):
            zw = -(layer + 0.5) * dr
            r = np.hypot(cols, zf - zw)
            total += dr * dr * sum(w_of_r(float(q), h) for q in r)
    return dr * total


def derive(params: Mapping[str, float]) -> dict[str, float]:
    on = float(params.get("friction", 0.0))
    norm = 1.0 / column_length(params["h"], params["dr"]) if on else 0.0
    return {"friction_on": on, "friction_norm": norm,
            "friction_ks": float(params.get("friction_ks", 0.0))}


def check(params: Mapping[str, float]) -> list[str]:
    if not params.get("friction_on", 0.0):
        return []
    e = []
    if params.get("slip") != "free-slip":
        e.append(f"sph.wall_friction = true with sph.slip = {params.get('slip')!r}: the "
                 "wall law's friction replaces the wall's own shear, so it needs sph.slip = "
                 "'free-slip'")
    if params["nu"] <= 0.0:
        e.append(f"sph.wall_friction = true with sph.nu = {params['nu']:g}: the wall law's "
                 "viscous sublayer needs sph.nu > 0 (m2/s; water 1e-6)")
    return e


FRICTION = Unit("wall_friction", wall_friction, phase="pair",
                reads=("kind", "x", "z", "u", "w", "m", "xm", "zm"), writes=("au", "aw"),
                params=("friction_on", "friction_norm", "friction_ks", "nu", "dr", "h",
                        "rho0"),
                bundles=(FrictionArrays, FrictionConsts), doc=__doc__, symbols=False)
