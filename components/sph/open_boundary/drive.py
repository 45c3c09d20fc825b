"""Driving data of the open boundary for one exchange window (Algorithm 2, steps 7-10).

The coupler gives, for a window, times ``t[0] < ... < t[-1]``, the surface elevation
``eta[k]`` at the buffer and the velocity profiles ``u[k, p]``, ``w[k, p]`` at the points
``z_p`` of one vertical (``DomainInfo.boundary_z``, equally spaced from the bed up). In
between the data are piecewise linear in time (step 10), and between the points linear in
z. :meth:`Drive.impose` validates everything before it changes anything, so a rejected
window leaves the previous one in place. :meth:`Drive.at` fills preallocated arrays with
``eta(t)``, ``u(z_p, t)``, ``w(z_p, t)`` (no allocation per step).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

TIME_TOL = 1.0e-9  # s: slack when comparing window ends with the model time


@njit(cache=True)
def time_interp(t, ts, eta, u, w, out_uw):
    """eta(t) and the profiles at time t (piecewise linear); out_uw[0] = u, out_uw[1] = w."""
    m = ts.size
    k = 0
    while k < m - 2 and t > ts[k + 1]:
        k += 1
    if m == 1:
        a = 0.0
    else:
        a = (t - ts[k]) / (ts[k + 1] - ts[k])
    k1 = min(k + 1, m - 1)
    for p in range(u.shape[1]):
        out_uw[0, p] = (1.0 - a) * u[k, p] + a * u[k1, p]
        out_uw[1, p] = (1.0 - a) * w[k, p] + a * w[k1, p]
    return (1.0 - a) * eta[k] + a * eta[k1]


class Drive:
    """Validated window data for the driven buffer at the vertical ``z_points``."""

    def __init__(self, z_points: np.ndarray, z_bed: float) -> None:
        self.z = np.ascontiguousarray(z_points, dtype=np.float64)
        self.z_bed = float(z_bed)
        self.t = np.zeros(0)
        self.eta = np.zeros(0)
        self.u = np.zeros((0, self.z.size))
        self.w = np.zeros((0, self.z.size))
        self.now = np.zeros((2, self.z.size))  # u, w at the current time
        self.z_alpha_over_h = math.nan  # the level of the returned u_alpha / depth
        self.windows = 0
        # eta may stand on the bed (a dry buffer): a nested zone's face
        # (components/sph/refine); the wave model's data must be wet
        self.dry_ok = False
        # kg/m/s into the fluid the ledger books instead of the profile's flux (None: the
        # profile's); a nested zone is held to the coarse particles' own crossings
        self.mass_rate: float | None = None

    @property
    def has_data(self) -> bool:
        return self.t.size > 0

    def validate(self, t, eta, u, w, t_model: float) -> tuple[np.ndarray, ...]:
        """Checked float64 copies of the window data; ValueError naming the field."""
        npt = self.z.size
        arrs = []
        for name, v, nd in (("t", t, 1), ("eta", eta, 1), ("u", u, 2), ("w", w, 2)):
            try:
                a = np.array(v, dtype=np.float64)
            except (TypeError, ValueError) as e:
                raise ValueError(f"BoundaryData.{name}: not a numeric array ({e})") from e
            if a.ndim != nd:
                raise ValueError(f"BoundaryData.{name}: expected {nd} dimension(s), got shape "
                                 f"{a.shape}")
            if not np.all(np.isfinite(a)):
                raise ValueError(f"BoundaryData.{name}: contains NaN or infinity")
            arrs.append(a)
        ta, ea, ua, wa = arrs
        m = ta.size
        if m < 2:
            raise ValueError(f"BoundaryData.t: needs at least 2 times spanning the window, "
                             f"got {m}")
        if np.any(np.diff(ta) <= 0):
            raise ValueError("BoundaryData.t: times must increase strictly")
        if ea.shape != (m,):
            raise ValueError(f"BoundaryData.eta: expected shape ({m},) (one per time), got "
                             f"{ea.shape}")
        for name, a in (("u", ua), ("w", wa)):
            if a.shape != (m, npt):
                raise ValueError(f"BoundaryData.{name}: expected shape (len(t), n_points) = "
                                 f"({m}, {npt}), got {a.shape}")
        if ta[-1] <= t_model + TIME_TOL:
            raise ValueError(f"BoundaryData.t: the window [{ta[0]}, {ta[-1]}] ends at or "
                             f"before the model time {t_model} (windows must not go back)")
        if ta[0] > t_model + TIME_TOL:
            raise ValueError(f"BoundaryData.t: the window starts at {ta[0]}, after the model "
                             f"time {t_model}; it must cover the model time (no gap)")
        if self.has_data and ta[0] < self.t[0] - TIME_TOL:
            raise ValueError(f"BoundaryData.t: the window starts at {ta[0]}, before the "
                             f"previous window's start {self.t[0]} (time going backwards)")
        depth = ea - self.z_bed
        if np.any(depth < 0) or (not self.dry_ok and np.any(depth <= 0)):
            k = int(np.argmin(depth))
            raise ValueError(f"BoundaryData.eta: eta={ea[k]} at t={ta[k]} is at or below the "
                             f"bed z={self.z_bed} at the buffer")
        if np.any(ea >= self.z[-1]):
            raise ValueError(f"BoundaryData.eta: max eta={ea.max()} reaches the top profile "
                             f"point z={self.z[-1]} (raise sph.z1)")
        return ta, ea, np.ascontiguousarray(ua), np.ascontiguousarray(wa)

    def impose(self, t, eta, u, w, z_alpha_over_h, t_model: float) -> None:
        ta, ea, ua, wa = self.validate(t, eta, u, w, t_model)
        try:
            ratio = float(z_alpha_over_h)
        except (TypeError, ValueError):
            ratio = math.nan
        if not -1.0 < ratio <= 0.0:
            raise ValueError(f"BoundaryData.z_alpha_over_h: expected a number in (-1, 0] "
                             f"(z_alpha / h, between the bed and the still water level), got "
                             f"{z_alpha_over_h!r}")
        self.t, self.eta, self.u, self.w = ta, ea, ua, wa
        self.z_alpha_over_h = ratio
        self.windows += 1

    def covers(self, t0: float, t1: float) -> None:
        if not self.has_data:
            raise ValueError("open boundary: no driving data; call impose_boundary "
                             "(BoundaryData) before advance")
        if t0 < self.t[0] - TIME_TOL or t1 > self.t[-1] + TIME_TOL:
            raise ValueError(f"open boundary: the step [{t0:.9g}, {t1:.9g}] s is outside the "
                             f"driving window [{self.t[0]:.9g}, {self.t[-1]:.9g}] s; advance "
                             "no further than the last BoundaryData.t")

    def at(self, t: float) -> float:
        """eta(t); fills ``self.now`` with u, w at the profile points."""
        return float(time_interp(t, self.t, self.eta, self.u, self.w, self.now))


def profile_points(z_bed: float, z_top: float, dr: float) -> np.ndarray:
    """Equally spaced points (spacing <= dr/2) from the bed to ``z_top``."""
    k = max(int(math.ceil((z_top - z_bed) / (0.5 * dr))), 2)
    return np.linspace(z_bed, z_top, k + 1)
