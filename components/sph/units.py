"""Equation units: the one convention every SPH equation in wavecouple follows.

An *equation unit* is a numba kernel on plain arrays plus a declaration of what it
reads, what it writes, which scalar parameters it needs and in which phase it runs.
``components/sph/scheme.py`` assembles a time step from *tables* of units (one entry per
scene option, no ``if`` ladders), binds their arguments once, and calls them in order.
This is PySPH's ``Equation``/``Group`` idea reduced to what numba needs. The convention
is stable: sibling modules (``usaw/``, ``turbulence/``, the open boundary) write units
exactly like the ones in ``eos.py``, ``continuity.py``, ``momentum.py``, ``viscosity.py``.

Declaring a unit
----------------
::

    @njit(cache=True, parallel=True, nogil=True)
    def tait_pressure(n, kind, rho, p, rho0, B, xi):
        for i in prange(n):
            p[i] = B * ((rho[i] / rho0) ** xi - 1.0)

    TAIT = Unit("tait", tait_pressure, phase="particle",
                reads=("kind", "rho"), writes=("p",), params=("rho0", "B", "xi"))

Fields
    Every particle array lives in the :class:`~components.sph.store.ParticleStore`
    (structure of arrays, full capacity; only ``[0, n)`` is active). Core fields:
    ``x z u w rho p m kind`` (``kind`` int32: 0 fluid, 1 wall/dummy, 2 buffer; all others
    float64), accumulators ``au aw drho``, and ``ut wt`` (the velocity a wall particle
    shows to viscous terms; set by the wall model). A unit needing more per-particle
    fields declares them in ``fields=(("gamma", 1.0), ...)`` (name, initial value);
    the scheme allocates them in the store before binding.
    A name in ``reads``/``writes`` that is not a particle field is looked up in the
    scheme's *global arrays* (``Scheme.arrays``: e.g. wall segments registered by a wall
    model's ``setup``), so non-particle data follow the same rule.

Phases and kernel signatures (positional, in this order)
    ``phase="particle"``: ``kernel(n, *reads, *writes, *params)``
        loops ``i`` over ``[0, n)`` (use ``prange``), no neighbours.
    ``phase="pair"``: ``kernel(n, nbr_start, nbr_j, wij, fij, *reads, *writes, *params)``
        gather form: each particle ``i`` sums over its neighbours
        ``j = nbr_j[k]`` for ``k in range(nbr_start[i], nbr_start[i+1])`` and writes only
        its own entry ``[i]`` (no atomics, safe under ``prange``). The pair quantities
        are computed once per step by ``NeighbourSearch.build`` (PySPH's precomputed
        symbols), when a unit of the scheme reads them (``Unit.symbols``; a unit that does
        not evaluates them in place with ``kernel.pair_t``): ``wij[k] = W(r_ij)`` and
        ``fij[k]`` such that
        ``grad_i W_ij = fij[k] * (x_i - x_j, z_i - z_j)``; ``fij <= 0``. The list holds
        every particle kind (fluid, wall, buffer) within the support ``2h``, never ``i``
        itself; units skip kinds they do not act on (read ``kind``).
    ``reads`` and ``writes`` are disjoint: a field the unit modifies is listed in
    ``writes`` only (the kernel may read it too). Accumulators (``au aw drho`` and any
    rate field named in a unit's ``integrates``) are zeroed by the scheme before the
    ``forces`` stage; pair units *add* to them (``au[i] += ...``), never assign.
    ``params`` are scalar names resolved once from the scheme's parameter table
    (``Scheme.params``: ``rho0 c0 B xi h dr g gx gz alpha nu delta cs ...``; a unit may add
    derived constants through its module's ``derive(params) -> dict`` hook, below).

Bundled kernels
    A kernel with many arguments takes *bundles* instead (``bundles.py``: named tuples of
    arrays and scalars, numba tuples): ``Unit(..., bundles=(ViscousArrays, ArtViscConsts))``
    with the bundles' members exactly the unit's ``reads + writes + params`` (checked);
    an entry may also be one declared name, passed alone. The scheme fills each bundle by
    member name and calls ``kernel(n, *bundles)`` (particle) or ``kernel(n, pairs,
    *bundles)`` (pair; ``pairs`` the ``bundles.Pairs`` of the step). ``reads``/``writes``
    stay the declaration the MPI halo and the field allocation use.

Stages of one step (scheme order; the integrator in ``integrator.py`` drives them)
    1. neighbours: cell lists + pair arrays (core, not a unit);
    2. ``"state"``   particle units: EOS ``p(rho)`` for fluid/buffer;
    3. ``"walls"``   wall-model units: dummy-particle extrapolation or USAW terms;
    4. ``"forces"``  pair units adding to ``au aw drho`` (and other rates);
    5. ``"post"``    units after the pair sums (gravity, source terms, clipping; a pair unit
                     here, such as the dummy walls' contact force, leaves the forces stage
                     to the fused loop).
    Time integration (kick-drift-kick) integrates ``u w rho`` of fluid particles plus
    every ``(field, rate)`` pair declared in a unit's ``integrates``; ``x z`` drift with
    ``u w``. Walls (kind 1) never move; buffer particles (kind 2) drift with the
    velocity the open boundary imposes and are not kicked.

Assembling (scheme tables)
    ``scheme.py`` holds tables such as ``VISCOSITY = {"artificial": (ART_VISC,),
    "laminar": (LAMINAR,), "k-epsilon": <turbulence.UNITS>}`` and ``WALLS = {"dummy":
    dummy_walls.MODEL, "usaw": <usaw.MODEL>}``. A *wall model* (or any plug-in such as
    the turbulence model) is a :class:`Model`: its ``units`` per stage, an optional
    ``setup(store, geometry, params) -> dict[str, ndarray]`` that adds global arrays
    (called once after particles exist), an optional ``derive(params) -> dict`` adding
    derived scalar parameters, and ``check(params) -> list[str]`` listing violations
    (``params`` is the scheme parameter table after every ``derive``, plus the strings
    ``kernel walls viscosity slip``; messages name the scene key).
    A viscous time-step limit ``params["visc_dt_factor"] h^2 / nu`` uses ``params["nu"]``
    plus the maximum of the particle field ``nu_t`` when a unit declares it; a model whose
    operator needs a smaller step lowers ``visc_dt_factor`` (0.125) in its ``derive``.

Testing
    Each unit is tested alone against an oracle by calling its kernel on small arrays
    (``Unit.kernel(...)`` directly or ``call_unit`` below with a dict of arrays).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

import numpy as np

from components.jit import specialise

from .bundles import Pairs

PHASES = ("particle", "pair")
STAGES = ("state", "walls", "forces", "post")


@dataclass(frozen=True)
class Unit:
    """One equation unit (see the module docstring for the convention)."""

    name: str
    kernel: Callable
    phase: str
    reads: tuple[str, ...] = ()
    writes: tuple[str, ...] = ()
    params: tuple[str, ...] = ()
    fields: tuple[tuple[str, float], ...] = ()
    integrates: tuple[tuple[str, str], ...] = ()
    doc: str = ""
    bundles: tuple = ()
    # a pair unit that reads the pair symbols wij, fij (False: it reads only nbr_start,
    # nbr_j, or evaluates the symbols in place with kernel.pair_t and friends)
    symbols: bool = True

    def __post_init__(self) -> None:
        if self.phase not in PHASES:
            raise ValueError(f"unit {self.name!r}: phase {self.phase!r} not in {PHASES}")
        both = set(self.reads) & set(self.writes)
        if both:
            raise ValueError(f"unit {self.name!r}: {sorted(both)} in both reads and writes "
                             "(list a modified field in writes only)")
        if self.bundles:
            names = [m for b in self.bundles for m in _members(b)]
            if sorted(names) != sorted(self.signature()):
                raise ValueError(f"unit {self.name!r}: the bundle members {sorted(names)} "
                                 f"are not reads + writes + params {sorted(self.signature())}")

    def signature(self) -> tuple[str, ...]:
        """Argument names after ``n`` (and after the pair arrays for pair units)."""
        return self.reads + self.writes + self.params


@dataclass(frozen=True)
class Model:
    """A plug-in bundle of units (wall model, turbulence model, open boundary)."""

    name: str
    units: Mapping[str, tuple[Unit, ...]] = field(default_factory=dict)
    setup: Callable | None = None
    derive: Callable | None = None
    check: Callable | None = None

    def __post_init__(self) -> None:
        bad = set(self.units) - set(STAGES)
        if bad:
            raise ValueError(f"model {self.name!r}: unknown stages {sorted(bad)}; use {STAGES}")


def _members(b) -> tuple[str, ...]:
    """The declared names a bundle entry takes: a named tuple's fields, or one name."""
    return (b,) if isinstance(b, str) else tuple(b._fields)


def bind_args(unit: Unit, arrays: Mapping[str, np.ndarray],
              params: Mapping[str, float]) -> tuple:
    """The positional arguments of ``unit`` after ``n`` (and the pair arrays): one per
    declared name, or, for a unit with ``bundles``, one per bundle (filled by name)."""
    values = {}
    for name in unit.reads + unit.writes:
        if name not in arrays:
            raise KeyError(f"unit {unit.name!r} needs array {name!r}, which nobody provides")
        values[name] = arrays[name]
    for name in unit.params:
        if name not in params:
            raise KeyError(f"unit {unit.name!r} needs parameter {name!r}, which is not set")
        values[name] = params[name]
    if not unit.bundles:
        return tuple(values[name] for name in unit.signature())
    return tuple(values[b] if isinstance(b, str) else b(*(values[m] for m in b._fields))
                 for b in unit.bundles)


def _lead(unit: Unit, n: int, pairs: tuple) -> tuple:
    """The arguments before the bound ones: ``n``, and the pair arrays of a pair unit
    (whole for a bundled one, one by one otherwise)."""
    if unit.phase != "pair":
        return (n,)
    return (n, pairs) if unit.bundles else (n, *pairs)


def invoke(unit: Unit, n: int, pairs: tuple, args: tuple, fn: Callable | None = None) -> None:
    """Run a bound unit (``fn``, default ``unit.kernel``): ``pairs`` is the
    :data:`bundles.Pairs` of the current step."""
    (unit.kernel if fn is None else fn)(*_lead(unit, n, pairs), *args)


def specialise_unit(unit: Unit, n: int, pairs: tuple, args: tuple) -> Callable:
    """``unit.kernel`` compiled for the types of these arguments (``components/jit.py``:
    skips numba's per-call typing of the bundles)."""
    return specialise(unit.kernel, *_lead(unit, n, pairs), *args)


def call_unit(unit: Unit, n: int, arrays: Mapping[str, np.ndarray],
              params: Mapping[str, float], pairs: tuple | None = None) -> None:
    """Call one unit on ``arrays`` (for tests and one-off use; the scheme pre-binds)."""
    args = bind_args(unit, arrays, params)
    if unit.phase == "pair" and pairs is None:
        raise ValueError(f"pair unit {unit.name!r} needs the pair arrays")
    if unit.phase == "pair" and unit.bundles and not isinstance(pairs, Pairs):
        pairs = Pairs(*pairs)
    invoke(unit, n, pairs, args)
