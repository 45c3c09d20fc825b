"""A zone of finer particles nested in the coarse SPH solution (``[[sph.refine]]``).

The coarse solver runs over the whole domain as it would alone; the zone's solver has its
own particles, ``ratio`` times finer, over [x0, sph.x1] (the end with the structure), and a
driven buffer before x0 that takes the coarse solution there, as the SPH domain takes the
wave model's at the coupling interface. It is one-way: the zone does not act back on the
coarse particles, which have the same walls and structure at their own resolution (the
reflection that leaves the zone is the coarse one's). Time advances in exchange windows:

1. the coarse solver advances one window (its own variable sub-steps);
2. the coarse eta and u, w profile at the zone's buffer face are sampled (``drive``);
3. the zone's buffer gets the window's data, linear in time between the window's ends;
4. the zone sub-cycles through the window at its own, smaller steps.

The zone's buffer ledger holds its mass to the coarse particles' crossings of x0
(``drive.mass_past``, ``zone.zone_params``), so the zone's water follows the coarse water
beyond x0: ``diagnostics()["refine"]["mass_zone"]`` against ``["mass_coarse_smooth"]``.
Outputs (particles, gauges, probes) are the zone's over [x0, sph.x1] and the coarse ones
elsewhere; the coupling interface (the driven buffer at sph.x0, the returned state) is the
coarse solver's.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..checkpoint import solver_state
from ..diagnostics import Probe
from ..guard import SPHInstabilityError
from ..solver import Solver
from ..store import FLUID, WALL
from .drive import coarse_state, mass_past
from .zone import window_of, zone_params

# The zone's particle ids are its own plus this: unique over both solvers (a solver's ids
# count up from 0 and never approach it)
ZONE_ID_OFFSET = 1 << 48
# The zone's returned state (its u_alpha) is never read; the open boundary wants a level
Z_ALPHA_OVER_H = -0.5
# The zone's buffer rows carry u times whole rows of the zone's dr, and its ledger adds a
# particle only into a hole of the buffer: a thin, fast layer (a surge) carries more than
# a full buffer can, and the zone falls behind the coarse crossings (5-8 % in a dam-break
# surge at H/20). The water the zone lacks is then driven in by a uniform velocity added
# to the coarse profile, debt / (rho0 depth RELAX_WINDOWS window) (the debt decays over
# this many windows, ~30 ms at H/20 in the dam break), at most RELAX_SHARE of the flow's
# own speed |u| + sqrt(g depth) (unbounded, the debt a surge's front leaves while its layer
# is thinner than a row asks tens of m/s of the first rows)
RELAX_WINDOWS = 100
RELAX_SHARE = 0.1


class NestedProbe:
    """Point queries of a nested solver: the zone's solver at x >= x0, the coarse elsewhere."""

    def __init__(self, nested: NestedSolver) -> None:
        self.x0 = nested.x_zone
        self.coarse = Probe(nested.coarse)
        self.fine = Probe(nested.fine)

    def _split(self, px: np.ndarray, call) -> np.ndarray:
        px = np.atleast_1d(np.asarray(px, dtype=np.float64))
        out = np.empty(px.size)
        inside = px >= self.x0
        for sel, probe in ((inside, self.fine), (~inside, self.coarse)):
            if sel.any():
                out[sel] = call(probe, sel)
        return out

    def eta(self, xg) -> np.ndarray:
        xg = np.atleast_1d(np.asarray(xg, dtype=np.float64))
        return self._split(xg, lambda pr, sel: pr.eta(xg[sel]))

    def pressure(self, px, pz) -> np.ndarray:
        px, pz = np.asarray(px, dtype=np.float64), np.asarray(pz, dtype=np.float64)
        return self._split(px, lambda pr, sel: pr.pressure(px[sel], pz[sel]))

    def values(self, px, pz, field: str) -> np.ndarray:
        px, pz = np.asarray(px, dtype=np.float64), np.asarray(pz, dtype=np.float64)
        return self._split(px, lambda pr, sel: pr.values(px[sel], pz[sel], field))


class NestedSolver:
    """The coarse solver and one zone's solver, advanced together in exchange windows. The
    attributes the service reads of a solver (store, t, boundary, ...) are the coarse one's."""

    def __init__(self, p) -> None:
        """Build both solvers (the zone's from ``zone.zone_params``) and sample the coarse
        state at the zone's buffer face for the first window's start."""
        self.p = p
        self.coarse = Solver(p)
        self.fine = Solver(zone_params(p), may_start_dry=True)
        self.x_zone = float(p.refine[0][0])
        self.ratio = int(p.refine[0][1])
        self.window = window_of(p)
        b = self.fine.boundary
        self.face_x = float(b.boundary_x[0])
        self.face_z = b.drive.z
        b.drive.dry_ok = True              # the coarse water may leave the face dry
        b.drive.mass_rate = 0.0            # booked per window (``_drive_zone``)
        b.forgive = False                  # every crossed kg is owed to the zone
        self.last = self._sample()
        self.offset = self.zone_mass() - self.last[4]   # zone - coarse at the start

    # -- the coarse solver's face to the service -------------------------------------
    store = property(lambda self: self.coarse.store)
    boundary = property(lambda self: self.coarse.boundary)
    integ = property(lambda self: self.coarse.integ)
    geometry = property(lambda self: self.coarse.geometry)
    guard = property(lambda self: self.coarse.guard)
    t = property(lambda self: self.coarse.t)
    dt = property(lambda self: self.coarse.dt)
    step_count = property(lambda self: self.coarse.step_count)
    stats = property(lambda self: self.coarse.stats)
    mass0 = property(lambda self: self.coarse.mass0)
    created = property(lambda self: self.coarse.created)
    deleted = property(lambda self: self.coarse.deleted)

    def fluid_mass(self) -> float:
        return self.coarse.fluid_mass()

    def probe(self) -> NestedProbe:
        return NestedProbe(self)

    # -- time stepping -----------------------------------------------------------------
    def _sample(self) -> tuple[float, float, np.ndarray, np.ndarray, float]:
        """(t, eta, u, w, mass past x0) of the coarse state at the zone's buffer face now."""
        eta, u, w = coarse_state(self.coarse, self.face_x, self.face_z,
                                 self.fine.boundary.drive.z_bed)
        return self.coarse.t, eta, u, w, mass_past(self.coarse, self.x_zone)

    def _drive_zone(self) -> None:
        """Give the zone's buffer the window from the last sample to the coarse state now
        (with the velocity that pays the zone's debt, ``RELAX_WINDOWS``), and its ledger
        the coarse mass that crossed x0 in it."""
        t0, eta0, u0, w0, m0 = self.last
        now = self._sample()
        t1, eta1, u1, w1, m1 = now
        depth = eta1 - self.fine.boundary.drive.z_bed
        if depth >= self.fine.p.dr:
            debt = m1 + self.offset - self.zone_mass()
            du = debt / (self.p.rho0 * depth * RELAX_WINDOWS * (t1 - t0))
            most = RELAX_SHARE * (abs(float(u1[0])) + math.sqrt(self.p.g * depth))
            u1 += max(-most, min(most, du))
        b = self.fine.boundary
        b.impose(np.array([t0, t1]), np.array([eta0, eta1]), np.stack([u0, u1]),
                 np.stack([w0, w1]), Z_ALPHA_OVER_H)
        b.drive.mass_rate = (m1 - m0) / (t1 - t0)
        self.last = now

    def advance(self, t_end: float) -> dict:
        """Windows of ``window`` s, or of one coarse step each (the last one between 0.5 and
        1.5 of it, ending on t_end exactly): coarse window, its state sampled, the zone
        through it. A fixed window is not a whole number of the coarse solver's variable
        steps: each then ends in a split step, and a window of one step at rest doubles
        the coarse steps (the impact at H/20 with its zone: 5 495 against 2 946)."""
        if t_end < self.t - 1e-12:
            raise ValueError(f"advance: t_end={t_end} lies behind the model time {self.t}")
        t0 = time.perf_counter()
        steps, lo, hi = 0, math.inf, 0.0
        while self.t < t_end - 1e-12:
            w = self.window if self.window is not None else self.coarse.dt
            t1 = self.t + w
            if t1 > t_end - 0.5 * w:
                t1 = t_end
            r = self.coarse.advance(t1)
            steps += r["steps"]
            lo, hi = min(lo, r["dt_min"] if r["steps"] else lo), max(hi, r["dt_max"])
            self._drive_zone()
            try:
                self.fine.advance(self.coarse.t)
            except SPHInstabilityError as err:
                raise SPHInstabilityError(f"in the [[sph.refine]] zone (x >= {self.x_zone} m, "
                                          f"dr = {self.fine.p.dr:.4g} m): {err}",
                                          err.cause) from err
        return {"t": self.t, "steps": steps, "dt_min": lo if steps else 0.0, "dt_max": hi,
                "n_particles": self.coarse.store.n_owned, "wall_s": time.perf_counter() - t0}

    def start_at(self, t_start: float) -> None:
        """Both solvers start at t_start (checked by the coarse one first)."""
        self.coarse.start_at(t_start)
        self.fine.start_at(t_start)
        self.last = self._sample()

    # -- restart -----------------------------------------------------------------------
    def zone_state(self) -> dict:
        """The zone's part of a checkpoint: its solver's state (as the service writes the
        coarse one's) and the coarse state last sampled for it. Copies."""
        t, eta, u, w, m = self.last
        return {"zone": solver_state(self.fine),
                "last": {"t": t, "eta": eta, "u": u.copy(), "w": w.copy(), "mass": m}}

    def restore(self, state: dict) -> None:
        """The coarse solver's part of a checkpoint (the service restores the zone's with
        :meth:`restore_zone` after checking both)."""
        self.coarse.restore(state)

    def restore_zone(self, zone: dict) -> None:
        """Load :meth:`zone_state` (checked by the service)."""
        self.fine.restore(zone["zone"])
        self.fine.boundary.restore(zone["zone"]["open_boundary"])
        last = zone["last"]
        self.last = (float(last["t"]), float(last["eta"]), np.array(last["u"], dtype=float),
                     np.array(last["w"], dtype=float), float(last["mass"]))

    # -- outputs -----------------------------------------------------------------------
    def output_rows(self, wall: bool) -> list[tuple[Solver, np.ndarray, int]]:
        """(solver, owned rows, id offset) of the wall (or active) particles to output: the
        zone's at x >= x0, the coarse ones elsewhere."""
        parts = []
        for s, inside, off in ((self.coarse, False, 0), (self.fine, True, ZONE_ID_OFFSET)):
            st = s.store
            n = st.n_owned
            sel = ((st.kind[:n] == WALL) == wall) & ((st["x"][:n] >= self.x_zone) == inside)
            parts.append((s, np.nonzero(sel)[0], off))
        return parts

    def zone_mass(self) -> float:
        """The zone's fluid mass (kg/m)."""
        fs = self.fine.store
        n = fs.n_owned
        return float(np.sum(fs["m"][:n][fs.kind[:n] == FLUID]))

    def mass_beyond(self) -> tuple[float, float, float]:
        """(the zone's fluid mass, the coarse water's mass at x >= x0, the same counted with
        the smooth step the zone is held to (``drive.mass_past``)), kg/m."""
        cs = self.coarse.store
        n = cs.n_owned
        beyond = (cs.kind[:n] != WALL) & (cs["x"][:n] >= self.x_zone)
        return (self.zone_mass(), float(np.sum(cs["m"][:n][beyond])),
                mass_past(self.coarse, self.x_zone))

    def zone_diagnostics(self) -> dict:
        """The zone's clock, steps, counts, guard, buffer and the mass across resolutions."""
        f = self.fine
        fs = f.store
        n = fs.n_owned
        zone, coarse, smooth = self.mass_beyond()
        return {"x0": self.x_zone, "ratio": self.ratio, "dr": f.p.dr, "window": self.window,
                "t": f.t, "steps": f.step_count, "dt": f.dt, "dt_min": f.stats["dt_min"],
                "dt_max": f.stats["dt_max"], "n_fluid": int(np.count_nonzero(
                    fs.kind[:n] == FLUID)), "n_active": int(np.count_nonzero(
                        fs.kind[:n] != WALL)), "n_wall": int(np.count_nonzero(
                            fs.kind[:n] == WALL)),
                "mass_zone": zone, "mass_coarse": coarse, "mass_coarse_smooth": smooth,
                "mass_zone_error_rel": zone / smooth - 1.0 if smooth > 0 else math.nan,
                # the two lattices fill a sloping bed differently at the start (the run-up's
                # zone from x = -0.5 m holds 12 % more still water than the coarse particles
                # beyond x0): the water the zone took in minus the coarse water that crossed
                "mass_start_offset": self.offset,
                "mass_transfer_error": zone - smooth - self.offset,
                "guard": dict(f.guard.state), "created": f.created, "deleted": f.deleted,
                "open_boundary": f.boundary.diagnostics()}
