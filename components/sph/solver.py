"""The SPH solver: particles, neighbour search, scheme, integrator and guard wired together.

``Solver(params)`` builds the geometry and the initial particles (hydrostatic density
below each fluid box top, mass rho dr^2; dummy wall particles of mass rho0 dr^2), evaluates
the rates once, and ``advance(t_end)`` sub-cycles with the variable dt (the last sub-step
is shortened to land on t_end exactly).
"""

from __future__ import annotations

import math
import time

import numpy as np

from .eos import XI, inverse_tait
from .geometry import build_geometry, fluid_particles, wall_particles
from .guard import Guard
from .integrator import KickDriftKick
from .neighbours import NeighbourSearch
from .params import SPHParams
from .periodic import PeriodicHalo
from .scheme import Scheme
from .store import FLUID, WALL, ParticleStore


def hydrostatic_density(z: np.ndarray, z_top: np.ndarray, p: SPHParams) -> np.ndarray:
    """Invert Tait for p = rho0 g (z_top - z): a column started at uniform density rebounds
    for seconds."""
    pres = p.rho0 * p.g * np.maximum(z_top - z, 0.0)
    return inverse_tait(pres, p.rho0, p.B, XI)


class Solver:
    def __init__(self, p: SPHParams, may_start_dry: bool = False) -> None:
        """``may_start_dry``: a domain filled only through its open boundary (a refinement
        zone the water has not reached) may start without fluid particles."""
        self.p = p
        self.geometry = build_geometry(p)
        xf, zf, top = fluid_particles(self.geometry, p)
        if xf.size == 0 and not may_start_dry:
            raise ValueError("sph.fluid: no fluid particles (no [[sph.fluid]] box inside the "
                             "fluid region)")
        self.layers = math.ceil(2.0 * p.h_over_dr)
        xw, zw = wall_particles(self.geometry, p, self.layers)
        n = xf.size + xw.size
        self.store = ParticleStore(capacity=int(n * 1.25) + 64)
        rho = hydrostatic_density(zf, top, p)
        self.store.add(FLUID, x=xf, z=zf, rho=rho, m=rho * p.dr ** 2,
                       p=p.rho0 * p.g * np.maximum(top - zf, 0.0))
        self.store.add(WALL, x=xw, z=zw, rho=np.full(xw.size, p.rho0),
                       m=np.full(xw.size, p.rho0 * p.dr ** 2))
        self._distribute()
        self.search = NeighbourSearch(p.h, capacity=self.store.capacity)
        self.halo = self._make_halo()
        self.scheme = Scheme(p, self.store, self.search, self.halo)
        self.scheme.setup_models(self.geometry)
        self.integ = KickDriftKick(self.store, self.scheme, p.viscosity != "artificial")
        self.guard = Guard(p, self.geometry, self.integ.dt_rest)
        self.t = 0.0
        self.step_count = 0
        self.stats = {"dt_min": math.inf, "dt_max": 0.0}
        self.created = 0  # particles created / deleted (open boundary bookkeeping)
        self.deleted = 0
        self.mass0 = 0.0
        self._neighbours()
        self.scheme.evaluate()
        self.dt = self.integ.next_dt()
        self.mass0 = self.fluid_mass()
        from .open_boundary import attach  # lazy: the package imports this module
        self.boundary = attach(self)  # open inlet/outlet buffers, damping; None if not used

    # -- hooks of the MPI solver (components/sph/mpi/solver.py) -------------------------
    def _distribute(self) -> None:
        """Keep this process's share of the particles just built (all of them here)."""
        if self.p.ranks != 1:
            raise ValueError(f"sph.ranks = {self.p.ranks}: this solver runs on one process; "
                             "the MPI service (components.sph.mpi.service:MPISPHService "
                             "under mpiexec, as `wavecouple run` starts it) runs on several")

    def owns_x(self, x: float) -> bool:
        """Whether the particles at x are this process's (an MPI rank owns one slab)."""
        return True

    def _make_halo(self):
        """The ghost rows appended after the owned ones (periodic ends), or None."""
        return PeriodicHalo(self.p.x0, self.p.x1, self.p.h) if self.p.left == "periodic" \
            else None

    def _next_dt(self) -> None:
        """Set the next step's dt, then let the stability guard check the step."""
        self.dt = self.integ.next_dt()
        self.guard.check(self.store, self.t, self.step_count, self.dt)

    # -- one step ----------------------------------------------------------------------
    def _neighbours(self) -> None:
        s = self.store
        if self.halo is not None:
            s.n = s.n_owned
            s.n_halo = 0
            self.halo.rebuild(s)  # wraps positions; ghosts appended
        if self.step_count % self.p.sort_every == 0:
            n_owned = s.n_owned
            s.n, s.n_halo = n_owned, 0
            self.search.sort(n_owned, s["x"], s["z"])
            s.permute(self.search.order)
            for cb in self.scheme.on_permute:
                cb(self.search.order[:n_owned])
            if self.halo is not None:
                self.halo.rebuild(s)
        self.search.build(s.n, s["x"], s["z"])

    def step(self, dt: float) -> None:
        integ = self.integ
        if self.boundary is not None:
            self.boundary.before_step(self.t, dt)
        integ.kicks_predict(dt)
        integ.drift(dt)
        if self.boundary is not None:
            self.boundary.after_drift()
        self.t += dt
        self.step_count += 1
        self._neighbours()
        self.scheme.evaluate()
        integ.kicks_correct(dt)
        self.stats["dt_min"] = min(self.stats["dt_min"], dt)
        self.stats["dt_max"] = max(self.stats["dt_max"], dt)
        self._next_dt()
        if self.boundary is not None:
            self.boundary.after_step(self.t, dt)

    def start_at(self, t_start: float) -> None:
        """Begin at t_start instead of 0 with the particles as set up: the domain has been
        at rest, driven by still water, until then. Only before the first step."""
        if not math.isfinite(t_start) or t_start < self.t:
            raise ValueError(f"start_at: t_start = {t_start!r}: expected a finite time >= the "
                             f"model time {self.t}")
        if self.step_count > 0:
            raise ValueError(f"start_at: the model has already taken {self.step_count} steps "
                             f"(t = {self.t}); it can only start later before its first step")
        self.t = float(t_start)

    def advance(self, t_end: float) -> dict:
        if t_end < self.t - 1e-12:
            raise ValueError(f"advance: t_end={t_end} lies behind the model time {self.t}")
        t0 = time.perf_counter()
        steps = 0
        dt_lo, dt_hi = math.inf, 0.0
        while self.t < t_end - 1e-12:
            if self.step_count >= self.p.max_steps:
                raise RuntimeError(f"sph.max_steps={self.p.max_steps} reached at t={self.t}")
            dt = self.dt
            remaining = t_end - self.t
            if dt >= remaining - 1e-12:   # t_end = t + dt lands within rounding of t + dt
                dt = remaining
            elif dt > 0.5 * remaining:  # split the last two sub-steps evenly
                dt = 0.5 * remaining
            self.step(dt)
            if self.t > t_end - 1e-12:
                self.t = t_end
            steps += 1
            dt_lo, dt_hi = min(dt_lo, dt), max(dt_hi, dt)
        return {"t": self.t, "steps": steps, "dt_min": dt_lo if steps else 0.0,
                "dt_max": dt_hi, "n_particles": self.store.n_owned,
                "wall_s": time.perf_counter() - t0}

    def restore(self, state: dict) -> None:
        """Load a checkpoint (see service.checkpoint); the next step continues bit-identically.

        Rates (au, aw, drho, ...) come from the checkpoint, not from a re-evaluation, and the
        row order is the saved one; only the cell lists are rebuilt (for point queries).
        """
        self.store.load(state["store"])
        self.t = float(state["t"])
        self.step_count = int(state["step"])
        self.dt = float(state["dt"])
        self.mass0 = float(state["mass0"])
        self.created = int(state["created"])
        self.deleted = int(state["deleted"])
        self.stats = {k: float(v) for k, v in state["stats"].items()}
        if self.halo is not None:
            self.halo.rebuild(self.store)
        self.search.build(self.store.n, self.store["x"], self.store["z"])

    # -- small queries -----------------------------------------------------------------
    def fluid_mass(self) -> float:
        s = self.store
        n = s.n_owned
        k = s.kind[:n]
        return float(np.sum(s["m"][:n][k != WALL]))
