"""Kick-drift-kick leapfrog (velocity Verlet) with variable dt: one force evaluation a step.

For every integrated pair (f, rate) -- (u, au), (w, aw), (rho, drho) and any declared by
a unit -- of fluid particles (kind 0):

    f_half = f_n + dt/2 rate_n;   f* = f_half + dt/2 rate_n          (kick + prediction)
    x_{n+1} = x_n + dt u_half                                        (drift)
    rates at (x_{n+1}, f*)                                           (one evaluation)
    f_{n+1} = f_half + dt/2 rate_{n+1}                               (kick)

Symplectic for conservative forces (Verlet); the prediction f* only enters the
velocity/density-dependent terms. Buffer particles (kind 2) drift with the velocity the
open boundary imposes; walls (kind 1) stay. The next dt is the smallest of

    cfl h / (c0 + |v|max),   0.25 sqrt(h / |a|max),   f_v h^2 / (nu + nu_t,max)

(Monaghan 1992; Morris et al. 1997), the viscous limit only when viscosity is physical.
f_v is the scheme parameter ``visc_dt_factor``: 0.125, lowered by a model's ``derive``
where its operator needs it (USAW walls with laminar viscosity: 0.05, see
``components/sph/usaw/laminar.py``).
"""

from __future__ import annotations

import math

from numba import njit, prange


@njit(cache=True, parallel=True, nogil=True)
def kick_predict(n, kind, fs, fhs, rates, hdt):
    """Every integrated field at once (one parallel region): ``fs``, ``fhs``, ``rates`` are
    tuples of the fields, their half-step copies and their rates, in the same order."""
    m = len(fs)
    for i in prange(n):
        if kind[i] == 0:
            for q in range(m):
                r = rates[q][i]
                fh = fs[q][i] + hdt * r
                fhs[q][i] = fh
                fs[q][i] = fh + hdt * r


@njit(cache=True, parallel=True, nogil=True)
def kick_correct(n, kind, fs, fhs, rates, hdt):
    m = len(fs)
    for i in prange(n):
        if kind[i] == 0:
            for q in range(m):
                fs[q][i] = fhs[q][i] + hdt * rates[q][i]


@njit(cache=True, parallel=True, nogil=True)
def drift(n, kind, x, z, uh, wh, u, w, dt):
    for i in prange(n):
        k = kind[i]
        if k == 0:
            x[i] += dt * uh[i]
            z[i] += dt * wh[i]
        elif k == 2:
            x[i] += dt * u[i]
            z[i] += dt * w[i]


@njit(cache=True, parallel=True, nogil=True)
def max_speed_accel(n, kind, u, w, au, aw):
    v2 = 0.0
    a2 = 0.0
    for i in prange(n):
        if kind[i] != 1:
            v2 = max(v2, u[i] * u[i] + w[i] * w[i])
            a2 = max(a2, au[i] * au[i] + aw[i] * aw[i])
    return math.sqrt(v2), math.sqrt(a2)


@njit(cache=True, parallel=True, nogil=True)
def max_field(n, kind, a):
    m = 0.0
    for i in prange(n):
        if kind[i] != 1:
            m = max(m, a[i])
    return m


class KickDriftKick:
    def __init__(self, store, scheme, viscous: bool) -> None:
        self.store = store
        self.scheme = scheme
        self.viscous = viscous
        self.p = scheme.params
        self.dt_rest = self.p["cfl"] * self.p["h"] / self.p["c0"]
        self.limits = {"cfl": self.dt_rest, "force": math.inf, "viscous": math.inf}

    def _kicked(self) -> tuple[tuple, tuple, tuple]:
        """(fields, half-step copies, rates) of the integrated pairs, as the kicks take them."""
        s = self.store
        pairs = self.scheme.integrated
        return (tuple(s[f] for f, _ in pairs), tuple(s[f + "_h"] for f, _ in pairs),
                tuple(s[r] for _, r in pairs))

    def kicks_predict(self, dt: float) -> None:
        s = self.store
        kick_predict(s.n_owned, s.kind, *self._kicked(), 0.5 * dt)

    def drift(self, dt: float) -> None:
        s = self.store
        drift(s.n_owned, s.kind, s["x"], s["z"], s["u_h"], s["w_h"], s["u"], s["w"], dt)

    def kicks_correct(self, dt: float) -> None:
        s = self.store
        kick_correct(s.n_owned, s.kind, *self._kicked(), 0.5 * dt)

    def next_dt(self) -> float:
        s = self.store
        p = self.p
        h = p["h"]
        vmax, amax = max_speed_accel(s.n_owned, s.kind, s["u"], s["w"], s["au"], s["aw"])
        lim = self.limits
        lim["cfl"] = p["cfl"] * h / (p["c0"] + vmax)
        lim["force"] = 0.25 * math.sqrt(h / amax) if amax > 0 else math.inf
        nu = p["nu"] if self.viscous else 0.0
        if "nu_t" in s.f:
            nu += max_field(s.n_owned, s.kind, s["nu_t"])
        lim["viscous"] = p["visc_dt_factor"] * h * h / nu if nu > 0 else math.inf
        dt = min(lim.values())
        if not math.isfinite(dt) or dt != dt:
            return math.nan
        return dt
