"""The coarse state at a zone's driven buffer: what the wave model gives the SPH domain at
the coupling interface, here from the coarse particles.

At the buffer's face x (one vertical of profile points z_p, from the bed to above sph.z1):
eta is the bed plus the coarse water's depth there, its volume per unit length
(``column_depth``), and u and w are the coarse Shepard averages at each z_p. The depth is
taken from the volume, not from the free surface the gauges read (the fluid fraction's 1/2
crossing), because a surge's tip one or two coarse particles thick never reaches a
fraction of 1/2: read as dry, its water would cross into the zone with no buffer row to
carry it (so read, the dam-break impact's arrival through a zone at H/20 comes 4.5 %
late). A
point with no fluid within the coarse support (above the water) takes the value of the
highest point below it that has some, and a dry column is at rest: the buffer only uses
the profile below eta, and the window data must be finite everywhere.

The mass the zone takes in is not the profile's flux (an interpolated u times an
interpolated depth, whose errors add up over a run) but the coarse particles' own
crossings: ``mass_past`` counts the coarse water beyond x, each particle within one coarse
dr of x by a smooth step, so its change over a window is what crossed x, and the zone's
buffer ledger books it (``Drive.mass_rate``).
"""

from __future__ import annotations

import numpy as np

from ..diagnostics import Probe
from ..store import WALL


def fill_upwards(v: np.ndarray) -> np.ndarray:
    """``v`` (from the bed up) with each NaN replaced by the nearest finite value below it,
    NaNs below the first finite value by that value, all NaN by zeros. In place; returns v."""
    ok = np.isfinite(v)
    if not ok.any():
        v[:] = 0.0
        return v
    idx = np.where(ok, np.arange(v.size), 0)
    np.maximum.accumulate(idx, out=idx)
    first = int(np.argmax(ok))
    idx[:first] = first
    v[:] = v[idx]
    return v


def column_depth(coarse, x: float) -> float:
    """The coarse water's depth at ``x`` (m): sum of V_j hat((x_j - x) / dr) over the fluid
    and buffer particles, V_j = m_j / rho_j, hat the unit triangle of half-width one coarse
    dr, whose shifts by dr sum to one: a still lattice column gives its depth exactly."""
    st = coarse.store
    n = st.n_owned
    dr = coarse.p.dr
    keep = (st.kind[:n] != WALL) & (np.abs(st["x"][:n] - x) < dr)
    hat = 1.0 - np.abs(st["x"][:n][keep] - x) / dr
    return float(np.sum(st["m"][:n][keep] / st["rho"][:n][keep] * hat)) / dr


def coarse_state(coarse, x: float, z: np.ndarray, z_bed: float
                 ) -> tuple[float, np.ndarray, np.ndarray]:
    """(eta, u(z), w(z)) of the solver ``coarse`` at abscissa ``x`` (bed z_bed there) and
    levels ``z``."""
    probe = Probe(coarse)
    eta = z_bed + column_depth(coarse, x)
    px = np.full(z.size, x)
    u = fill_upwards(probe.values(px, z, "u"))
    w = fill_upwards(probe.values(px, z, "w"))
    return eta, u, w


def mass_past(coarse, x: float) -> float:
    """The coarse water beyond ``x`` (kg/m): sum of m_j S((x_j - x) / dr) over the fluid and
    buffer particles, S the smooth step 0 below -1, 1 above +1, cubic between."""
    st = coarse.store
    n = st.n_owned
    keep = st.kind[:n] != WALL
    s = np.clip((st["x"][:n][keep] - x) / coarse.p.dr, -1.0, 1.0)
    step = 0.5 + 0.75 * s - 0.25 * s ** 3
    return float(np.dot(st["m"][:n][keep], step))
