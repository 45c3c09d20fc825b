"""Diagnostics: SPH interpolation at points, free-surface elevation, mass and energy.

Interpolation at a point r uses the current cell lists (built at the current positions by
the last step): the Shepard ratio  f(r) = sum_j V_j f_j W(r - r_j) / sum_j V_j W(r - r_j)
(V_j = m_j / rho_j), and the fluid fraction c(r) = sum_j V_j W(r - r_j) over fluid and
buffer particles (c = 1 inside the water, 1/2 on the free surface); both sums come from
``point_sums.point_moments``.

* free surface at abscissa x: the highest z where c crosses 1/2 on a column of samples
  (spacing dr/4) from the bed up; elevation eta = z_surface (still water at z = 0); a dry
  column gives the bed level, an x outside [x0, x1] gives NaN;
* velocity at depth and pressure probes: Shepard ratios; pressure includes the wall
  particles, whose pressure the wall model extrapolated from the fluid, so a probe on a wall
  reads the wall pressure;
* mass and energy of the fluid: kinetic 1/2 m v^2, potential m g z, elastic (Tait)
  m (B/rho0) [ (rho/rho0)^(xi-1) / (xi-1) + rho0/rho - xi/(xi-1) ]  (zero at rho0).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .bundles import CellGrid, PointFields
from .eos import XI
from .free_surface import highest_crossing
from .point_sums import point_moments


@njit(cache=True, parallel=True, nogil=True)
def interpolate_points(px, pz, cg, pf, f, include_walls, h, out_f, out_c):
    """Shepard ratio of ``f`` (out_f, NaN without neighbours) and the kernel sum out_c over
    fluid and buffer particles, plus the walls when ``include_walls``; ``cg`` a
    ``bundles.CellGrid``, ``pf`` a ``bundles.PointFields``."""
    for q in prange(px.size):
        sw, _, _, _, _, _, sf, _, _, _, _, _, _ = point_moments(
            px[q], pz[q], cg, pf, f, f, f, 0, 2, include_walls, 0, h)
        out_c[q] = sw
        out_f[q] = sf / sw if sw > 0.0 else np.nan


class Probe:
    """Point queries on a solver's current state."""

    def __init__(self, solver) -> None:
        self.s = solver

    def _interp(self, px, pz, field: str, walls: bool):
        s = self.s
        st = s.store
        px = np.ascontiguousarray(px, dtype=np.float64)
        pz = np.ascontiguousarray(pz, dtype=np.float64)
        of = np.empty(px.size)
        oc = np.empty(px.size)
        se = s.search
        interpolate_points(px, pz, CellGrid(se.grid_params, se.cell_start, se.order),
                           PointFields(st.kind, st["x"], st["z"], st["m"], st["rho"]),
                           st[field], 1 if walls else 0, s.p.h, of, oc)
        return of, oc

    def values(self, px, pz, field: str, walls: bool = False) -> np.ndarray:
        return self._interp(px, pz, field, walls)[0]

    def pressure(self, px, pz) -> np.ndarray:
        return self._interp(px, pz, "p", True)[0]

    def fraction(self, px, pz) -> np.ndarray:
        return self._interp(px, pz, "rho", False)[1]

    def eta(self, xg) -> np.ndarray:
        s = self.s
        g = s.geometry
        xg = np.atleast_1d(np.asarray(xg, dtype=np.float64))
        out = np.full(xg.size, np.nan)
        st = s.store
        n = st.n_owned
        zf = st["z"][:n][st.kind[:n] != 1]
        if zf.size == 0:
            return out
        ztop = zf.max() + 2 * s.p.h
        dz = 0.25 * s.p.dr
        for k, xv in enumerate(xg):
            if not (g.x0 <= xv <= g.x1):
                continue
            zb = float(np.interp(xv, g.bed_x, g.bed_z))
            zs = np.arange(zb, ztop + dz, dz)
            c = self.fraction(np.full(zs.size, xv), zs)
            out[k] = highest_crossing(zs, c, dz, zb)
        return out


def energy(solver) -> dict[str, float]:
    st = solver.store
    p = solver.p
    n = st.n_owned
    fl = st.kind[:n] != 1
    m = st["m"][:n][fl]
    u = st["u"][:n][fl]
    w = st["w"][:n][fl]
    z = st["z"][:n][fl]
    rho = st["rho"][:n][fl]
    xi = XI
    r = rho / p.rho0
    e_el = m * (p.B / p.rho0) * (r ** (xi - 1) / (xi - 1) + 1 / r - xi / (xi - 1))
    ek = float(0.5 * np.sum(m * (u * u + w * w)))
    ep = float(np.sum(m * p.g * z))
    ee = float(np.sum(e_el))
    return {"mass": float(np.sum(m)), "kinetic": ek, "potential": ep, "elastic": ee,
            "total": ek + ep + ee}
