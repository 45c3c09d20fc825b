"""SPH parameters from a resolved scene: ``params_from_scene`` and ``check_scene``.

The [sph] table is validated with ``options.SPHOptions`` and the tables the solver reads
besides it ([scene] g, [bathymetry], [[obstacles]], [[gauges]]) with the shared models of
``components/options.py`` (docs/scenes.md lists every key); a malformed value is an error
naming the key. ``check_params`` lists the option and physics violations the models cannot
see (resolution, stability, geometry, the selected plug-in models' own checks) all at once,
and ``params_from_scene(..., check=True)`` raises them.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from pydantic import ConfigDict

from components.options import (
    Bathymetry,
    Gauge,
    Obstacle,
    Options,
    OptionsError,
    SceneTable,
    SolverClock,
    validated,
    validated_all,
)

from .eos import XI
from .kernel import NAME as KERNEL_NAME
from .options import SPHOptions

# kernels each wall model can integrate (GPUSPH: SA_BOUNDARY only with Wendland)
WALL_KERNELS = {"dummy": (KERNEL_NAME,), "usaw": (KERNEL_NAME,)}


class SPHParams(SPHOptions):
    """The solver's parameters: every [sph] option, and what the solver reads from the rest
    of the scene (g, the bed, obstacle polygons, gauges). Fluid boxes are (x0, z0, x1, z1);
    ``x0`` is a number ("auto" is placed before a solver starts). Frozen."""

    model_config = ConfigDict(frozen=True)

    x0: float
    g: float = SceneTable.model_fields["g"]
    bed: tuple[tuple[float, float], ...] = ((-1.0e9, 0.0), (1.0e9, 0.0))  # no [bathymetry]
    fluid: tuple[tuple[float, float, float, float], ...] = ()
    refine: tuple[tuple[float, int, float | None], ...] = ()   # (x0, ratio, window)
    obstacles: tuple[tuple[tuple[float, float], ...], ...] = ()
    gauges: tuple[tuple[str, float], ...] = ()

    @property
    def h(self) -> float:
        return self.h_over_dr * self.dr

    @property
    def B(self) -> float:
        return self.rho0 * self.c0 ** 2 / XI

    def with_options(self, **changes: Any) -> SPHParams:
        """A copy with some options changed, validated (the others stay given or not)."""
        given = {k: getattr(self, k) for k in self.model_fields_set}
        return type(self).model_validate({**given, **changes})


@functools.cache
def params_type(options: type[SPHOptions]) -> type[SPHParams]:
    """The parameter class over an options model: SPHParams, or for a subclass of
    SPHOptions (a test's extra option, tests/wavecouple/test_options.py) SPHParams with its
    fields."""
    if options is SPHOptions:
        return SPHParams
    return type(f"{options.__name__}Params", (SPHParams, options), {})


class SceneInputs(Options):
    """The tables besides [sph] the solver reads from a resolved scene (others ignored)."""

    model_config = ConfigDict(extra="ignore")

    scene: SolverClock = SolverClock()
    bathymetry: Bathymetry | None = None
    obstacles: list[Obstacle] = []
    gauges: list[Gauge] = []


def params_from_scene(scene: dict, check: bool = True,
                      options: type[SPHOptions] = SPHOptions) -> SPHParams:
    """SPHParams from a resolved scene dict:

    1. the [sph] table validated with ``options`` and the other tables it reads with
       ``SceneInputs`` (OptionsError, a ValueError, listing every malformed key);
    2. the parameters: the options the scene gives (the model fills in the rest) with the
       scene's g, bed, obstacles and gauges;
    3. with ``check``, every option and physics violation (``check_params``) raised.
    """
    if "sph" not in scene:
        raise ValueError("sph: the scene has no [sph] table")
    opts, inputs = validated_all((options, scene["sph"], "sph"), (SceneInputs, scene, ""))
    given = {k: getattr(opts, k) for k in opts.model_fields_set}
    bed = {"bed": tuple(inputs.bathymetry.points)} if inputs.bathymetry is not None else {}
    p = validated(params_type(options), {
        **given, **bed, "x0": opts.x0, "fluid": tuple(b.box for b in opts.fluid),
        "refine": tuple((z.x0, z.ratio, z.window) for z in opts.refine),
        "g": inputs.scene.g, "obstacles": tuple(tuple(o.polygon) for o in inputs.obstacles),
        "gauges": tuple((gd.name, gd.x) for gd in inputs.gauges)}, "sph")
    if check:
        errors = check_params(p)
        if errors:
            raise OptionsError(errors)
    return p


def _shown(value: Any) -> str:
    """A choice as a scene writes it: 'dummy', true."""
    return str(value).lower() if isinstance(value, bool) else repr(value)


def check_params(p: SPHParams) -> list[str]:
    """Every violation the options model cannot see in a parameter set: model keys given
    without their model, combinations of options, the selected models' own checks, the
    speed of sound against the water depth, then the geometry (``geometry.check_geometry``)."""
    from .geometry import check_geometry
    from .open_boundary.config import check_config

    e: list[str] = []
    for key in p.unselected_model_keys():
        opt, val = p.model_keys()[key]
        have = getattr(p, opt)
        e.append(f"sph.{key} is read by sph.{opt}={_shown(val)} only (this scene has "
                 f"sph.{opt}={_shown(have)}): remove it or select that model")
    if p.viscosity == "laminar" and p.nu <= 0:
        e.append("sph.viscosity='laminar' needs sph.nu > 0")
    if p.kernel not in WALL_KERNELS[p.walls]:
        e.append(f"sph.walls={p.walls!r} with sph.kernel={p.kernel!r}: the wall model "
                 f"integrates only {WALL_KERNELS[p.walls]}")
    if p.left == "outlet":
        e.append("sph.left='outlet': not available; the left end is 'open' (driven buffer, "
                 "inlet/outlet by the flow) or 'wall'")
    e.extend(check_config(p, p.h_over_dr, p.dr, p.x0, p.x1, p.left, p.right))
    if (p.left == "periodic") != (p.right == "periodic"):
        e.append("sph.left/right: 'periodic' must be set on both ends")
    from .scheme import derive_params, model_entries, resolve

    models = []  # the very models (and derive order) the scheme will use
    for key, value, entry in model_entries(p):
        try:
            models.append(resolve(entry, key, value))
        except ValueError as err:
            e.append(str(err))
    table_params: dict[str, Any] = derive_params(p, models)
    table_params.update(kernel=p.kernel, walls=p.walls, viscosity=p.viscosity, slip=p.slip)
    for model in models:
        if model.check is not None:
            e.extend(model.check(table_params))
    if p.g > 0:
        for i, b in enumerate(p.fluid):
            zb = min(np.interp([b[0], b[2]], [q[0] for q in p.bed], [q[1] for q in p.bed]))
            depth = b[3] - min(b[1], zb) if b[1] > zb else b[3] - zb
            need = 5.0 * math.sqrt(p.g * max(depth, 0.0))
            if p.c0 < need:
                e.append(f"sph.c0={p.c0}: below 5 sqrt(g H) = {need:.3g} m/s for the water "
                         f"depth H = {depth:.3g} m of sph.fluid[{i}] (Mach > 0.2: density "
                         "errors above ~2 %)")
    if e:
        return e
    e = check_geometry(p)
    if e:
        return e
    from .refine import check_refine

    return check_refine(p)


def warn_scene(scene: dict) -> list[str]:
    """Valid but doubtful SPH settings of a scene (``geometry.level_warnings``)."""
    from .geometry import level_warnings

    try:
        p = params_from_scene(scene, check=False)
    except ValueError:
        return []                          # check_scene reports it
    return [] if check_params(p) else level_warnings(p)


def check_scene(scene: dict) -> list[str]:
    """All violations of the SPH part of a scene, as messages (empty when valid)."""
    try:
        p = params_from_scene(scene, check=False)
    except OptionsError as err:
        return err.problems
    except ValueError as err:
        return [str(err)]
    return check_params(p)
