"""ParticleModel service: the SPH solver behind the generated interface.

Serve with ``wavecouple serve components.sph.service:SPHService``. Every physics call goes
to :class:`~components.sph.solver.Solver`; this class only converts to and from the
interface structs. The open boundary (``impose_boundary``, ``interface_state``) is
``components/sph/open_boundary`` (attached by the solver); without an open boundary
``interface_state`` reports NaNs and ``impose_boundary`` is an error.
"""

from __future__ import annotations

import functools
import math
import time
from typing import Any

import numpy as np
from numba import get_num_threads

from components.options import OptionsError
from components.restore_check import Check, all_finite
from interfaces.particle_model import (
    BoundaryData,
    DomainInfo,
    InterfaceState,
    ParticleModelService,
    Particles,
    StepReport,
    Walls,
)

from .budget import restore_problems, setup_problems
from .checkpoint import CHECKPOINT_FORMAT, solver_state
from .diagnostics import Probe, energy
from .geometry import level_warnings
from .jit_time import meter_of, timed, warm_up
from .options import SPHOptions
from .params import check_params, params_from_scene
from .refine import NestedSolver
from .solver import Solver
from .store import BUFFER, FLUID, WALL

EXTRA_FIELDS = ("k", "epsilon", "eps", "nu_t", "gamma")


@timed  # diagnostics()['jit_compile_s']: numba compile/cache-load time of this service
class SPHService(ParticleModelService):
    options_model: type[SPHOptions] = SPHOptions  # validates setup's [sph] table
    solver_class: type[Solver] = Solver  # the MPI service runs components.sph.mpi's

    def __init__(self) -> None:
        self.solver: Solver | None = None
        self.scene: dict[str, Any] | None = None
        self.setup_s = 0.0
        self.warnings: list[str] = []

    def _s(self) -> Solver:
        if self.solver is None:
            raise RuntimeError("SPH service: setup has not been called")
        return self.solver

    # -- lifecycle ---------------------------------------------------------------------
    def setup(self, scene: dict[str, Any]) -> DomainInfo:
        p = params_from_scene(scene, check=False, options=self.options_model)  # ValueError
        too_large = setup_problems(p)                  # before any particle exists
        if too_large:
            raise OptionsError(too_large)
        problems = check_params(p)
        if problems:
            raise OptionsError(problems)              # every problem at once
        t0 = time.perf_counter()
        self.solver = NestedSolver(p) if p.refine else self.solver_class(p)
        # compile the step kernels now, not in the first window
        for solver in ((self.solver.coarse, self.solver.fine) if p.refine else (self.solver,)):
            warm_up(solver)
        self.warnings = level_warnings(p)
        self.setup_s = time.perf_counter() - t0
        self.scene = scene
        s = self.solver
        ob = s.boundary.domain_info() if s.boundary is not None else {
            "boundary_x": np.zeros(0), "boundary_z": np.zeros(0), "interface_x": math.nan}
        return DomainInfo(n_particles=self._n_active(), dr=p.dr, x0=p.x0, x1=p.x1, h=p.h,
                          dt_max=s.integ.dt_rest, **ob)

    def finalize(self) -> None:
        self.solver = None

    # -- time stepping -----------------------------------------------------------------
    # advance refuses a t_end more than this many steps of dt_max (the CFL step at rest,
    # cfl h / c0, the largest the integrator takes) ahead of the model time: one call stays
    # bounded (an exchange window is a few dozen steps; the tank's 0.1 s is ~120).
    MAX_ADVANCE_STEPS = 100_000

    def advance(self, t_end: float) -> StepReport:
        import math

        s = self._s()
        t_end = float(t_end)
        if not math.isfinite(t_end):
            raise ValueError(f"advance: t_end = {t_end!r} is not a finite time")
        if t_end < s.t - 1e-12:
            raise ValueError(f"advance: t_end={t_end} lies behind the model time {s.t}")
        dt = s.integ.dt_rest
        if (t_end - s.t) / dt > self.MAX_ADVANCE_STEPS:
            raise ValueError(f"advance: t_end = {t_end!r} is {(t_end - s.t) / dt:.3g} steps of "
                             f"dt_max = {dt:.3g} s ahead of the model time {s.t!r}; one call "
                             f"advances at most MAX_ADVANCE_STEPS = {self.MAX_ADVANCE_STEPS} "
                             "such steps (call it again for longer)")
        r = s.advance(t_end)
        return StepReport(t=r["t"], steps=r["steps"], dt_min=r["dt_min"], dt_max=r["dt_max"],
                          n_particles=self._n_active(), wall_s=r["wall_s"])

    def start_at(self, t_start: float) -> None:
        self._s().start_at(float(t_start))

    def impose_boundary(self, data: BoundaryData) -> None:
        s = self._s()
        if s.boundary is None or s.boundary.drive is None:
            raise ValueError(f"impose_boundary: this scene has no open boundary (sph.left="
                             f"{s.p.left!r}, sph.right={s.p.right!r})")
        s.boundary.impose(data.t, data.eta, data.u, data.w,  # validated; ValueError if bad
                          data.z_alpha_over_h)

    def interface_state(self) -> InterfaceState:
        s = self._s()
        if s.boundary is None or s.boundary.driven is None:
            nan = math.nan
            return InterfaceState(t=s.t, eta=nan, eta_surface=nan, u_alpha=nan,
                                  mass_flux=nan)
        return InterfaceState(**s.boundary.interface_state())

    # -- queries -----------------------------------------------------------------------
    def _probe(self):
        """Point queries: the solver's, or over a refined domain the zone's inside it."""
        s = self._s()
        return s.probe() if isinstance(s, NestedSolver) else Probe(s)

    def sample_eta(self, x: np.ndarray) -> np.ndarray:
        return self._probe().eta(np.asarray(x, dtype=np.float64))

    def sample_pressure(self, x: np.ndarray, z: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        z = np.asarray(z, dtype=np.float64)
        if x.shape != z.shape:
            raise ValueError(f"sample_pressure: x and z differ in shape {x.shape} vs {z.shape}")
        return self._probe().pressure(x, z)

    def velocity_at(self, x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(u, w) by SPH interpolation at points (velocity at a given depth)."""
        pr = self._probe()
        return pr.values(x, z, "u"), pr.values(x, z, "w")

    def particles(self) -> Particles:
        return self._snapshot(wall=False)

    def wall_particles(self) -> Particles:
        return self._snapshot(wall=True)

    def _snapshot(self, wall: bool) -> Particles:
        """Copies of the owned wall (or active) rows (no periodic ghosts); over a refined
        domain the zone's rows at x >= its x0 and the coarse ones elsewhere."""
        s = self._s()
        if isinstance(s, NestedSolver):
            parts = s.output_rows(wall)
        else:
            st = s.store
            parts = [(s, np.nonzero((st.kind[:st.n_owned] == WALL) == wall)[0], 0)]
        stores = [(p.store, sel, off) for p, sel, off in parts]

        def cat(field: str) -> np.ndarray:    # fancy indexing copies
            return np.concatenate([st[field][sel] for st, sel, _ in stores])

        extra = {k: cat(k) for k in EXTRA_FIELDS if k in stores[0][0].f}
        if len(parts) > 1:       # a refined domain: each particle's own smoothing length
            extra["h"] = np.concatenate([np.full(sel.size, p.p.h) for p, sel, _ in parts])
        return Particles(t=s.t, x=cat("x"), z=cat("z"), u=cat("u"), w=cat("w"),
                         pressure=cat("p"), density=cat("rho"),
                         kind=np.concatenate([st.kind[sel] for st, sel, _ in stores]).astype(
                             np.int32),
                         id=np.concatenate([st.ids[sel] + off for st, sel, off in stores]),
                         mass=cat("m"), extra=extra)

    def walls(self) -> Walls:
        g = self._s().geometry
        return Walls(vertices=g.vertices.copy(), segments=g.segments.copy())

    def diagnostics(self) -> dict[str, Any]:
        s = self._s()
        st = s.store
        e = energy(s)
        mass = s.fluid_mass()
        return {
            "t": s.t, "steps": s.step_count, "dt": s.dt, "dt_min": s.stats["dt_min"],
            "dt_max": s.stats["dt_max"], "dt_limits": dict(s.integ.limits),
            "mass": mass, "mass_error_rel": mass / s.mass0 - 1.0 if s.mass0 else 0.0,
            "energy": e, "n_fluid": st.count(FLUID), "n_buffer": st.count(BUFFER),
            "n_wall": st.count(WALL), "n_active": self._n_active(),
            "created": s.created, "deleted": s.deleted, "guard": dict(s.guard.state),
            "lone_droplets": int(np.count_nonzero(st["lone"][: st.n_owned])),
            "setup_s": self.setup_s, "jit_compile_s": meter_of(self).seconds,
            "threads": get_num_threads(),
            "walls": s.p.walls, "viscosity": s.p.viscosity,
            "open_boundary": s.boundary.diagnostics() if s.boundary is not None else None,
            "refine": s.zone_diagnostics() if isinstance(s, NestedSolver) else None,
            "warnings": list(self.warnings),
        }

    # -- restart -----------------------------------------------------------------------
    def checkpoint(self) -> dict[str, Any]:
        """The solver's state; over a refined domain the zone's under "refine"."""
        s = self._s()
        state = solver_state(s)
        if isinstance(s, NestedSolver):
            state["refine"] = s.zone_state()
        return state

    def restore(self, state: dict[str, Any]) -> None:
        """Every part of ``state`` is checked against this model (keys, counts, particle
        arrays of one length n with this store's fields and dtypes, finite positions and
        velocities, the open boundary's arrays) before anything is changed: a refused
        checkpoint leaves the model as it was."""
        s = self._s()
        self._check_format(state)
        self._check_state(state).raise_if_any()
        s.restore(state)
        if s.boundary is not None:
            s.boundary.restore(state.get("open_boundary"))
        if isinstance(s, NestedSolver):
            s.restore_zone(state["refine"])

    def _check_format(self, state: dict[str, Any]) -> None:
        """The checkpoint's format and whether it has an open boundary, as this scene."""
        s = self._s()
        if state.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"restore: checkpoint format {state.get('format')!r}, expected "
                             f"{CHECKPOINT_FORMAT}")
        ob = state.get("open_boundary")
        if (ob is None) != (s.boundary is None):
            raise ValueError("restore: the checkpoint was made "
                             f"{'without' if ob is None else 'with'} an open boundary, this "
                             f"scene has {'one' if s.boundary is not None else 'none'}")
        zone, nested = state.get("refine") is not None, isinstance(s, NestedSolver)
        if zone != nested:
            raise ValueError("restore: the checkpoint was made "
                             f"{'with' if zone else 'without'} a [[sph.refine]] zone, this "
                             f"scene has {'one' if nested else 'none'}")

    def _check_state(self, state: dict[str, Any]) -> Check:
        """The problems of ``state`` against the checkpoint this model would write now:
        the solver's part, and a refined domain's zone part against the zone's solver."""
        s = self._s()
        main = {k: v for k, v in state.items() if k != "refine"}
        check = _check_solver_state(main, s)
        if isinstance(s, NestedSolver):
            ref = s.zone_state()
            got = state["refine"]
            if not isinstance(got, dict) or set(got) != set(ref):
                check.add(f"refine: expected keys {sorted(ref)}")
                return check
            zone = _check_solver_state(got["zone"], s.fine)
            last = Check()
            last.like(ref["last"], got["last"], "refine.last")
            check.problems += [f"refine.zone: {m}" for m in zone.problems] + last.problems
        return check

    def _n_active(self) -> int:
        st = self._s().store
        n = st.n_owned
        return int(np.count_nonzero(st.kind[:n] != WALL))


def _check_solver_state(state: Any, s: Any) -> Check:
    """The problems of a solver's part of a checkpoint against ``solver_state(s)``."""
    check = Check()
    if not isinstance(state, dict):
        check.add(f"the checkpoint: expected a map, got {type(state).__name__}")
        return check
    ref = solver_state(s)
    st = state.get("store")
    n = _particle_count(st, check)
    check.special = functools.partial(_special_node, check)
    check.array_rule = functools.partial(_particle_array_problem, n=n)
    check.finite = lambda path: path in ("t", "mass0")   # the clock and the mass
    check.like(ref, state, "")
    if not check.problems and n is not None and st["ids"].size and \
            st["next_id"] <= int(st["ids"].max()):
        check.add(f"store.next_id = {st['next_id']}: not above the largest id")
    if not check.problems and s.boundary is not None:
        s.boundary.check_state(state.get("open_boundary"))
    return check


def _particle_count(st: Any, check: Check) -> int | None:
    """The checkpoint's store.n if it is a particle count within the setup's limits (the
    store it would load into), else None with the problem added to ``check``."""
    n = st.get("n") if isinstance(st, dict) else None
    if type(n) is not int or n < 0:
        check.add(f"store.n = {n!r}: expected a particle count")
        return None
    for m in restore_problems(n, f"restore: store.n = {n}"):
        check.add(m)
    return n


def _special_node(check: Check, path: str, r: Any, g: Any) -> bool:
    """The nodes the general rules do not fit: the open boundary's driving data and dt."""
    if path == "open_boundary.drive" and r is not None:
        _check_drive(check, r, g)
        return True
    if path == "dt" and not (isinstance(g, int | float) and not isinstance(g, bool)
                             and math.isfinite(g) and g > 0):
        check.add(f"dt = {g!r}: expected a finite number > 0")
        return True
    return False


def _particle_array_problem(path: str, r: np.ndarray, g: np.ndarray, n: int | None) -> str | None:
    """Particle rows: n of them, finite positions, velocities, densities and masses, known
    kinds; any other array: the reference's shape."""
    if path.startswith("store."):             # particle rows: n of them
        if g.ndim != 1 or (n is not None and g.size != n):
            return f"{path}: shape {g.shape}, expected ({n},) (store.n)"
    elif g.shape != r.shape:
        return f"{path}: shape {g.shape}, this model has {r.shape}"
    if path.rsplit(".", 1)[-1] in ("x", "z", "u", "w", "rho", "m") and \
            not all_finite(g):
        return f"{path}: not finite"
    if path == "store.kind" and g.size and not np.all(
            (g == FLUID) | (g == WALL) | (g == BUFFER)):
        return f"{path}: unknown particle kinds"
    return None


def _check_drive(check: Check, r: dict, g: Any) -> None:
    """The open boundary's driving data: its keys, float arrays t, eta of one length and
    profiles u, w of that length by this scene's buffer columns, all finite."""
    if not isinstance(g, dict) or set(g) != set(r):
        check.add(f"open_boundary.drive: expected keys {sorted(r)}")
        return
    arrs = [g[k] for k in ("t", "eta", "u", "w")]
    nz = r["u"].shape[1] if r["u"].ndim == 2 else None
    if not all(isinstance(a, np.ndarray) and a.dtype.kind == "f" for a in arrs):
        check.add("open_boundary.drive: t, eta, u, w must be float arrays")
        return
    k = arrs[0].size
    if arrs[0].ndim != 1 or arrs[1].shape != (k,):
        check.add(f"open_boundary.drive: t {arrs[0].shape} and eta "
                  f"{arrs[1].shape} must be 1-D of one length")
    for name, a in (("u", arrs[2]), ("w", arrs[3])):
        if a.shape != (k, nz):
            check.add(f"the checkpoint's driving profile {name} has shape "
                      f"{a.shape}, this scene's buffer needs ({k}, {nz})")
    if not all_finite(*arrs):
        check.add("open_boundary.drive: not finite")
    check.like(r["windows"], g["windows"], "open_boundary.drive.windows")
