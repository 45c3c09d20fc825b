"""The open boundary of an SPH solver: driven inlet/outlet buffer, passive outlet, damping.

Seed section IV.C, eqs. (9)-(11), Algorithm 2 steps 7-13. The solver calls
:meth:`OpenBoundary.before_step` at the start of every step (state at t, neighbour lists
valid for the current positions) and :meth:`OpenBoundary.after_step` at its end:

before_step(t, dt)
    1. buffer density/pressure: hydrostatic of the imposed eta(t), or the fluid pressure
       mirrored across the interface (``sph.buffer_density``); a passive outlet also
       mirrors the velocity;
    2. flags per particle: buffer -> fluid where a buffer particle crossed x_in, fluid ->
       buffer where a fluid particle entered, delete beyond X_min (outer edge), above the
       imposed surface, or closer than ``buffer_min_spacing`` dr to another particle;
    3. new buffer particles (eq. 11): first the translations T(r) = r - D e_x (eq. 9) of
       the particles that left the buffer, then the regular lattice F_B-hat below eta(t),
       each only where the buffer has a hole (eq. 10: no particle within
       ``buffer_hole`` dr, the discrete form of alpha(r) < eps);
    4. one compaction (deletions) and one append (creations) in the store;
    5. driven buffer velocity u(z), w(z) at t + dt/2, linear in time within the window and
       in z between the profile points (step 10; the drift then moves them by dt u).
after_step(t, dt)
    damping zone (velocity relaxation) and the window sums of the returned state: eta
    from 2 x the mean particle height above the bed in the column next to the buffer,
    eta_surface from the SPH fluid fraction, u at z_alpha by SPH (Shepard) interpolation.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..bundles import CellGrid, PointFields
from ..store import BUFFER
from . import kernels as K
from .bundles import (
    Bed,
    BufferFields,
    Candidates,
    Column,
    Created,
    HoleRadii,
    Occupancy,
    Sites,
    zone_geom,
)
from .config import DENSITY_MODES, check_config
from .drive import Drive, profile_points
from .zone import Zone

# The ledger acts when the buffer owes this many particles (either way): above 1/2, so
# that one action (which moves the balance by one) cannot trigger the opposite one.
LEDGER_ACT = 0.7
# sph.buffer_motion -> factor on the imposed w the driven buffer carries: "rows" shows it
# to the fluid but keeps the particles on their rows (after_drift), "horizontal" carries
# the w it moves with (0), "follow" moves with it (docs/results/sph_open_boundary.md, Airy)
W_SHOWN = {"rows": 1.0, "horizontal": 0.0, "follow": 1.0}


class OpenBoundary:
    """Buffer zones attached to a solver (left driven, right passive) and a damping zone."""

    def __init__(self, solver) -> None:
        """Check the options, build the zones (each MPI rank keeps those of its slab) and
        the damping zone, allocate the per-step arrays, fill the buffers to their levels."""
        p = solver.p
        cfg = p  # the open-boundary options: SPHParams carries them
        errors = check_config(cfg, p.h_over_dr, p.dr, p.x0, p.x1, p.left, p.right)
        if errors:
            raise ValueError("; ".join(errors))
        self.cfg = cfg
        self.solver = solver
        self.p = p
        self.store = solver.store
        self.search = solver.search
        self.bed_x = np.ascontiguousarray(solver.geometry.bed_x)
        self.bed_z = np.ascontiguousarray(solver.geometry.bed_z)
        prm = solver.scheme.params
        self.rho0, self.B, self.xi = prm["rho0"], prm["B"], prm["xi"]
        self.g = -prm["gz"]
        self.h = p.h
        self.dr = p.dr
        self.z_top = p.z1
        self.drive: Drive | None = None
        # the ledger drops a debt beyond one column's mass (``_control``); a nested zone,
        # held to the coarse particles' crossings, keeps it until the level lets it pay
        self.forgive = True
        self.driven = self._make_inlet(solver.geometry.z_ref) if p.left == "open" else None
        zones = [z for z in (self.driven, self._make_outlet(solver.geometry.z_ref)) if z]
        for z in zones:
            z.level_ref = z.level
            z.u_mean = math.nan
        # an MPI rank keeps the zones of its slab (the inlet on the first, the outlet on
        # the last); the driving data and the damping zone are every rank's
        self.zone_names = [z.name for z in zones]
        self.zones: list[Zone] = [z for z in zones if solver.owns_x(z.x_in)]
        if self.driven not in self.zones:
            self.driven = None
        self.damping = self._make_damping()
        self._allocate()
        self.acc_t0 = solver.t
        self._fill_initial()

    def _make_inlet(self, z_ref: float) -> Zone:
        """The driven buffer on [x0 - D, x0] and the profile points of its driving data."""
        p, cfg = self.p, self.cfg
        level = self._initial_level(p.x0, +1)
        z = Zone("inlet", p.x0, +1, cfg.buffer_layers, p.dr, self.bed_x, self.bed_z, z_ref,
                 p.z1, False, DENSITY_MODES[cfg.buffer_density], level)
        # The driving state is asked at the buffer's inner face x0 by default: the buffer
        # moves as one piston, so the volume flux into the fluid is its velocity times the
        # column at x0, which must be the continuum's flux *there*. Sampled at the centre
        # (x0 - D/2), a short closed tank filled through the buffer rises 6 % too high
        # (u(x0 - 3 dr) / u(x0) = 1.06 in that standing wave) and a progressive wave enters
        # 3 dr early. In two-way coupling the wave model ends at x0 and its end node
        # carries SPH's own feedback: sampling it there closes a loop with no lag, which is
        # unstable; such scenes ask at the centre (sph.buffer_drive_at = "centre").
        xb = p.x0 if cfg.buffer_drive_at == "face" else p.x0 - 0.5 * z.D
        self.drive = Drive(profile_points(z.bed(xb), p.z1 + p.dr, p.dr), z.bed(xb))
        self.boundary_x = np.full(self.drive.z.size, xb)
        return z

    def _make_outlet(self, z_ref: float) -> Zone | None:
        """The outlet buffer on [x1, x1 + D_out] (passive, or driven by the inlet's data)."""
        p, cfg = self.p, self.cfg
        if p.right != "outlet":
            return None
        level = cfg.outlet_level
        if level is None:
            level = self._initial_level(p.x1, -1)
        driven = cfg.outlet_mode == "driven"
        z = Zone("outlet", p.x1, -1, cfg.outlet_layers, p.dr, self.bed_x, self.bed_z, z_ref,
                 p.z1, not driven, DENSITY_MODES[cfg.outlet_density], level)
        if driven and abs(z.bed(p.x1) - self.drive.z_bed) > 1e-9:
            raise ValueError("sph.outlet_mode='driven': the bed must be at the same level "
                             "at both ends (one profile drives both)")
        return z

    def _make_damping(self) -> tuple[float, float, float] | None:
        """(start x, length, sigma) of the velocity relaxation before x1, or None."""
        p, cfg = self.p, self.cfg
        if cfg.damping_length <= 0:
            return None
        zb = float(K.bed_at(p.x1, self.bed_x, self.bed_z))
        depth = max(-zb, p.dr)
        sigma = cfg.damping_sigma
        if sigma is None:
            sigma = 3.0 * math.sqrt(self.g / depth) if self.g > 0 else 3.0
        return (p.x1 - cfg.damping_length, cfg.damping_length, sigma)

    def _allocate(self) -> None:
        cap = self.store.capacity
        self.flags = np.zeros(cap, dtype=np.int8)
        self.mask = np.zeros(cap, dtype=np.bool_)
        self.rows = np.zeros(cap, dtype=np.int64)   # driven buffer rows held on their z
        self.rows_z = np.zeros(cap)
        self.n_rows = 0
        self.q_step = 0.0  # imposed mass flux through x0 in this step (kg/m)
        self.out_x = np.zeros(1024)
        self.out_z = np.zeros(1024)
        self.timing = {"before_s": 0.0, "drift_s": 0.0, "after_s": 0.0, "steps": 0}
        # returned state: sums over the window of dt * (eta, eta_surface, u_alpha), dt
        self.acc = np.zeros(4)
        self.last_state = None

    # -- set-up ----------------------------------------------------------------------
    def _initial_level(self, x_in: float, sgn: int) -> float:
        s = self.store
        n = s.n_owned
        x, z, k = s["x"][:n], s["z"][:n], s.kind[:n]
        near = (k == 0) & (sgn * (x - x_in) >= 0) & (sgn * (x - x_in) < 2 * self.dr)
        if not np.any(near):
            return float(K.bed_at(x_in, self.bed_x, self.bed_z))
        return float(z[near].max() + 0.5 * self.dr)

    def _fill_initial(self) -> None:
        s = self.store
        s.n, s.n_halo = s.n_owned, 0    # appended after the owned rows, not after ghosts
        for zone in self.zones:
            keep = zone.site_z < zone.level
            xs, zs = zone.site_x[keep], zone.site_z[keep]
            if xs.size:
                sl = s.add(BUFFER, x=xs, z=zs)
                K.init_new(sl.start, sl.stop, s["z"], s["rho"], s["p"], s["m"], zone.level,
                           self.rho0, self.B, self.xi, self.g, self.dr)
        self._resize()
        sv = self.solver
        sv._neighbours()
        sv.scheme.evaluate()
        sv.dt = sv.integ.next_dt()
        sv.mass0 = sv.fluid_mass()

    def _resize(self) -> None:
        cap = self.store.capacity
        if self.flags.size < cap:
            self.flags = np.zeros(cap, dtype=np.int8)
            self.mask = np.zeros(cap, dtype=np.bool_)
            self.rows = np.zeros(cap, dtype=np.int64)
            self.rows_z = np.zeros(cap)

    # -- driving data (ParticleModel.impose_boundary) --------------------------------
    def impose(self, t, eta, u, w, z_alpha_over_h) -> None:
        """Validate and install the next window's data (z_alpha_over_h: the level of the
        returned u_alpha as a fraction of the depth); starts a new averaging window."""
        if self.drive is None:
            raise ValueError("impose_boundary: the scene has no open boundary "
                             "(sph.left = 'open')")
        self.drive.impose(t, eta, u, w, z_alpha_over_h, self.solver.t)
        self.begin_window()

    def begin_window(self) -> None:
        self.acc[:] = 0.0
        self.acc_t0 = self.solver.t
        for z in self.zones:
            z.window[:] = 0.0

    # -- hooks -----------------------------------------------------------------------
    def before_step(self, t: float, dt: float) -> None:
        """Steps 1-5 of the module doc for the step t -> t + dt (state at t, neighbour
        lists of the current positions)."""
        t0 = time.perf_counter()
        n = self.store.n_owned
        self._resize()
        self._set_levels(t, dt, n)
        cg, occ = self._hole_bundles()
        self._buffer_state(n, cg)                               # 1.
        self._classify(n)                                       # 2.
        made, n_out = self._refill(n, cg, occ)                  # 3.
        self._apply(n, made, n_out)                             # 4.
        self._drive_buffer(t, dt)                               # 5.
        self.timing["before_s"] += time.perf_counter() - t0

    def _driven_zones(self) -> list[Zone]:
        return [z for z in self.zones if not z.passive]

    def _set_levels(self, t: float, dt: float, n: int) -> None:
        """Driven zones take eta(t) (and the ledger this step's imposed flux); an absorbing
        outlet's level follows its column's velocity."""
        if self.drive is not None:
            self.drive.covers(t, t + dt)
            lv = self.drive.at(t)
            for zone in self._driven_zones():
                zone.level = lv
            if self.cfg.buffer_flux_control == "ledger":
                d = self.drive
                d.at(t + 0.5 * dt)  # the velocity the buffer drifts with
                self.q_step = dt * (d.mass_rate if d.mass_rate is not None else K.profile_flux(
                    d.z, d.now[0], d.z_bed, lv, lv, self.rho0, self.B, self.xi, self.g))
        for zone in self.zones:
            if zone.passive and self.cfg.outlet_absorb_time > 0:
                self._absorb(zone, n, dt)

    def _hole_bundles(self) -> tuple[CellGrid, Occupancy]:
        s, sr = self.store, self.search
        return (CellGrid(sr.grid_params, sr.cell_start, sr.order),
                Occupancy(s.kind, s["x"], s["z"], self.flags))

    def _buffer_state(self, n: int, cg: CellGrid) -> None:
        s = self.store
        f = BufferFields(s.kind, s["x"], s["z"], s["m"], s["rho"], s["p"], s["u"], s["w"])
        col = Column(self.rho0, self.B, self.xi, self.g)
        for zone in self.zones:
            K.buffer_state(n, f, cg, zone_geom(zone), col, zone.density_mode, zone.passive,
                           self.h)

    def _classify(self, n: int) -> None:
        s, sr = self.store, self.search
        K.clear_flags(n, self.flags)
        dmin2 = (self.cfg.buffer_min_spacing * self.dr) ** 2
        for zone in self.zones:
            K.classify(n, s.kind, s.ids, s["x"], s["z"], sr.nbr_start, sr.nbr_j, self.flags,
                       zone.x_in, zone.sgn, zone.D, zone.level, dmin2)

    def _refill(self, n: int, cg: CellGrid, occ: Occupancy) -> tuple[list, int]:
        """The positions of the new buffer particles of every zone (eq. 11, and the
        ledger's), in ``out_x/out_z``: returns [(zone, first, end, translated, lattice)]
        and their count."""
        s = self.store
        radii = HoleRadii(0.45 * self.dr, (self.cfg.translation_hole * self.dr) ** 2,
                          (self.cfg.buffer_hole * self.dr) ** 2)
        bed = Bed(self.bed_x, self.bed_z)
        made = []
        n_out = 0
        for zone in self.zones:
            zone.stats[:] = 0.0
            zone.ensure_candidates(zone.site_x.size + 64)
            nc = K.collect(n, s.kind, s["x"], s["z"], s["m"], self.flags, zone.x_in, zone.sgn,
                           zone.D, zone.stats, zone.cand_x, zone.cand_z)
            if n_out + nc + zone.site_x.size > self.out_x.size:
                self._grow_out(n_out + nc + zone.site_x.size)
            n0 = n_out
            n_out, a_t, a_l = K.fill_holes(Candidates(zone.cand_x, zone.cand_z, nc),
                                           Sites(zone.site_x, zone.site_z), cg, occ,
                                           zone_geom(zone), bed, radii,
                                           Created(self.out_x, self.out_z), n0)
            if self.cfg.buffer_flux_control == "ledger" and not zone.passive:
                n_out, a_c = self._control(zone, n, n0, n_out, cg, occ)
                a_l += a_c
            made.append((zone, n0, n_out, a_t, a_l))
        return made, n_out

    def _apply(self, n: int, made: list, n_out: int) -> None:
        """One compaction (the flagged deletions) and one append (the new rows, initialised
        hydrostatic of their zone's level); the counters."""
        s = self.store
        # ghost rows (an MPI run's halo) go before rows are deleted or appended; the
        # solver's neighbour pass after the drift brings them back
        s.n, s.n_halo = n, 0
        ndel = K.apply_kinds(n, self.flags, s.kind, self.mask)
        if ndel:
            s.remove(self.mask)
            self.solver.deleted += ndel
        self.solver.created += n_out
        base = s.n
        if n_out:
            s.add(BUFFER, x=self.out_x[:n_out], z=self.out_z[:n_out])
            self._resize()
        for zone, a, b, a_t, a_l in made:
            mt = ml = 0.0
            if b > a:
                K.init_new(base + a, base + b, s["z"], s["rho"], s["p"], s["m"], zone.level,
                           self.rho0, self.B, self.xi, self.g, self.dr)
                mm = s["m"]
                mt = float(mm[base + a: base + a + a_t].sum())
                ml = float(mm[base + a + a_t: base + b].sum())
            zone.add_step(a_t, a_l, mt, ml)

    def _drive_buffer(self, t: float, dt: float) -> None:
        """The driven buffers' velocity at t + dt/2 and, buffer_motion = "rows", the rows
        they are held on."""
        s = self.store
        driven = self._driven_zones()
        if self.drive is not None:
            self.drive.at(t + 0.5 * dt)
            zp = self.drive.z
            for zone in driven:
                K.impose_velocity(s.n_owned, s.kind, s["x"], s["z"], s["u"], s["w"],
                                  zone.x_in, zone.sgn, zone.D, zp[0], zp[1] - zp[0],
                                  self.drive.now, W_SHOWN[self.cfg.buffer_motion])
        self.n_rows = 0
        if self.cfg.buffer_motion == "rows":
            for zone in driven:
                self.n_rows = K.mark_rows(s.n_owned, s.kind, s["x"], s["z"], zone.x_in,
                                          zone.sgn, zone.D, self.rows, self.rows_z,
                                          self.n_rows)

    def after_drift(self) -> None:
        """``buffer_motion = "rows"``: the driven buffer moved with u only. Its particles
        carry the imposed w (the fluid next to them sees it) but stay on their rows, so the
        buffer keeps the lattice's number density while eta moves: a column that followed
        w would stretch with the surface and release fewer particles than its volume (a
        tank filled through it got 13 % too little in its second inflow)."""
        if self.n_rows:
            t0 = time.perf_counter()
            K.restore_rows(self.n_rows, self.rows, self.rows_z, self.store["z"])
            self.timing["drift_s"] += time.perf_counter() - t0

    def _control(self, zone: Zone, n: int, n0: int, n_out: int, cg: CellGrid,
                 occ: Occupancy) -> tuple[int, int]:
        """Mass-flux control of a driven buffer (``sph.buffer_flux_control = "ledger"``).

        The ledger is the mass the imposed profile carried into the fluid through x_in
        (sgn dt int rho u dz, bed to eta) minus the mass that crossed. With the face term
        of :func:`kernels.ledger_terms` it is smooth in time, and with the buffer's
        shortfall against a full lattice (smoothed counts) it is what the buffer owes the
        fluid: ``LEDGER_ACT`` particles or more and the widest lattice hole (wider than
        ``translation_hole`` dr) gets a particle; as many the other way and the most crowded
        buffer particle goes (counted with the spacing deletions). At most one action a
        step: the correction is one particle, and it shows in the next step's balance.
        Returns (n_out, particles created)."""
        s = self.store
        st = zone.stats
        # crossings of the last drift against the flux imposed for it; this step's flux
        # is booked after the decision (its drift is still to come)
        zone.ledger -= st[K.S_MF] - st[K.S_MB]
        m0 = self.rho0 * self.dr ** 2
        face, cnt = K.ledger_terms(n, s.kind, s["x"], s["m"], self.flags, zone.x_in, zone.sgn,
                                   zone.D, self.dr, self.out_x, n0, n_out, m0)
        target = K.site_target(zone.site_x, zone.site_z, zone.x_in, zone.sgn, zone.D, self.dr,
                               zone.level)
        bed = zone.bed(zone.x_in)
        _, rho_mid = K.hydrostatic(0.5 * (bed + zone.level), zone.level, self.rho0, self.B,
                                   self.xi, self.g)
        # What the rows cannot carry is bounded: eq. (11) fills the buffer to the rows
        # below eta, so under a still level within a row cell the imposed flux and the
        # lattice's differ by up to dr/2 u, which no hole opens to pay; a moving level
        # pays it back (the rounding averages out), a still one would wind the ledger up.
        # Beyond one column's mass the debt is dropped and counted (``forgiven``).
        cap = rho_mid * self.dr * (zone.level - bed)
        owed = zone.ledger - face
        if self.forgive and abs(owed) > cap:
            extra = owed - math.copysign(cap, owed)
            zone.forgiven += extra
            zone.ledger -= extra
            owed -= extra
        delta = owed / (rho_mid * self.dr ** 2) + target - cnt
        zone.ledger += zone.sgn * self.q_step
        if delta >= LEDGER_ACT:
            c2 = (self.cfg.translation_hole * self.dr) ** 2
            q = K.best_site(Sites(zone.site_x, zone.site_z), cg, occ, zone.level,
                            Created(self.out_x, self.out_z), n_out, c2)
            if q >= 0:
                if n_out + 1 > self.out_x.size:
                    self._grow_out(n_out + 1)
                self.out_x[n_out] = zone.site_x[q]
                self.out_z[n_out] = zone.site_z[q]
                return n_out + 1, 1
        elif delta <= -LEDGER_ACT:
            i = K.most_crowded(n, s.kind, s["x"], s["z"], self.flags, self.search.nbr_start,
                               self.search.nbr_j, zone.x_in, zone.sgn, zone.D, self.dr)
            if i >= 0:
                self.flags[i] |= K.DELETE | K.THIN
                st[K.S_NT] += 1.0
                st[K.S_MT] += s["m"][i]
        return n_out, 0

    def _absorb(self, zone: Zone, n: int, dt: float) -> None:
        """Radiation condition for long waves: level = ref - sgn sqrt(H/g) (u - u_mean)."""
        s = self.store
        su, c = K.column_velocity(n, s.kind, s["x"], s["u"], zone.x_in, zone.sgn,
                                  self.cfg.interface_column * self.dr)
        if c == 0:
            return
        uc = su / c
        if math.isnan(zone.u_mean):
            zone.u_mean = uc
        zone.u_mean += min(dt / self.cfg.outlet_absorb_time, 1.0) * (uc - zone.u_mean)
        depth = zone.level_ref - zone.bed(zone.x_in)
        zone.level = zone.level_ref - zone.sgn * math.sqrt(depth / self.g) * (uc - zone.u_mean)

    def _grow_out(self, k: int) -> None:
        new = max(2 * self.out_x.size, k)
        ox, oz = np.zeros(new), np.zeros(new)
        ox[: self.out_x.size] = self.out_x
        oz[: self.out_z.size] = self.out_z
        self.out_x, self.out_z = ox, oz

    def after_step(self, t: float, dt: float) -> None:
        t0 = time.perf_counter()
        s = self.store
        n = s.n_owned
        if self.damping is not None:
            xa, L, sigma = self.damping
            K.damp(n, s.kind, s["x"], s["u"], s["w"], xa, L, sigma, dt)
        if self.driven is not None:
            eta, eta_s, ua = self.measure()
            self.acc += (dt * eta, dt * eta_s, dt * ua, dt)
        self.timing["after_s"] += time.perf_counter() - t0
        self.timing["steps"] += 1

    # -- returned state (ParticleModel.interface_state) ------------------------------
    @property
    def x_measure(self) -> float:
        return self.p.x0 + 0.5 * self.cfg.interface_column * self.dr

    def measure(self) -> tuple[float, float, float]:
        """Instantaneous (eta, eta_surface, u_alpha) next to the driven buffer."""
        zone = self.driven
        s = self.store
        width = self.cfg.interface_column * self.dr
        sh, c = K.column_height(s.n_owned, s.kind, s["x"], s["z"], zone.x_in, zone.sgn,
                                width, self.bed_x, self.bed_z)
        xm = self.x_measure
        zb = zone.bed(xm)
        eta = 2.0 * sh / c + zb if c > 0 else zb
        ratio = self.drive.z_alpha_over_h
        # no driving data yet: no step has run, the fluid is at rest (u = 0 at any level)
        at_rest = math.isnan(ratio)
        z_alpha = -(-0.5 if at_rest else ratio) * zb  # z_alpha / h times h = -zb
        sr = self.search
        zs, ua = K.surface_and_velocity(xm, zb, self.z_top + self.h, 0.25 * self.dr, z_alpha,
                                        CellGrid(sr.grid_params, sr.cell_start, sr.order),
                                        PointFields(s.kind, s["x"], s["z"], s["m"], s["rho"]),
                                        s["u"], self.h)
        return float(eta), float(zs), 0.0 if at_rest else float(ua)

    def interface_state(self) -> dict[str, float]:
        """Window averages (t = window centre); the instantaneous values before any step."""
        if self.drive is None:
            raise ValueError("interface_state: the scene has no open boundary "
                             "(sph.left = 'open')")
        if self.driven is None:     # an MPI rank without the inlet: its owner answers
            nan = math.nan
            return {"t": self.solver.t, "eta": nan, "eta_surface": nan, "u_alpha": nan,
                    "mass_flux": nan}
        T = self.acc[3]
        if T > 0:
            eta, eta_s, ua = (self.acc[:3] / T).tolist()
            tc = self.acc_t0 + 0.5 * T
        else:
            eta, eta_s, ua = self.measure()
            tc = self.solver.t
        flux = float(self.driven.window[1] - self.driven.window[3])
        return {"t": tc, "eta": eta, "eta_surface": eta_s, "u_alpha": ua, "mass_flux": flux}

    # -- restart (ParticleModel.checkpoint / restore) ---------------------------------
    def state(self) -> dict:
        """What a restart needs beyond the particles: each zone's level (and an absorbing
        outlet's running mean), its window and total counters, the window sums of the
        returned state and the driving window's data. Copies."""
        zones = [{"name": z.name, "level": z.level, "level_ref": z.level_ref,
                  "u_mean": z.u_mean, "ledger": z.ledger, "forgiven": z.forgiven,
                  "window": z.window.copy(),
                  "total": z.total.copy()}
                 for z in self.zones]
        d = self.drive
        drive = None if d is None else {"t": d.t.copy(), "eta": d.eta.copy(), "u": d.u.copy(),
                                        "w": d.w.copy(), "windows": d.windows,
                                        "z_alpha_over_h": d.z_alpha_over_h}
        return {"zones": zones, "acc": self.acc.copy(), "acc_t0": self.acc_t0, "drive": drive}

    def check_state(self, state: dict) -> None:
        """ValueError unless ``state`` (from :meth:`state`) fits this boundary."""
        names = [z["name"] for z in state["zones"]]
        if names != [z.name for z in self.zones]:
            raise ValueError(f"restore: the checkpoint's open-boundary zones {names} are not "
                             f"this scene's {[z.name for z in self.zones]}")
        if (state["drive"] is None) != (self.drive is None):
            raise ValueError("restore: the checkpoint's open boundary and this scene's differ "
                             "in whether a buffer is driven (sph.left = 'open')")
        d, ds = self.drive, state["drive"]
        if d is not None:
            if "z_alpha_over_h" not in ds:
                raise ValueError("restore: the checkpoint's driving data has no "
                                 "z_alpha_over_h (the level of the returned u_alpha)")
            nz = d.z.size
            for k in ("u", "w"):
                shape = np.shape(ds[k])
                if len(shape) != 2 or shape[1] != nz:
                    raise ValueError(f"restore: the checkpoint's driving profile {k} has shape "
                                     f"{shape}, this scene's buffer has {nz} profile points")

    def restore(self, state: dict) -> None:
        """Load :meth:`state` (checked by :meth:`check_state` first)."""
        self.check_state(state)
        for z, zs in zip(self.zones, state["zones"], strict=True):
            z.level, z.level_ref, z.u_mean = (float(zs[k]) for k in ("level", "level_ref",
                                                                     "u_mean"))
            z.ledger, z.forgiven = float(zs["ledger"]), float(zs["forgiven"])
            z.window[:] = np.asarray(zs["window"], dtype=float)
            z.total[:] = np.asarray(zs["total"], dtype=float)
        self.acc[:] = np.asarray(state["acc"], dtype=float)
        self.acc_t0 = float(state["acc_t0"])
        d, ds = self.drive, state["drive"]
        if d is not None:
            d.t, d.eta = (np.array(ds[k], dtype=float) for k in ("t", "eta"))
            d.u, d.w = (np.ascontiguousarray(np.array(ds[k], dtype=float)) for k in ("u", "w"))
            d.windows = int(ds["windows"])
            d.z_alpha_over_h = float(ds["z_alpha_over_h"])
        self._resize()

    # -- queries -----------------------------------------------------------------------
    def domain_info(self) -> dict:
        if self.drive is None:
            return {"boundary_x": np.zeros(0), "boundary_z": np.zeros(0),
                    "interface_x": math.nan}
        return {"boundary_x": self.boundary_x.copy(), "boundary_z": self.drive.z.copy(),
                "interface_x": self.p.x0}

    def diagnostics(self) -> dict:
        d: dict = {}
        for z in self.zones:
            d[z.name] = {"window": z.counters(z.window), "total": z.counters(z.total),
                         "level": z.level, "ledger": z.ledger, "forgiven": z.forgiven,
                         "n_buffer": int(np.count_nonzero(self._in_zone(z)))}
        d["timing"] = dict(self.timing)
        return d

    def _in_zone(self, zone: Zone) -> np.ndarray:
        s = self.store
        n = s.n_owned
        sd = zone.sgn * (zone.x_in - s["x"][:n])
        return (s.kind[:n] == BUFFER) & (sd > 0) & (sd <= zone.D)

    def buffer_mask(self, zone: Zone | None = None) -> np.ndarray:
        """Active rows that are buffer particles of ``zone`` (default: the driven one)."""
        return self._in_zone(zone or self.driven)
