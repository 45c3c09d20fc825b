"""Scene files (TOML; docs/scenes.md documents every key): the schema, loading, overrides.

The schema is composed here from the components' options models, each the one home of its
keys (default, bounds or choices, unit, meaning): [waves] and [boussinesq] from
``components/boussinesq/options.py``, [sph] from ``components/sph/options.py``, the shared
tables from ``components/options.py``; [coupling], [[probes]] and [output] are the run's
and live below. Every choice is a Literal with its spellings, so an error names the key and
the allowed values; an unknown key is an error that names it (typos must not pass
silently). Rules *between* options, and the defaults that depend on the coupling mode
(``MODE_DEFAULTS``), live in :mod:`wavecouple.scene_rules`; physics checks of each
component (grid resolution, stability, geometry) come from the component's own
``check_scene``.
"""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import Any, Literal

import numpy as np
from pydantic import ValidationError, field_validator

from components.boussinesq.options import BoussinesqOptions, WavesOptions
from components.options import (
    NAME_PATTERN,
    Bathymetry,
    Gauge,
    Obstacle,
    Options,
    SceneTable,
    option,
    problems,
)
from components.sph.options import SPHOptions
from wavecouple import scene_rules


class SceneError(ValueError):
    """A scene is invalid; ``problems`` lists every violation (key: what was expected)."""

    def __init__(self, problems: list[str], source: str = "scene"):
        self.problems, self.source = problems, source
        super().__init__(f"{source}: {len(problems)} problem(s):\n  - " + "\n  - ".join(problems))


def depth_at(points: list, x: float) -> float:
    """Still-water depth at x from bathymetry points (linear between them, flat beyond)."""
    p = np.asarray(points, dtype=float)
    return float(-np.interp(x, p[:, 0], p[:, 1]))


class Coupling(Options):
    """[coupling]: how the two models exchange data (docs/coupling.md); read by the run
    driver. `wavecouple run --transport`, `--connect` and `--broker` override transport,
    connect and broker."""

    mode: Literal["one-way", "two-way", "implicit", "none"] = option(
        "none", "'one-way': the wave model drives SPH's buffer (Kassiotis et al. 2011, "
        "Algorithm 2); 'two-way': SPH's state at the interface is fed back to the wave model "
        "each window; 'implicit': fixed-point iterations per window with Aitken relaxation; "
        "'none': a single model")
    transport: Literal["library", "inproc", "ipc", "tcp"] = option(
        "ipc", "how the services are reached: in-process call, ZeroMQ inproc, ipc or tcp "
        "(docs/protocol.md)")
    connect: dict[str, str] = option(
        {}, "{ wave = ADDR, sph = ADDR }: use running services instead of spawning them; ADDR "
        "is tcp://HOST:PORT, ipc:///PATH or @NAME, looked up in the broker (docs/cluster.md)")
    broker: str | None = option(None, "registry address that resolves @NAME connects")
    tolerance: float = option(
        1e-3, "implicit: relative interface residual at which a window's iterations stop", gt=0)
    max_iterations: int = option(
        5, "implicit: iterations per window (an unconverged window is accepted and counted)",
        ge=1)
    relaxation: float = option(0.5, "implicit: initial Aitken relaxation factor omega", gt=0,
                               le=1)
    pipeline: bool = option(
        True, "one-way: advance the wave model one window ahead, in parallel with SPH")
    feedback: Literal["characteristic", "state"] = option(
        "characteristic", "two-way/implicit: what the wave model's coupled end takes from "
        "SPH: the incoming characteristic of its state (absorbing-generating end) or the state "
        "itself as Dirichlet eta and u_alpha (components/coupler/feedback.py)")
    feedback_detrend: float = option(
        0.0, "two-way/implicit: time constant of the low-pass mean of SPH's returned state "
        "removed before feedback (SPH's mean-level drift); 0: keep it", "s", ge=0)
    feedback_delay: float = option(
        0.0, "two-way: the wave model's coupled end at a window's end t gets SPH's returned "
        "state of t - feedback_delay (interpolated between window samples; the explicit "
        "exchange already holds it 1.5 windows, a smaller delay adds nothing); it takes back "
        "the lead SPH's state has from being driven at the buffer's centre and measured "
        "inside the fluid (one-way and implicit do not read it)", "s", ge=0)
    checkpoint_every: int = option(
        0, "exchange windows between checkpoints (wavecouple run --restart resumes from the "
        "last); 0: never", ge=0)
    sph_start_tolerance: float = option(
        1e-3, "coupled modes: SPH is not stepped while the wave model's driving profile at "
        "the buffer stays still water, |eta| below this fraction of waves.height (of the depth "
        "without one) and |u|, |w| below it times sqrt(g h) at the interface; it starts at "
        "the first window that moves (0: step from t = 0)", ge=0, le=0.1)
    wave_target: str = option("components.boussinesq.service:BoussinesqService",
                              "the wave-model service class (module:Class)")
    sph_target: str = option("components.sph.service:SPHService",
                             "the particle-model service class (module:Class)")

    @field_validator("connect")
    @classmethod
    def _names(cls, v: dict[str, str]) -> dict[str, str]:
        bad = sorted(set(v) - {"wave", "sph"})
        if bad:
            raise ValueError(f"unknown component {bad}: expected 'wave' and/or 'sph'")
        return v


class Probe(Options):
    """[[probes]]: a pressure probe (the force/pressure measure of a structure)."""

    name: str = option(..., "column name in probes.csv; unique", pattern=NAME_PATTERN)
    x: float = option(..., "x of the point in the SPH domain [sph.x0, sph.x1] where the "
                      "pressure (Pa) is interpolated each exchange window", "m")
    z: float = option(..., "z of that point", "m")


class Output(Options):
    """[output]: what a run writes (the files are listed in wavecouple/outputs.py)."""

    every: float = option(
        0.1, "time between field and particle snapshots; coupled, at least boussinesq.dt "
        "(output is written at exchange windows); in an SPH-only scene also the exchange "
        "window", "s", gt=0)
    vtu: bool = option(True, "write the SPH particle snapshots (sph/fluid.pvd, "
                       "sph/fluid_NNNNN.vtu; the wall particles sph/walls.pvd)")
    netcdf: bool = option(True, "write the wave model's fields (boussinesq.nc)")
    precision: Literal["float32", "float64"] = option(
        "float32", "floating-point type of the particle files' points and arrays")


class Scene(Options):
    """A scene file: the case, the bed, the waves, the models that run, their coupling and
    what to write. Which models run follows from the tables present."""

    scene: SceneTable
    bathymetry: Bathymetry
    waves: WavesOptions = WavesOptions()
    boussinesq: BoussinesqOptions | None = None
    sph: SPHOptions | None = None
    coupling: Coupling = Coupling()
    obstacles: list[Obstacle] = []
    gauges: list[Gauge] = []
    probes: list[Probe] = []
    output: Output = Output()

    def resolved(self, for_other_mode: bool = False) -> dict[str, Any]:
        """Every parameter the run uses, defaults included, as plain data (the services'
        setup, scene.resolved.toml); keys left unset stand for a value the component
        derives, and model keys of a model not selected are left out. ``for_other_mode``:
        the base of a copy with another coupling.mode (study variants), without the keys
        ``MODE_DEFAULTS`` sets that this scene leaves at their plain default, so that the
        copy's mode sets them."""
        data = self.model_dump(exclude_none=True)
        if self.sph is not None:
            data["sph"] = {k: v for k, v in data["sph"].items() if self.sph.reads(k)}
        if for_other_mode:
            for m in scene_rules.MODE_DEFAULTS:
                table, key = m.key.split(".")
                if getattr(self, table) is not None and \
                        key not in getattr(self, table).model_fields_set:
                    data[table].pop(key, None)
        return data


def parse(data: dict, source: str = "scene") -> Scene:
    """Validate plain data against the schema, then set the coupling mode's defaults
    (``scene_rules.MODE_DEFAULTS``); SceneError lists every problem."""
    try:
        scene = Scene.model_validate(data)
    except ValidationError as e:
        raise SceneError(problems(e), source) from None
    scene_rules.apply_mode_defaults(scene)
    return scene


def _coerce(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text                                   # a bare word: a string


def apply_overrides(data: dict, overrides: list[str]) -> dict:
    """``--set key.sub=value`` (value in TOML syntax; bare words are strings)."""
    out = copy.deepcopy(data)
    for item in overrides:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SceneError([f"--set {item!r}: expected KEY.SUB=VALUE"], "command line")
        node = out
        parts = key.strip().split(".")
        for p in parts[:-1]:
            nxt = node.setdefault(p, {})
            if not isinstance(nxt, dict):
                raise SceneError([f"--set {item!r}: {p!r} is not a table"], "command line")
            node = nxt
        node[parts[-1]] = _coerce(value.strip())
    return out


def load(path: str | Path, overrides: list[str] | None = None) -> Scene:
    """Read, override, validate the schema and the rules; SceneError lists every problem."""
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise SceneError([f"no such scene file: {p}"], str(p)) from None
    except UnicodeDecodeError as e:
        raise SceneError([f"not UTF-8 text ({e.reason} at byte {e.start})"], str(p)) from None
    except OSError as e:
        raise SceneError([f"cannot read the scene file: {e.strerror or e}"], str(p)) from None
    except tomllib.TOMLDecodeError as e:
        raise SceneError([f"not valid TOML: {e}"], str(p)) from None
    return load_data(raw, overrides, str(p))


def load_data(raw: dict, overrides: list[str] | None = None, source: str = "scene") -> Scene:
    """``load`` of a scene file's data: override, validate the schema, the rules, the
    budget and the components' checks; SceneError lists every problem."""
    scene = parse(apply_overrides(raw, overrides or []), source)
    if scene.sph is not None and scene.sph.x0 == "auto":
        broken = scene_rules.validate_before_placing(scene)   # the plan runs the wave model
        if broken:
            raise SceneError(broken, source)
        scene = resolve_auto_extent(scene, source)
    broken = scene_rules.validate(scene)
    if broken:
        raise SceneError(broken, source)
    return scene


def resolve_auto_extent(scene: Scene, source: str = "scene") -> Scene:
    """``sph.x0 = "auto"``: place the interface by the plan (a wave-model pre-run)."""
    from wavecouple.study.plan import make_plan
    from wavecouple.study.variants import coupled

    if scene.boussinesq is None or scene.coupling.mode == "none":
        raise SceneError(["sph.x0 = 'auto' places a coupling interface: it needs a "
                          "[boussinesq] table and coupling.mode != 'none'"], source)
    probe = scene.model_copy(deep=True)
    probe.sph.x0 = scene.sph.x1 - 10 * scene.sph.dr          # placeholder for the pre-run
    plan = make_plan(probe)
    v = coupled(probe, scene.coupling.mode, plan.interface_x, scene.sph.dr,
                scene.scene.name)
    return parse(v.scene, source)


def to_toml(data: dict) -> str:
    """Write plain scene data as TOML (tables, arrays of tables, inline values)."""
    lines: list[str] = []

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float)):
            return repr(v)
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, dict):
            return "{ " + ", ".join(f"{k} = {value(x)}" for k, x in v.items()) + " }"
        raise TypeError(f"cannot write {type(v).__name__} to TOML")

    def table(name: str, d: dict) -> None:
        simple = {k: v for k, v in d.items() if not (isinstance(v, list) and v and
                                                     all(isinstance(x, dict) for x in v))}
        lines.append(f"[{name}]")
        lines.extend(f"{k} = {value(v)}" for k, v in simple.items())
        lines.append("")
        for k, v in d.items():
            if k not in simple:
                for item in v:
                    lines.append(f"[[{name}.{k}]]")
                    lines.extend(f"{kk} = {value(vv)}" for kk, vv in item.items())
                    lines.append("")

    for name, d in data.items():
        if isinstance(d, dict):
            table(name, d)
        elif isinstance(d, list):
            for item in d:
                lines.append(f"[[{name}]]")
                lines.extend(f"{k} = {value(v)}" for k, v in item.items())
                lines.append("")
    return "\n".join(lines)
