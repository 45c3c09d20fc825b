"""Stability guard: stops a run that went unstable, with a message a user can act on.

Checked after every step (escapes every ``every`` steps): a non-finite position, velocity
or density; a fluid density outside rho0 (1 +/- tol); fluid particles inside a wall by more
than dr/2 (in the bed, below the face of its dummy particles); dt below ``dt_min_ratio``
times the at-rest dt. The exception names the time, step, particle count, the measured
value and the likely cause.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .geometry import count_escaped, first_escaped

CAUSES = {
    "nan": "the time step is too large for the forces (check sph.cfl, sph.c0) or two "
           "particles collapsed onto each other",
    "density": "sph.c0 is too small for the flow speed (keep Mach = |v|/c0 below ~0.1) or "
               "fluid is being squeezed against a wall",
    "escape": "particles went through a wall: an impact too fast for sph.c0, or a wall "
              "thinner than the kernel support",
    "dt": "the time step collapsed: a particle accelerates without bound (pressure "
          "blow-up, overlapping particles or a too small sph.c0)",
}


class SPHInstabilityError(RuntimeError):
    """The SPH run became unstable; ``cause`` is a key of CAUSES."""

    def __init__(self, message: str, cause: str) -> None:
        super().__init__(message)
        self.cause = cause


@njit(cache=True, parallel=True, nogil=True)
def scan(n, kind, x, z, u, w, rho):
    bad = 0
    lo = np.inf
    hi = -np.inf
    for i in prange(n):
        if not (math.isfinite(x[i]) and math.isfinite(z[i]) and math.isfinite(u[i])
                and math.isfinite(w[i]) and math.isfinite(rho[i])):
            bad += 1
        if kind[i] == 0:
            lo = min(lo, rho[i])
            hi = max(hi, rho[i])
    return bad, lo, hi


class Guard:
    def __init__(self, p, geometry, dt_rest: float, every: int = 10) -> None:
        self.p = p
        self.g = geometry
        self.tol = p.density_tolerance
        # where the bed's dummy particles have their faces (geometry.bed_wall_top)
        self.columns = p.bed_columns
        self.dt_floor = p.dt_min_ratio * dt_rest
        self.every = every
        self.state = {"ok": True, "cause": None, "message": "", "rho_min_ratio": 1.0,
                      "rho_max_ratio": 1.0, "escaped": 0}

    def _fail(self, cause: str, detail: str, t: float, step: int, n: int) -> None:
        msg = (f"SPH stopped at t={t:.6g} s, step {step}, {n} particles: {detail}; likely "
               f"cause: {CAUSES[cause]}")
        self.state.update(ok=False, cause=cause, message=msg)
        raise SPHInstabilityError(msg, cause)

    def check(self, store, t: float, step: int, dt_next: float) -> None:
        n = store.n_owned
        bad, lo, hi = scan(n, store.kind, store["x"], store["z"], store["u"], store["w"],
                           store["rho"])
        rho0 = self.p.rho0
        if n and np.isfinite(lo):
            self.state["rho_min_ratio"] = lo / rho0
            self.state["rho_max_ratio"] = hi / rho0
        if bad:
            self._fail("nan", f"{bad} particles with non-finite position/velocity/density",
                       t, step, n)
        if np.isfinite(lo) and (lo < rho0 * (1 - self.tol) or hi > rho0 * (1 + self.tol)):
            self._fail("density", f"fluid density {lo / rho0:.4f}..{hi / rho0:.4f} rho0 "
                       f"outside 1 +/- {self.tol} (sph.density_tolerance)", t, step, n)
        if not (dt_next >= self.dt_floor):
            self._fail("dt", f"dt={dt_next:.3g} s below {self.dt_floor:.3g} s "
                       f"(sph.dt_min_ratio={self.p.dt_min_ratio} x at-rest dt)", t, step, n)
        if step % self.every == 0:
            self.check_escape(store, t, step)

    def check_escape(self, store, t: float, step: int) -> None:
        g = self.g
        args = (store.n_owned, store.kind, store["x"], store["z"], g.bed_x, g.bed_z, g.x0,
                g.x1, g.left_wall, g.right_wall, g.z1, g.poly, g.poly_start,
                0.5 * self.p.dr, g.z_ref, self.p.dr, self.columns)
        c = count_escaped(*args)
        self.state["escaped"] = int(c)
        if c:
            i = first_escaped(*args)
            x, z, u, w = (float(store[k][i]) for k in ("x", "z", "u", "w"))
            self._fail("escape", f"{c} fluid particles more than dr/2 inside a wall (the "
                       f"first: id {int(store.ids[i])} at x = {x:.6g} m, z = {z:.6g} m, "
                       f"moving u = {u:.3g}, w = {w:.3g} m/s)", t, step, store.n_owned)
