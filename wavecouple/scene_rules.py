"""The one table of rules between scene options and the one table of defaults that depend on
the coupling mode, each entry with a stable id, the keys it touches and why.

``validate(scene)`` returns every violation at once, then each component's own physics
checks (grid resolution, stability, geometry) for the tables the scene has. GPUSPH keeps
such rules in one expression with the reasons as comments; here the reason is the message.
``apply_mode_defaults(scene)`` (called by ``scene.parse``) sets the ``MODE_DEFAULTS`` keys a
scene leaves out. docs/scenes.md lists both tables (``wavecouple scene-keys``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from components.sph.options import FluidBox, SPHOptions

if TYPE_CHECKING:
    from wavecouple.scene import Scene

COUPLED_MODES = ("one-way", "two-way", "implicit")
FEEDBACK_MODES = ("two-way", "implicit")


@dataclass(frozen=True)
class Rule:
    """``broken(scene)``: the rule is violated, for ``reason``; ``detail(scene)`` names the
    offending entries. A ``gate`` rule is one the other rules assume (an SPH domain with
    x0 < x1, simple obstacle polygons): when one is broken only the gate rules are reported,
    so that a later rule does not blame a consequence."""

    id: str
    keys: tuple[str, ...]
    broken: Callable[[Scene], bool]
    reason: str
    detail: Callable[[Scene], str] | None = None
    gate: bool = False

    def message(self, scene: Scene) -> str:
        more = f" ({self.detail(scene)})" if self.detail is not None else ""
        return f"{' / '.join(self.keys)}: {self.reason}{more}"


def interface_x(s: Scene) -> float:
    """The coupling interface: the left end of the SPH fluid domain, sph.x0. The driven
    buffer lies seaward of it, on [x0 - buffer_layers*dr, x0], inside the wave model."""
    assert s.sph is not None
    if s.sph.x0 == "auto":
        raise ValueError("sph.x0 = 'auto' must be resolved (wavecouple.scene.load does it)")
    return s.sph.x0


def _inside_surface_piercing_obstacle(s: Scene, x: float) -> bool:
    for o in s.obstacles:
        xs = [q[0] for q in o.polygon]
        zs = [q[1] for q in o.polygon]
        if min(xs) < x < max(xs) and min(zs) < 0.0 < max(zs):
            return True
    return False


def buffer_start(s: Scene) -> float:
    assert s.sph is not None
    return interface_x(s) - s.sph.buffer_layers * s.sph.dr


def _bsq_x0(s: Scene) -> float:
    assert s.boussinesq is not None
    return s.boussinesq.x0 if s.boussinesq.x0 is not None else s.bathymetry.points[0][0]


def _coupled(s: Scene) -> bool:
    return s.coupling.mode != "none"


def _bsq_dx(s: Scene) -> float:
    assert s.boussinesq is not None
    b = s.boussinesq
    x0 = b.x0 if b.x0 is not None else s.bathymetry.points[0][0]
    x1 = b.x1 if b.x1 is not None else s.bathymetry.points[-1][0]
    return (x1 - x0) / max(b.nx - 1, 1)


def _bsq_x1(s: Scene) -> float:
    assert s.boussinesq is not None
    return s.boussinesq.x1 if s.boussinesq.x1 is not None else s.bathymetry.points[-1][0]


def _both(s: Scene) -> bool:
    return s.boussinesq is not None and s.sph is not None


def _sph_backwards(s: Scene) -> bool:
    return s.sph is not None and isinstance(s.sph.x0, float) and not s.sph.x0 < s.sph.x1


def _bsq_backwards(s: Scene) -> bool:
    return s.boussinesq is not None and not _bsq_x0(s) < _bsq_x1(s)


def _not_simple(s: Scene) -> list[int]:
    from components.sph.geometry import polygon_self_intersects

    return [i for i, o in enumerate(s.obstacles) if polygon_self_intersects(o.polygon)]


def gauge_model(s: Scene, x: float) -> str | None:
    """Which model measures a gauge at x: 'sph' in the SPH domain (beyond the interface
    when coupled), 'wave' in the wave model's, None outside both (``run.split_gauges``
    assigns them the same way)."""
    sp, b = s.sph, s.boussinesq
    if sp is not None and isinstance(sp.x0, float) and sp.x0 <= x <= sp.x1 and (
            not _coupled(s) or x > sp.x0):
        return "sph"
    if b is not None and _bsq_x0(s) <= x <= _bsq_x1(s):
        return "wave"
    return None


def _gauges_outside(s: Scene) -> list[str]:
    return [f"{g.name!r} at x = {g.x!r}" for g in s.gauges if gauge_model(s, g.x) is None]


def _obstacles_outside(s: Scene) -> list[str]:
    if s.sph is None:
        return [f"obstacles[{i}]" for i in range(len(s.obstacles))]
    if not isinstance(s.sph.x0, float):
        return []
    return [f"obstacles[{i}] spans x = {min(q[0] for q in o.polygon)!r}.."
            f"{max(q[0] for q in o.polygon)!r}" for i, o in enumerate(s.obstacles)
            if min(q[0] for q in o.polygon) < s.sph.x0 or max(q[0] for q in o.polygon) > s.sph.x1]


# H/h above which a solitary (McCowan 1894: 0.78), regular or JONSWAP wave cannot exist at
# the depth it is generated in; the wave models report breaking but do not dissipate it
BREAKING_H_OVER_H = 0.78


def wave_source(s: Scene) -> tuple[float, float] | None:
    """(x, depth) of the wave model's source or crest: waves.x, or where
    ``config.read_settings`` places it when unset (None if it refuses the scene, which it
    then reports itself)."""
    if s.boussinesq is None or s.waves.kind not in ("regular", "solitary", "jonswap") \
            or s.waves.height is None:
        return None
    x = s.waves.x
    if x is None:
        from components.boussinesq.config import read_settings
        from components.boussinesq.errors import SceneError as BsqSceneError

        try:
            x = read_settings(s.resolved()).waves["x"]
        except (BsqSceneError, ValueError, ArithmeticError):
            return None
    from wavecouple.scene import depth_at

    return float(x), depth_at(s.bathymetry.points, float(x))


def _breaks(s: Scene) -> bool:
    src = None if s.waves.allow_breaking_input else wave_source(s)
    return src is not None and (src[1] <= 0 or s.waves.height / src[1] > BREAKING_H_OVER_H)


def _breaking_detail(s: Scene) -> str:
    x, h = wave_source(s)
    ratio = f"H/h = {s.waves.height / h:.3g}" if h > 0 else "no water"
    return (f"waves.height = {s.waves.height!r} m at x = {x:.6g} m, depth {h:.4g} m: "
            f"{ratio}")


RULES: tuple[Rule, ...] = (
    Rule("R-sph-x0-below-x1",
         ("sph.x0", "sph.x1"),
         _sph_backwards,
         "the SPH fluid domain runs from sph.x0 to sph.x1: sph.x0 must be below sph.x1",
         lambda s: f"sph.x0 = {s.sph.x0!r}, sph.x1 = {s.sph.x1!r}", gate=True),
    Rule("R-boussinesq-x0-below-x1",
         ("boussinesq.x0", "boussinesq.x1"),
         _bsq_backwards,
         "the wave model's domain runs from boussinesq.x0 to boussinesq.x1 (unset: the first "
         "and last bathymetry points): x0 must be below x1",
         lambda s: f"boussinesq.x0 = {_bsq_x0(s)!r}, boussinesq.x1 = {_bsq_x1(s)!r}",
         gate=True),
    Rule("R-obstacle-simple-polygon",
         ("obstacles",),
         lambda s: bool(_not_simple(s)),
         "an obstacle's polygon must be simple (edges that cross leave no inside to fill with "
         "walls)",
         lambda s: ", ".join(f"obstacles[{i}].polygon: self-intersecting polygon"
                             for i in _not_simple(s)), gate=True),
    Rule("R-coupling-needs-both-models",
         ("coupling.mode", "boussinesq", "sph"),
         lambda s: _coupled(s) and not _both(s),
         "coupling.mode != 'none' couples two models: the scene needs both a [boussinesq] and "
         "an [sph] table"),
    Rule("R-both-models-need-a-mode",
         ("coupling.mode", "boussinesq", "sph"),
         lambda s: not _coupled(s) and _both(s),
         "a scene with both [boussinesq] and [sph] must say how they are coupled "
         "(coupling.mode = one-way | two-way | implicit)"),
    Rule("R-coupled-end-needs-feedback",
         ("boussinesq.left", "boussinesq.right", "coupling.mode"),
         lambda s: s.boussinesq is not None and "coupled" in (s.boussinesq.left,
                                                             s.boussinesq.right)
         and s.coupling.mode not in ("two-way", "implicit"),
         "a 'coupled' wave-model end takes eta and u_alpha from SPH: it needs "
         "coupling.mode = 'two-way' or 'implicit'"),
    Rule("R-two-way-coupled-end",
         ("boussinesq.right", "coupling.mode"),
         lambda s: s.boussinesq is not None and s.coupling.mode in ("two-way", "implicit")
         and s.boussinesq.right != "coupled",
         "two-way and implicit coupling feed SPH's state back to the wave model: set "
         "boussinesq.right = 'coupled' (the end at the SPH buffer)"),
    Rule("R-open-left-needs-a-driver",
         ("sph.left", "coupling.mode"),
         lambda s: s.sph is not None and s.sph.left == "open" and not _coupled(s),
         "sph.left = 'open' is a driven buffer: it needs a driver (coupling.mode != 'none')"),
    Rule("R-coupled-sph-left-open",
         ("sph.left", "coupling.mode"),
         lambda s: s.sph is not None and _coupled(s) and s.sph.left != "open",
         "a coupled SPH domain is driven through its left buffer: set sph.left = 'open'"),
    Rule("R-usaw-needs-wendland",
         ("sph.walls", "sph.kernel"),
         lambda s: s.sph is not None and s.sph.walls == "usaw" and s.sph.kernel != "wendland_c2",
         "USAW gamma and grad gamma are integrated for the Wendland C2 kernel only"),
    Rule("R-wave-model-covers-buffer",
         ("boussinesq.x0", "boussinesq.x1", "sph.x0", "sph.buffer_layers", "sph.dr"),
         lambda s: _coupled(s) and _both(s) and (
             _bsq_x1(s) < interface_x(s) - 0.5 * _bsq_dx(s) or _bsq_x0(s) > buffer_start(s)),
         "the SPH buffer [sph.x0 - buffer_layers*dr, sph.x0] is driven by the wave model, so "
         "the wave model must cover it (boussinesq.x0 <= its start, boussinesq.x1 >= sph.x0)"),
    Rule("R-coupled-end-at-interface",
         ("boussinesq.x1", "sph.x0", "coupling.mode"),
         lambda s: s.coupling.mode in ("two-way", "implicit") and _both(s)
         and abs(_bsq_x1(s) - interface_x(s)) > 0.5 * _bsq_dx(s),
         "with feedback, the wave model's coupled end must sit at the interface "
         "(boussinesq.x1 = sph.x0), where SPH measures eta and u_alpha"),
    Rule("R-one-way-sponge-beyond-interface",
         ("boussinesq.sponge.right", "boussinesq.x1", "sph.x0"),
         lambda s: s.coupling.mode == "one-way" and _both(s) and s.boussinesq.right == "sponge"
         and s.boussinesq.sponge.right is not None
         and _bsq_x1(s) - s.boussinesq.sponge.right < interface_x(s) - 1e-6,
         "one-way: the wave model's right sponge must start beyond the interface (sph.x0), or "
         "it damps the very wave that drives SPH"),
    Rule("R-output-every-window",
         ("output.every", "boussinesq.dt"),
         lambda s: _coupled(s) and s.boussinesq is not None
         and s.output.every < s.boussinesq.dt * (1 - 1e-9),
         "output is written at exchange windows: output.every must be >= boussinesq.dt"),
    Rule("R-unique-gauges",
         ("gauges",),
         lambda s: len({g.name for g in s.gauges}) != len(s.gauges),
         "gauge names must be unique (they are the columns of gauges.csv)"),
    Rule("R-connect-addresses",
         ("coupling.connect",),
         lambda s: any(not a.startswith(("tcp://", "ipc://", "inproc://", "@"))
                       for a in s.coupling.connect.values()),
         "coupling.connect addresses are tcp://HOST:PORT, ipc:///PATH or @NAME (broker)"),
    Rule("R-detrend-longer-than-period",
         ("coupling.feedback_detrend", "waves.period"),
         lambda s: 0 < s.coupling.feedback_detrend and s.waves.period is not None
         and s.coupling.feedback_detrend < s.waves.period,
         "the mean removed from SPH's feedback is a low-pass of this time constant: shorter "
         "than a wave period it removes the wave itself (use a few periods, or 0 to keep "
         "the mean)"),
    Rule("R-unique-probes",
         ("probes",),
         lambda s: len({p.name for p in s.probes}) != len(s.probes),
         "probe names must be unique (they are the columns of probes.csv)"),
    Rule("R-wave-model-needs-gravity",
         ("scene.g", "boussinesq"),
         lambda s: s.boussinesq is not None and not s.scene.g > 0,
         "the wave model propagates gravity waves: scene.g must be > 0 in a scene with a "
         "[boussinesq] table (g = 0 is for body-force-driven SPH-only scenes)",
         gate=True),
    Rule("R-gauges-in-a-domain",
         ("gauges",),
         lambda s: bool(_gauges_outside(s)),
         "each gauge must lie in a modelled domain: the SPH domain [sph.x0, sph.x1] or the "
         "wave model's [boussinesq.x0, boussinesq.x1]",
         lambda s: "outside every modelled domain: " + ", ".join(_gauges_outside(s))),
    Rule("R-obstacles-in-sph",
         ("obstacles", "sph.x0", "sph.x1"),
         lambda s: bool(_obstacles_outside(s)),
         "obstacles are walls of the SPH domain: each polygon must lie within [sph.x0, sph.x1] "
         "(a scene with obstacles needs an [sph] table)",
         lambda s: ", ".join(_obstacles_outside(s))),
    Rule("R-probes-in-sph",
         ("probes", "sph"),
         lambda s: bool(s.probes) and (s.sph is None or any(
             not interface_x(s) <= p.x <= s.sph.x1 for p in s.probes)),
         "pressure probes are read from SPH: each probe's x must lie in the SPH domain "
         "[sph.x0, sph.x1] (a scene with probes needs an [sph] table)"),
)


def _toml(value: object) -> str:
    """A choice as a scene writes it: 'dummy', true."""
    return str(value).lower() if isinstance(value, bool) else repr(value)


def _model_key_rule(key: str, option: str, value: object) -> Rule:
    return Rule(f"R-model-key-{key}", (f"sph.{key}", f"sph.{option}"),
                lambda s: s.sph is not None and key in s.sph.model_fields_set
                and getattr(s.sph, option) != value,
                f"sph.{key} is read only with sph.{option} = {_toml(value)} (a plug-in model's "
                "key): select that model or remove the key (it would be ignored)")


def _ranks(s: Scene) -> int:
    return s.sph.ranks if s.sph is not None else 1


def _mpi_unsupported(s: Scene) -> list[str]:
    if _ranks(s) == 1:
        return []
    from components.sph.mpi.support import unsupported

    return unsupported(s.sph)


RULES += (
    Rule("R-sph-ranks-features",
         ("sph.ranks",),
         lambda s: bool(_mpi_unsupported(s)),
         "SPH on more than one MPI rank runs dummy walls and artificial viscosity, without "
         "periodic ends, in a flume long enough to cut between its buffers: set sph.ranks = 1 "
         "for the rest",
         lambda s: "; ".join(_mpi_unsupported(s))),
    Rule("R-sph-ranks-transport",
         ("sph.ranks", "coupling.transport", "coupling.connect"),
         lambda s: _ranks(s) > 1 and "sph" not in s.coupling.connect
         and s.coupling.transport not in ("ipc", "tcp"),
         "SPH on more than one MPI rank is started by the run as its own processes: it "
         "needs coupling.transport 'ipc' or 'tcp' (or coupling.connect.sph to a running "
         "MPI service)",
         lambda s: f"sph.ranks = {s.sph.ranks}, coupling.transport = "
                   f"{s.coupling.transport!r}"),
)

# one rule per model key of [sph] (components/sph/options.py: each field's needs)
RULES += tuple(_model_key_rule(k, *needs) for k, needs in SPHOptions.model_keys().items())
RULES += (Rule("R-gauge-in-water", ("gauges", "obstacles"),
               lambda s: any(_inside_surface_piercing_obstacle(s, g.x) for g in s.gauges),
               "a gauge measures the free surface, and inside an obstacle that pierces still "
               "water (its polygon spans z = 0 at the gauge's x) there is none: move the "
               "gauge into water"),
           Rule("R-wave-below-breaking",
                ("waves.height", "waves.x", "bathymetry.points", "waves.allow_breaking_input"),
                _breaks,
                f"a solitary, regular or JONSWAP wave higher than {BREAKING_H_OVER_H} times "
                "the depth at its source breaks at once, and the wave models do not "
                "dissipate breaking: lower waves.height, move waves.x to deeper water, or set "
                "waves.allow_breaking_input = true",
                _breaking_detail),)


@dataclass(frozen=True)
class ModeDefault:
    """``key`` takes ``value`` (or ``value(scene)``; None: not yet known) when
    coupling.mode is one of ``modes`` and the scene leaves the key out."""

    id: str
    modes: tuple[str, ...]
    key: str
    value: Any
    reason: str


def _still_water(s: Scene) -> list[FluidBox] | None:
    """[[sph.fluid]] box = [sph.x0, lowest bed point, sph.x1, 0]"""
    if not isinstance(s.sph.x0, float):
        return None                      # "auto": placed first (scene.resolve_auto_extent)
    z_bed = min(p[1] for p in s.bathymetry.points)
    return [FluidBox(box=(s.sph.x0, z_bed, s.sph.x1, 0.0))]


def _free_slip(s: Scene) -> str | None:
    """"free-slip" with artificial viscosity (laminar and k-epsilon keep no-slip)"""
    return "free-slip" if s.sph is not None and s.sph.viscosity == "artificial" else None


def _feedback_delay(s: Scene) -> float | None:
    """interface_column dr / 2 / c, c the linear phase speed at the interface"""
    # c at waves.period and the interface depth (sqrt(g h) without a period)
    if s.sph is None or not isinstance(s.sph.x0, float) or s.scene.g <= 0:
        return None                      # "auto": placed first (scene.resolve_auto_extent)
    from components.linear_waves import wavenumber
    from wavecouple.scene import depth_at

    h = depth_at(s.bathymetry.points, s.sph.x0)
    if not h > 0:
        return None
    if s.waves.period:
        w = 2 * math.pi / s.waves.period
        c = w / float(wavenumber(w, h, s.scene.g))
    else:
        c = math.sqrt(s.scene.g * h)
    return round(0.5 * s.sph.interface_column * s.sph.dr / c, 6)


MODE_DEFAULTS: tuple[ModeDefault, ...] = (
    ModeDefault("M-coupled-still-water", COUPLED_MODES, "sph.fluid", _still_water,
                "a coupled SPH domain starts full of still water, from the bed to z = 0 "
                "over [sph.x0, sph.x1]"),
    ModeDefault("M-coupled-free-slip", COUPLED_MODES, "sph.slip", _free_slip,
                "the wave model carries its waves without friction, and the artificial "
                "viscosity's shear is numerical (alpha h c0 / 8, ~2 000 times water's at dr = "
                "0.02 m): against no-slip walls it makes a boundary layer ~50 times water's "
                "that damps a standing wave 3.7 times faster than free-slip walls do "
                "(docs/results.md, \"Where the echo's amplitude goes\")"),
    ModeDefault("M-feedback-drive-at-centre", FEEDBACK_MODES, "sph.buffer_drive_at", "centre",
                "with feedback the wave model ends at the interface and its end node carries "
                "SPH's own returned state: asked there, the buffer's driving state would close "
                "a loop without lag, which grows unstable; asked at the buffer's centre it "
                "comes from the wave model's interior"),
    ModeDefault("M-two-way-feedback-delay", ("two-way",), "coupling.feedback_delay",
                _feedback_delay,
                "SPH measures its returned state interface_column dr / 2 inside the fluid, "
                "where the reflected wave passes that distance over c before it reaches the "
                "interface: fed back at least that much later, the echo's phase no longer "
                "rests on the 1.5-window hold of a long window (components/coupler/"
                "feedback.py)"),
    ModeDefault("M-coupled-no-ledger", COUPLED_MODES, "sph.buffer_flux_control", "none",
                "a coupled buffer passes the mass the fluid lets through: the wave model's "
                "flux knows nothing of SPH's far wall, so holding SPH to it (the ledger) pumps "
                "water into the domain"),
)


def apply_mode_defaults(scene: Scene) -> None:
    """Set each MODE_DEFAULTS key the scene leaves out, for its coupling mode."""
    for m in MODE_DEFAULTS:
        table, key = m.key.split(".")
        options = getattr(scene, table)
        if scene.coupling.mode not in m.modes or options is None \
                or key in options.model_fields_set:
            continue
        value = m.value(scene) if callable(m.value) else m.value
        if value is not None:
            setattr(options, key, value)


def _component_checks(scene: Scene) -> list[str]:
    """Physics checks of each component for the tables the scene has."""
    data = scene.resolved()
    problems: list[str] = []
    if scene.boussinesq is not None:
        from components.boussinesq.config import read_settings
        from components.boussinesq.errors import SceneError as BsqSceneError

        try:
            read_settings(data)
        except BsqSceneError as e:
            problems += list(getattr(e, "problems", [str(e)]))
        except (ValueError, ArithmeticError) as e:   # e.g. the dispersion relation at T ~ 0
            problems.append(f"waves / boussinesq: the wave model cannot set this scene up: "
                            f"{e}")
    if scene.sph is not None:
        from components.sph.params import check_scene as sph_check

        problems += sph_check(data)
    return problems


def validate_before_placing(scene: Scene) -> list[str]:
    """With ``sph.x0 = 'auto'``: the gate rules and the budget of the wave model, whose
    pre-run places the interface (``scene.resolve_auto_extent``)."""
    from wavecouple import budget

    return [r.message(scene) for r in RULES if r.gate and r.broken(scene)] or \
        budget.problems(scene)


def validate(scene: Scene, components: bool = True) -> list[str]:
    """Every gate rule violation alone; else the resource budget's refusals
    (``wavecouple.budget``, before anything that could allocate a grid or particles), then
    every other rule violation, then the components' physics problems."""
    from wavecouple import budget

    gates = [r.message(scene) for r in RULES if r.gate and r.broken(scene)]
    if gates:
        return gates
    out = budget.problems(scene)
    if out:
        return out
    out = [r.message(scene) for r in RULES if not r.gate and r.broken(scene)]
    if components and not out:
        out += _component_checks(scene)
    return out


def warnings(scene: Scene) -> list[str]:
    """Valid but doubtful settings (e.g. waves outside a model's range, a run expected to
    take more than an hour), to print, not fail."""
    from wavecouple import budget

    out: list[str] = budget.warnings(scene)
    if scene.boussinesq is not None:
        from components.boussinesq.config import read_settings

        out += list(read_settings(scene.resolved()).warnings)
    if scene.sph is not None:
        from components.sph.params import warn_scene

        out += warn_scene(scene.resolved())
    return out
