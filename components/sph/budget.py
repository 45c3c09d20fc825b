"""The size of an SPH setup from its parameters alone, before anything is allocated.

``estimate(p)`` counts the particles a ``Solver(p)`` would create (fluid boxes above the bed,
the driven and outlet buffers, dummy wall layers along the bed, the side walls and the
obstacles) and the lattice nodes ``geometry.wall_particles`` classifies, with arithmetic on
floats only; ``setup_problems(p)`` refuses what exceeds the memory available now or the
hard cap, naming the key. The service calls it in ``setup``, ``restore_problems`` is the
same limit for a checkpoint's particle count, and ``wavecouple/budget.py`` adds it to the
scene's budget.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from components.resources import count_problem, memory_problem

# Peak RSS per particle of a built solver after two steps: the slope of the peak RSS
# (ru_maxrss) between a full tank of 14 126 particles (dr = 0.004) and one of 92 871
# (dr = 0.0015), 1 m x 0.2 m, dummy walls, artificial viscosity, NUMBA_NUM_THREADS=1:
# +16.7 MB and +112.3 MB over the process with the kernels loaded, 1 215 B per particle
# (the store's fields at capacity 1.25 n, the neighbour lists, the lattice transients).
BYTES_PER_PARTICLE = 1_215
# geometry.wall_particles classifies every node of the lattice over the walls' bounding
# box (x, z, the solid flag, the distance and their temporaries): 64 B a node (arithmetic,
# the measured slope above includes it for a full tank)
BYTES_PER_LATTICE_NODE = 64
# Particle-steps per second of the solver at NUMBA_NUM_THREADS=1 on the 2-core development
# box under shared load: 53 226 particles (the tank above at dr = 0.002), 201 steps in
# 34.2 s = 3.1e5 (seed case A's full run, 82 251 steps of ~12 500 particles in 3 621 s,
# gives 2.8e5 under load).
PARTICLE_STEPS_PER_S = 3.1e5
# Peak RSS of a service process with its kernels loaded and a tiny solver (measured
# 180 MB in the run above)
SERVICE_BYTES = 180e6
# No scene of this project comes near: seed case B has ~22 000 particles
MAX_PARTICLES = 1e8


@dataclass(frozen=True)
class Size:
    fluid: float          # fluid and buffer particles
    walls: float          # dummy wall particles
    lattice: float        # nodes of the wall lattice's bounding box

    @property
    def particles(self) -> float:
        return self.fluid + self.walls

    @property
    def bytes(self) -> float:
        return BYTES_PER_PARTICLE * self.particles + BYTES_PER_LATTICE_NODE * self.lattice


def _bed_z(bed, x: float) -> float:
    """The bed elevation at x (linear between points, flat beyond), as geometry reads it."""
    if x <= bed[0][0]:
        return float(bed[0][1])
    for (xa, za), (xb, zb) in zip(bed, bed[1:], strict=False):
        if x <= xb:
            return float(za + (zb - za) * (x - xa) / (xb - xa)) if xb > xa else float(zb)
    return float(bed[-1][1])


# the divisions below are by dr twice, never dr ** 2: for a dr near the float limits the
# square overflows (an OverflowError) or underflows to 0, while x / dr / dr gives inf or 0

def _samples(a: float, b: float, n: int = 64) -> list[float]:
    return [a + (b - a) * i / n for i in range(n + 1)]


def _zone(p):
    """The parameters of ``p``'s [[sph.refine]] zone, or None."""
    if not p.refine:
        return None
    from .refine.zone import zone_params

    return zone_params(p)


def estimate(p) -> Size:
    """The particle and lattice counts of the SPH setup of ``p``: ``Solver(p)``'s, with its
    [[sph.refine]] zone's particles added (the two lattices are built one after the other)."""
    own = _estimate_one(p)
    zp = _zone(p)
    if zp is None:
        return own
    z = _estimate_one(zp)
    return Size(own.fluid + z.fluid, own.walls + z.walls, max(own.lattice, z.lattice))


def particle_steps(p, duration: float) -> float:
    """Particle-steps over ``duration`` at the steps at rest (:func:`steps`): the coarse
    particles' and a [[sph.refine]] zone's at its own, smaller step."""
    total = _estimate_one(p).particles * steps(p, duration)
    zp = _zone(p)
    if zp is not None:
        total += _estimate_one(zp).particles * steps(zp, duration)
    return total


def _estimate_one(p) -> Size:
    """The particle and lattice counts of ``Solver(p)`` (``p``: SPHParams, x0 a number)."""
    dr, x0, x1 = float(p.dr), float(p.x0), float(p.x1)
    bed = [(float(a), float(b)) for a, b in p.bed]
    layers = math.ceil(2.0 * p.h_over_dr)
    reach = layers * dr
    fluid_area = 0.0
    for bx0, bz0, bx1, bz1 in p.fluid:
        lo, hi = max(bx0, x0 - p.buffer_layers * dr if p.left == "open" else x0), min(bx1, x1)
        if not hi > lo:
            continue
        xs = _samples(lo, hi)
        depth = [max(0.0, bz1 - max(bz0, _bed_z(bed, x))) for x in xs]
        fluid_area += (hi - lo) * sum(depth) / len(depth)
    for end, x, n in (("open", x0, p.buffer_layers), ("outlet", x1, p.outlet_layers)):
        if end in (p.left, p.right):
            fluid_area += n * dr * max(0.0, -_bed_z(bed, x))
    xs = _samples(x0 - reach, x1 + reach)
    zs = [_bed_z(bed, x) for x in xs]
    length = sum(math.hypot(xb - xa, zb - za)
                 for xa, za, xb, zb in zip(xs, zs, xs[1:], zs[1:], strict=False))
    z_lo, z_hi = min(zs), max(float(p.z1), max(zs))
    x_lo, x_hi = x0, x1
    for end, x in ((p.left, x0), (p.right, x1)):
        if end == "wall":
            length += max(0.0, p.z1 - _bed_z(bed, x))
    for poly in p.obstacles:
        length += sum(math.dist(poly[i], poly[(i + 1) % len(poly)]) for i in range(len(poly)))
        x_lo, x_hi = min(x_lo, *(q[0] for q in poly)), max(x_hi, *(q[0] for q in poly))
        z_lo, z_hi = min(z_lo, *(q[1] for q in poly)), max(z_hi, *(q[1] for q in poly))
    walls = layers * length / dr + 4 * layers ** 2
    lattice = (x_hi - x_lo + 2 * reach) * (z_hi - z_lo + 2 * reach + 2 * dr) / dr / dr
    if p.bed_columns and p.obstacles:
        lattice *= 2          # the obstacles' nodes: the lattice classified a second time
    return Size(fluid=fluid_area / dr / dr, walls=walls, lattice=lattice)


def describe(p) -> str:
    """The keys that set the size, for a refusal: ``sph.dr = 0.0001 over ...``."""
    zone = (f" with its [[sph.refine]] zone at dr / {p.refine[0][1]} from x0 = "
            f"{p.refine[0][0]!r}") if p.refine else ""
    return f"sph.dr = {p.dr!r} over sph.x0..x1 = {p.x0!r}..{p.x1!r}{zone}"


def size_problems(size: Size, what: str, available: int | None = None) -> list[str]:
    """The refusals of a setup of ``size`` (``what``: the keys that set it)."""
    n = size.particles
    out = [count_problem(f"{what}: particles", n, MAX_PARTICLES, "MAX_PARTICLES"),
           memory_problem(f"{what}: {n:.3g} particles and a lattice of {size.lattice:.3g} "
                          "nodes", size.bytes, available)]
    return [m for m in out if m is not None]


def setup_problems(p, available: int | None = None) -> list[str]:
    """What ``setup`` with parameters ``p`` must refuse before building the solver."""
    return size_problems(estimate(p), describe(p), available)


def restore_problems(n_particles: float, what: str = "restore: the checkpoint's",
                     available: int | None = None) -> list[str]:
    """The same limits for ``restore``: a checkpoint of ``n_particles`` rows."""
    return size_problems(Size(fluid=float(n_particles), walls=0.0, lattice=0.0), what,
                         available)


def steps(p, duration: float) -> float:
    """SPH steps over ``duration`` at the largest step the integrator takes, cfl h / c0 (at
    rest; a moving flow takes smaller ones, so this is the fewest)."""
    dt = p.cfl * p.h_over_dr * p.dr / p.c0
    return float(duration) / dt if dt > 0 else math.inf      # dt underflows for dr ~ 1e-320
