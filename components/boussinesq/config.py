"""The wave component's settings, read from a resolved scene, with every check at once.

Reads [scene] g, duration; [bathymetry] points; [waves]; [boussinesq]; [[gauges]]. The
[waves] and [boussinesq] keys (defaults, bounds, meaning) are ``options.WavesOptions`` and
``options.BoussinesqOptions`` (docs/scenes.md lists them); an unknown key is an error that
names it. ``read_settings`` derives what a key left unset stands for (domain ends, sponge
widths and strength, the source position and ramp) and checks what the bounds cannot say
(resolution, depth, sponges, each model's time-step limit).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydantic import ConfigDict

from components.options import (
    Bathymetry,
    Gauge,
    Options,
    OptionsError,
    SolverClock,
    validated_all,
)

from .dispersion import DAMPING_DT_MAX, wavenumber
from .errors import SceneError
from .grid import Coupled, End, Grid, Sponge, Wall, bed_depth, make_grid
from .options import BoussinesqOptions, WavesOptions
from .waves import solitary_length

MIN_POINTS_PER_WAVELENGTH = 10.0
SPONGE_DEFAULT_WAVELENGTHS = 1.5


@dataclass(frozen=True)
class Settings:
    """The validated [boussinesq] options and what ``read_settings`` derives from the scene:
    the grid, the waves (with their source position and ramp), the sponge strength."""

    options: BoussinesqOptions
    grid: Grid
    bathymetry: np.ndarray
    waves: dict
    sponge_strength: float
    gauges: list[tuple[str, float]]
    duration: float
    design_period: float | None   # period of the generated or peak wave
    warnings: list[str] = field(default_factory=list)

    @property
    def model(self) -> str:
        return self.options.model

    @property
    def dt(self) -> float:
        return self.options.dt


class WaveInputs(Options):
    """The tables besides [boussinesq] the wave model reads from a resolved scene (others
    ignored)."""

    model_config = ConfigDict(extra="ignore")

    scene: SolverClock = SolverClock()
    bathymetry: Bathymetry
    waves: WavesOptions = WavesOptions()
    gauges: list[Gauge] = []


def _end(kind: str, width: float | None, side: str, default_width: float,
         problems: list[str]) -> End:
    if kind == "wall":
        return Wall()
    if kind == "coupled":
        return Coupled()
    w = default_width if width is None else float(width)
    if not w > 0:
        problems.append(f"boussinesq.{side} = 'sponge' needs boussinesq.sponge.{side} > 0 (m), "
                        f"got {w}")
        w = default_width
    return Sponge(w)


def design_wavelength(waves: dict, h: float, g: float) -> float | None:
    if waves["kind"] in ("regular", "jonswap") and waves["period"]:
        return 2 * np.pi / wavenumber(2 * np.pi / waves["period"], h, g, "airy")
    return None


def read_settings(scene: dict, options: type[BoussinesqOptions] = BoussinesqOptions
                  ) -> Settings:
    """Validate, derive and check; raises SceneError listing every problem:

    1. the tables validated with the options models (``options``: [boussinesq]);
    2. the domain and its depth (h > 0 everywhere);
    3. the ends (sponge widths from the design wavelength where unset) and the grid;
    4. the waves (source position and ramp where unset; resolution, range warnings);
    5. the sponge strength, the sponges' extent, the chosen model's own limits.
    """
    problems: list[str] = []
    warnings: list[str] = []
    b, inputs = _validated(scene, options)
    g = inputs.scene.g
    w = inputs.waves.model_dump()
    pts = np.asarray(inputs.bathymetry.points, dtype=float)
    x0, x1, h_mean = _domain(b, pts)
    L_design = design_wavelength(w, h_mean, g)
    left, right, grid = _ends_and_grid(b, pts, x0, x1, L_design, g, problems)
    design_period = w["period"] if w["kind"] in ("regular", "jonswap") else None
    _check_waves(w, grid, b.model, problems, warnings)
    strength = _sponge_strength(b.sponge_strength, b.dt, design_period, h_mean, g, problems)
    _check_ends(left, right, x1 - x0, grid.dx, L_design, problems, warnings)
    if problems:
        raise SceneError(problems)
    settings = Settings(options=b, grid=grid, bathymetry=pts, waves=w,
                        sponge_strength=float(strength),
                        gauges=[(gd.name, gd.x) for gd in inputs.gauges],
                        duration=inputs.scene.duration, design_period=design_period,
                        warnings=warnings)
    problems = model_problems(settings)
    if problems:
        raise SceneError(problems)
    return settings


def _validated(scene: dict, options: type[BoussinesqOptions]
               ) -> tuple[BoussinesqOptions, WaveInputs]:
    """Step 1: the [boussinesq] table and the shared wave inputs, through their models."""
    try:
        return validated_all((options, scene.get("boussinesq"), "boussinesq"),
                             (WaveInputs, scene, ""))
    except OptionsError as e:
        raise SceneError(e.problems) from None


def _domain(b: BoussinesqOptions, pts: np.ndarray) -> tuple[float, float, float]:
    """Step 2: x0 < x1 (the bathymetry's ends where unset) and h > 0 on the grid's nodes;
    returns x0, x1 and the mean depth."""
    x0 = float(pts[0, 0] if b.x0 is None else b.x0)
    x1 = float(pts[-1, 0] if b.x1 is None else b.x1)
    if not x1 > x0:
        raise SceneError([f"boussinesq.x1 = {x1} must exceed boussinesq.x0 = {x0}"])
    xs = np.linspace(x0, x1, b.nx)
    h = bed_depth(pts, xs)
    if h.min() <= 0:
        bad = xs[h <= 0]
        raise SceneError([
            f"negative or zero still-water depth: h = {h.min():.4g} m at x = "
            f"{xs[np.argmin(h)]:.4g} m (dry from x = {bad.min():.4g} to "
            f"{bad.max():.4g} m); the wave model needs h > 0 over boussinesq.x0..x1 "
            "(no wetting and drying): move the domain end offshore"])
    return x0, x1, float(h.mean())


def _ends_and_grid(b: BoussinesqOptions, pts: np.ndarray, x0: float, x1: float,
                   L_design: float | None, g: float, problems: list[str]
                   ) -> tuple[End, End, Grid]:
    """Step 3: the two ends (sponge widths of SPONGE_DEFAULT_WAVELENGTHS design wavelengths
    where unset, a tenth of the domain without a design wave) and the grid."""
    default_width = SPONGE_DEFAULT_WAVELENGTHS * L_design if L_design else 0.1 * (x1 - x0)
    left = _end(b.left, b.sponge.left, "left", default_width, problems)
    right = _end(b.right, b.sponge.right, "right", default_width, problems)
    return left, right, make_grid(x0, x1, b.nx, pts, left, right, g)


def _sponge_strength(strength: float | None, dt: float, design_period: float | None,
                     h_mean: float, g: float, problems: list[str]) -> float:
    """Step 5a: the sponge strength (twice the design frequency where unset, sqrt(g / h)
    without a design period, at most half the stable damping), stable at this dt."""
    if strength is None:
        omega_ref = (2 * np.pi / design_period if design_period else np.sqrt(g / h_mean))
        strength = min(2.0 * omega_ref, 0.5 * DAMPING_DT_MAX / dt)
    if strength * dt > DAMPING_DT_MAX:
        problems.append(f"boussinesq.sponge_strength * dt = {strength * dt:.3g} > "
                        f"{DAMPING_DT_MAX}: the sponge would be unstable; lower it")
    return strength


def _check_ends(left: End, right: End, length: float, dx: float, L_design: float | None,
                problems: list[str], warnings: list[str]) -> None:
    """Step 5b: a sponge covers less than half the domain (and warns below one design
    wavelength); a coupled end warns below 20 points per design wavelength."""
    for side, end in (("left", left), ("right", right)):
        if isinstance(end, Sponge):
            if end.width >= 0.5 * length:
                problems.append(f"boussinesq.sponge.{side} = {end.width} m covers half the domain")
            if L_design and end.width < L_design:
                warnings.append(f"{side} sponge ({end.width:.3g} m) is shorter than one "
                                f"wavelength ({L_design:.3g} m): expect reflection")
    if L_design and "coupled" in (left.kind, right.kind) and L_design / dx < 20:
        warnings.append(f"a coupled end radiates the design wave with < 2 % reflection only "
                        f"above ~20 points per wavelength (here {L_design / dx:.0f}; 5 % "
                        "at 15) until a state is imposed on it")


def model_problems(s: Settings) -> list[str]:
    """The chosen model's own limits (time step, what the analytic model cannot do)."""
    from .simulation import MODELS  # late: simulation imports this module

    cls = MODELS[s.model]
    if s.model == "linear":
        return cls.check(s)
    return cls.check(s.grid, s.dt / (s.options.substeps or cls.default_substeps(s.grid, s.dt)))


def _check_waves(w: dict, grid: Grid, model: str, problems: list[str],
                 warnings: list[str]) -> None:
    kind = w["kind"]
    if kind == "none":
        return
    if not (w["height"] and w["height"] > 0):
        problems.append(f"waves.height must be > 0 for waves.kind = {kind!r}")
        return
    if kind in ("regular", "jonswap") and not (w["period"] and w["period"] > 0):
        problems.append(f"waves.period must be > 0 for waves.kind = {kind!r}")
        return
    x0, x1 = grid.x[0], grid.x[-1]
    if w["x"] is None:
        lw = grid.left.width if isinstance(grid.left, Sponge) else 0.0
        w["x"] = {"solitary": x0 + 0.25 * (x1 - x0), "dam_break": 0.5 * (x0 + x1)}.get(
            kind, x0 + lw + 0.1 * (x1 - x0))
    xw = float(w["x"])
    if not x0 < xw < x1:
        problems.append(f"waves.x = {xw} lies outside the wave model's domain [{x0}, {x1}]")
        return
    h_s = float(bed_depth(np.column_stack([grid.x, -grid.h]), np.array([xw]))[0])
    g = grid.g
    H = float(w["height"])
    if kind in ("regular", "jonswap"):
        for side, end, edge in (("left", grid.left, x0), ("right", grid.right, x1)):
            if isinstance(end, Sponge) and abs(xw - edge) < end.width:
                problems.append(f"waves.x = {xw} lies inside the {side} sponge "
                                f"({end.width} m from x = {edge})")
        T = float(w["period"])
        k = wavenumber(2 * np.pi / T, h_s, g, "airy")
        L = 2 * np.pi / k
        L_min = 2 * np.pi / wavenumber(2 * np.pi / T, float(grid.h.min()), g, "airy")
        ppw = L_min / grid.dx
        if model != "linear" and ppw < MIN_POINTS_PER_WAVELENGTH:
            need = int(np.ceil((x1 - x0) * MIN_POINTS_PER_WAVELENGTH / L_min)) + 1
            problems.append(f"grid too coarse for the wave: {ppw:.1f} points per wavelength "
                            f"(L = {L_min:.4g} m for T = {T} s at depth {grid.h.min():.3g} m, "
                            f"dx = {grid.dx:.4g} m); need >= {MIN_POINTS_PER_WAVELENGTH:.0f}: "
                            f"use boussinesq.nx >= {need}")
        if k * h_s > np.pi and model in ("nwogu", "fnl"):
            warnings.append(f"kh = {k * h_s:.2f} at the source exceeds pi: beyond Nwogu's "
                            "range of validity (phase-speed error > 1 %)")
        miche = 0.142 * np.tanh(k * h_s)
        if kind == "regular" and H / L > miche:
            warnings.append(f"H/L = {H / L:.3f} exceeds the Miche limit 0.142 tanh(kh) = "
                            f"{miche:.3f}: such a regular wave cannot exist (it breaks)")
        if w["ramp"] is None:
            w["ramp"] = 3.0 * T
    if kind == "solitary":
        ppw = solitary_length(H, h_s) / grid.dx
        if model != "linear" and ppw < MIN_POINTS_PER_WAVELENGTH:
            problems.append(f"grid too coarse for the solitary wave: {ppw:.1f} points over its "
                            f"length (need >= {MIN_POINTS_PER_WAVELENGTH:.0f}); raise "
                            "boussinesq.nx")
    if kind in ("solitary", "regular") and H / h_s > 0.78:
        warnings.append(f"H/h = {H / h_s:.2f} at x = {xw} exceeds 0.78: the wave breaks")


def params_from_scene(scene: dict) -> Settings:
    """The component's settings from a resolved scene; ValueError (SceneError) naming each
    offending key."""
    return read_settings(scene)


def check_scene(scene: dict, warnings: bool = True) -> list[str]:
    """Every problem the wave component finds in the scene (the time-step limit of the
    chosen model included), then, with ``warnings``, every caution prefixed 'warning: '
    (kh beyond Nwogu's range, a Miche-steep or breaking wave, short sponges)."""
    try:
        s = read_settings(scene)
    except SceneError as e:
        return list(e.problems)
    return [f"warning: {w}" for w in s.warnings] if warnings else []
