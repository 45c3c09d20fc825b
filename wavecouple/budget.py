"""A scene's resource budget, from the scene alone and before anything is allocated.

``estimate(scene)`` gives the wave model's grid points and steps, SPH's particles (fluid,
buffers and wall layers, ``components/sph/budget.py``) and steps (``scene.duration`` over
the step at rest, cfl h / c0), the exchange windows, the memory of both services and the
wall time at one thread from the throughputs measured once on the 2-core development box
(the components' budget modules state each measurement). ``problems`` refuses, naming the
key and the estimate, what exceeds the memory available now (psutil) or a hard cap;
``warnings`` gives the estimate of a run above an hour. ``scene_rules.validate`` asks it
before any rule or component check that could allocate, so that `wavecouple validate` and
`wavecouple run` refuse the same scenes with the same message; the services enforce the
same per-component limits on ``setup``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from components.boussinesq import budget as bsq_budget
from components.resources import count_problem, memory_problem
from components.sph import budget as sph_budget

if TYPE_CHECKING:
    from wavecouple.scene import Scene

# An exchange window costs a handful of RPC round trips (advance, the profile or the
# boundary data, the gauges; 0.15-0.2 ms each over ipc/tcp, docs/results.md section 1) and
# the writing of a gauge row: about 1 ms
WINDOW_OVERHEAD_S = 1e-3
# hard caps on a run's length (each window writes a gauges.csv row; 1e7 windows are about
# 3 h of overhead alone)
MAX_WINDOWS = 1e7
MAX_WAVE_STEPS = 1e9
WARN_WALL_S = 3600.0


@dataclass(frozen=True)
class Estimate:
    grid_points: float
    wave_steps: float          # integrator steps (dt / substeps)
    particles: float
    sph_steps: float           # the fewest: at the step at rest, over the whole duration
    windows: float
    memory_bytes: float        # both services, their processes included
    wall_s: float              # at one thread: SPH + wave model + window overhead

    def text(self) -> str:
        parts = []
        if self.grid_points:
            parts.append(f"{self.grid_points:.3g} grid points x {self.wave_steps:.3g} steps")
        if self.particles:
            parts.append(f"{self.particles:.3g} particles x {self.sph_steps:.3g} steps")
        return (f"{', '.join(parts)}, {self.windows:.3g} windows, "
                f"~{self.memory_bytes / 1e9:.3g} GB, ~{self.wall_s / 3600:.3g} h at one thread")


def sph_params(scene: Scene):
    """SPH's parameters for a scene (unchecked: the budget needs the sizes only); None
    without [sph] or before ``sph.x0 = 'auto'`` is placed."""
    if scene.sph is None or not isinstance(scene.sph.x0, float):
        return None
    from components.sph.params import params_from_scene

    return params_from_scene(scene.resolved(), check=False)


def _wave_substeps(scene: Scene) -> float:
    b = scene.boussinesq
    if b.substeps is not None:
        return float(b.substeps)
    if b.model != "nlsw":
        return 1.0
    from components.boussinesq.nlsw import COURANT_MAX_FV

    x0, x1 = _bsq_extent(scene)
    dx = (x1 - x0) / max(b.nx - 1, 1)
    h_max = max(-z for _, z in scene.bathymetry.points)
    courant = math.sqrt(scene.scene.g * max(h_max, 0.0)) * b.dt / dx if dx > 0 else math.inf
    return max(1.0, math.ceil(courant / COURANT_MAX_FV)) if math.isfinite(courant) else courant


def _bsq_extent(scene: Scene) -> tuple[float, float]:
    b, pts = scene.boussinesq, scene.bathymetry.points
    return (b.x0 if b.x0 is not None else pts[0][0], b.x1 if b.x1 is not None else pts[-1][0])


def estimate(scene: Scene) -> Estimate:
    """The scene's budget (arithmetic on floats: no array is allocated)."""
    duration = float(scene.scene.duration)
    grid = wave_steps = wave_wall = 0.0
    mem = 0.0
    if scene.boussinesq is not None:
        grid = float(scene.boussinesq.nx)
        wave_steps = duration / scene.boussinesq.dt * _wave_substeps(scene)
        wave_wall = grid * wave_steps / bsq_budget.POINT_STEPS_PER_S
        mem += sph_budget.SERVICE_BYTES + bsq_budget.BYTES_PER_GRID_POINT * grid
    particles = sph_steps = sph_wall = 0.0
    p = sph_params(scene)
    if p is not None:
        size = sph_budget.estimate(p)
        particles = size.particles
        sph_steps = sph_budget.steps(p, duration)
        sph_wall = sph_budget.particle_steps(p, duration) / sph_budget.PARTICLE_STEPS_PER_S
        mem += sph_budget.SERVICE_BYTES + size.bytes
    window = scene.boussinesq.dt if scene.boussinesq is not None else scene.output.every
    windows = duration / window
    return Estimate(grid_points=grid, wave_steps=wave_steps, particles=particles,
                    sph_steps=sph_steps, windows=windows, memory_bytes=mem,
                    wall_s=sph_wall + wave_wall + windows * WINDOW_OVERHEAD_S)


def problems(scene: Scene, available: int | None = None) -> list[str]:
    """Every refusal of the scene's budget, each naming the key and the estimate."""
    out: list[str | None] = []
    duration = float(scene.scene.duration)
    b = scene.boussinesq
    if b is not None:
        out += bsq_budget.grid_problems(b.nx, available=available)
        steps = duration / b.dt * _wave_substeps(scene)
        out.append(count_problem(f"boussinesq.dt = {b.dt!r} over scene.duration = "
                                 f"{duration!r} s: wave-model steps", steps, MAX_WAVE_STEPS,
                                 "MAX_WAVE_STEPS"))
    window_key = (f"boussinesq.dt = {b.dt!r}" if b is not None
                  else f"output.every = {scene.output.every!r}")
    window = b.dt if b is not None else scene.output.every
    out.append(count_problem(f"{window_key} (the exchange window) over scene.duration = "
                             f"{duration!r} s: windows", duration / window, MAX_WINDOWS,
                             "MAX_WINDOWS"))
    p = sph_params(scene)
    if p is not None:
        out += sph_budget.setup_problems(p, available)
        steps = sph_budget.steps(p, duration)
        if not steps <= p.max_steps:
            dt = p.cfl * p.h_over_dr * p.dr / p.c0
            out.append(f"sph.c0 = {p.c0!r}, sph.dr = {p.dr!r}, sph.cfl = {p.cfl!r}: the SPH "
                       f"step at rest cfl h / c0 = {dt:.3g} s takes at least {steps:.3g} steps "
                       f"over scene.duration = {duration!r} s, more than sph.max_steps = "
                       f"{p.max_steps} (the run would stop there)")
    out = [m for m in out if m is not None]
    if not out and b is not None and p is not None:
        e = estimate(scene)
        out.append(memory_problem(f"the wave model and SPH together ({e.grid_points:.3g} grid "
                                  f"points, {e.particles:.3g} particles)", e.memory_bytes,
                                  available))
    return [m for m in out if m is not None]


def warnings(scene: Scene) -> list[str]:
    """The estimate of a run expected to take more than an hour at one thread."""
    e = estimate(scene)
    if e.wall_s > WARN_WALL_S:
        return [f"expected wall time ~{e.wall_s / 3600:.3g} h at one thread ({e.text()}; the "
                "SPH part counts the whole scene.duration at the step at rest): check "
                "scene.duration, sph.dr, sph.c0 and boussinesq.dt"]
    return []
