"""The one table of rules between scene options, each with the keys it touches and why.

``validate(scene)`` returns every violation at once, then each component's own physics
checks (grid resolution, stability, geometry) for the tables the scene has. GPUSPH keeps
such rules in one expression with the reasons as comments; here the reason is the message.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from wavecouple.scene import Scene


@dataclass(frozen=True)
class Rule:
    keys: tuple[str, ...]
    broken: Callable[[Scene], bool]
    reason: str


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


RULES: tuple[Rule, ...] = (
    Rule(("coupling.mode", "boussinesq", "sph"),
         lambda s: _coupled(s) and not _both(s),
         "coupling.mode != 'none' couples two models: the scene needs both a [boussinesq] and "
         "an [sph] table"),
    Rule(("coupling.mode", "boussinesq", "sph"),
         lambda s: not _coupled(s) and _both(s),
         "a scene with both [boussinesq] and [sph] must say how they are coupled "
         "(coupling.mode = one-way | two-way | implicit)"),
    Rule(("boussinesq.left", "boussinesq.right", "coupling.mode"),
         lambda s: s.boussinesq is not None and "coupled" in (s.boussinesq.left,
                                                             s.boussinesq.right)
         and s.coupling.mode not in ("two-way", "implicit"),
         "a 'coupled' wave-model end takes eta and u_alpha from SPH: it needs "
         "coupling.mode = 'two-way' or 'implicit'"),
    Rule(("boussinesq.right", "coupling.mode"),
         lambda s: s.boussinesq is not None and s.coupling.mode in ("two-way", "implicit")
         and s.boussinesq.right != "coupled",
         "two-way and implicit coupling feed SPH's state back to the wave model: set "
         "boussinesq.right = 'coupled' (the end at the SPH buffer)"),
    Rule(("sph.left", "coupling.mode"),
         lambda s: s.sph is not None and s.sph.left == "open" and not _coupled(s),
         "sph.left = 'open' is a driven buffer: it needs a driver (coupling.mode != 'none')"),
    Rule(("sph.left", "coupling.mode"),
         lambda s: s.sph is not None and _coupled(s) and s.sph.left != "open",
         "a coupled SPH domain is driven through its left buffer: set sph.left = 'open'"),
    Rule(("sph.walls", "sph.kernel"),
         lambda s: s.sph is not None and s.sph.walls == "usaw" and s.sph.kernel != "wendland_c2",
         "USAW gamma and grad gamma are integrated for the Wendland C2 kernel only"),
    Rule(("boussinesq.x0", "boussinesq.x1", "sph.x0", "sph.buffer_layers", "sph.dr"),
         lambda s: _coupled(s) and _both(s) and (
             _bsq_x1(s) < interface_x(s) - 0.5 * _bsq_dx(s) or _bsq_x0(s) > buffer_start(s)),
         "the SPH buffer [sph.x0 - buffer_layers*dr, sph.x0] is driven by the wave model, so "
         "the wave model must cover it (boussinesq.x0 <= its start, boussinesq.x1 >= sph.x0)"),
    Rule(("boussinesq.x1", "sph.x0", "coupling.mode"),
         lambda s: s.coupling.mode in ("two-way", "implicit") and _both(s)
         and abs(_bsq_x1(s) - interface_x(s)) > 0.5 * _bsq_dx(s),
         "with feedback, the wave model's coupled end must sit at the interface "
         "(boussinesq.x1 = sph.x0), where SPH measures eta and u_alpha"),
    Rule(("boussinesq.sponge.right", "boussinesq.x1", "sph.x0"),
         lambda s: s.coupling.mode == "one-way" and _both(s) and s.boussinesq.right == "sponge"
         and s.boussinesq.sponge.right is not None
         and _bsq_x1(s) - s.boussinesq.sponge.right < interface_x(s) - 1e-6,
         "one-way: the wave model's right sponge must start beyond the interface (sph.x0), or "
         "it damps the very wave that drives SPH"),
    Rule(("output.every", "boussinesq.dt"),
         lambda s: _coupled(s) and s.boussinesq is not None
         and s.output.every < s.boussinesq.dt * (1 - 1e-9),
         "output is written at exchange windows: output.every must be >= boussinesq.dt"),
    Rule(("gauges",),
         lambda s: len({g.name for g in s.gauges}) != len(s.gauges),
         "gauge names must be unique (they are the columns of gauges.csv)"),
    Rule(("coupling.connect",),
         lambda s: any(not a.startswith(("tcp://", "ipc://", "inproc://", "@"))
                       for a in s.coupling.connect.values()),
         "coupling.connect addresses are tcp://HOST:PORT, ipc:///PATH or @NAME (broker)"),
    Rule(("coupling.feedback_detrend", "waves.period"),
         lambda s: 0 < s.coupling.feedback_detrend and s.waves.period is not None
         and s.coupling.feedback_detrend < s.waves.period,
         "the mean removed from SPH's feedback is a low-pass of this time constant: shorter "
         "than a wave period it removes the wave itself (use a few periods, or 0 to keep "
         "the mean)"),
    Rule(("probes",),
         lambda s: len({p.name for p in s.probes}) != len(s.probes),
         "probe names must be unique (they are the columns of probes.csv)"),
    Rule(("probes", "sph"),
         lambda s: bool(s.probes) and (s.sph is None or any(
             not interface_x(s) <= p.x <= s.sph.x1 for p in s.probes)),
         "pressure probes are read from SPH: each probe's x must lie in the SPH domain "
         "[sph.x0, sph.x1] (a scene with probes needs an [sph] table)"),
)


# [sph] keys read only by one plug-in model (a rule below for each)
USAW_KEYS = ("usaw_max_segments", "usaw_wall_dmin", "usaw_continuity_wall")
KEPS_KEYS = ("k_init", "eps_init", "wall_roughness", "k_min", "eps_min")


def _model_key_rule(key: str, option: str, value: str, model: str) -> Rule:
    return Rule((f"sph.{key}", f"sph.{option}"),
                lambda s: s.sph is not None and getattr(s.sph, key) is not None
                and getattr(s.sph, option) != value,
                f"sph.{key} sets the {model} model, which runs only with sph.{option} = "
                f"{value!r}: select it or remove the key (it would be ignored)")


RULES += tuple(_model_key_rule(k, "walls", "usaw", "USAW wall") for k in USAW_KEYS)
RULES += tuple(_model_key_rule(k, "viscosity", "k-epsilon", "k-epsilon") for k in KEPS_KEYS)
RULES += (_model_key_rule("wall_contact_range", "walls", "dummy", "dummy wall"),)
RULES += (Rule(("gauges", "obstacles"),
                lambda s: any(_inside_surface_piercing_obstacle(s, g.x) for g in s.gauges),
                "a gauge measures the free surface, and inside an obstacle that pierces still "
                "water (its polygon spans z = 0 at the gauge's x) there is none: move the "
                "gauge into water"),)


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
    if scene.sph is not None:
        from components.sph.params import check_scene as sph_check

        problems += sph_check(data)
    return problems


def validate(scene: Scene, components: bool = True) -> list[str]:
    """Every rule violation, then the components' physics problems."""
    out = [f"{' / '.join(r.keys)}: {r.reason}" for r in RULES if r.broken(scene)]
    if components and not out:
        out += _component_checks(scene)
    return out


def warnings(scene: Scene) -> list[str]:
    """Valid but doubtful settings (e.g. waves outside a model's range), to print, not fail."""
    out: list[str] = []
    if scene.boussinesq is not None:
        from components.boussinesq.config import read_settings

        out += list(read_settings(scene.resolved()).warnings)
    if scene.sph is not None:
        from components.sph.params import warn_scene

        out += warn_scene(scene.resolved())
    return out
