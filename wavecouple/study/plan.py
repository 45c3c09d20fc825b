"""`wavecouple plan SCENE`: put SPH only where the wave model stops being valid.

A cheap wave-model-only pre-run over the flume (up to where the water gets too shallow
for it: no wetting and drying) finds where the model leaves its range of validity:
- breaking onset (the model's Kennedy et al. 2000 eta_t criterion or H/h), the pre-run's
  wave height reaching 0.78 h, the same by linear shoaling of the height measured where
  the bed starts to rise (the wave model stops at its first breaking wave), and generated
  waves steeper than the Miche limit (deep-water breaking, which no depth criterion sees);
- steep bathymetry (slope beyond ``max_slope``: Boussinesq models assume a mild slope);
- obstacles (the wave model cannot represent a structure);
- the shallow end of the pre-run, or the wall that ends the SPH domain.
The interface goes seaward of the first of these by a margin that depends on why the model
fails there:
- a wave-scale limit (breaking, the Miche limit, the wall that ends SPH): breaking builds
  up over a fraction of a wavelength and its onset moves with the wave groups, so the margin
  is ``margin_wavelengths`` local wavelengths;
- a local geometry (steep bathymetry, an obstacle): there the flow has vertical structure
  the depth-averaged model lacks. Linear theory (wavemaker theory, Dean & Dalrymple 1991)
  writes it as the evanescent modes the abrupt geometry excites, which decay seaward as
  exp(-k_1 d) with k_1 the first root of omega^2 = -g k tan(k h) (k_1 h between pi/2 and
  pi); the margin is where that mode is down to ``evanescent_tolerance`` (5 %):
  d = ln(1/tol) / k_1.
Cost is estimated as SPH particles x steps (same dt for every SPH layout) against full
SPH from the wave source to the shore.
"""

from __future__ import annotations

import copy
import math
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from wavecouple.scene import Scene, parse
from wavecouple.study.variants import airy_wavelength, coupled, depth_at, full_sph, group_velocity

MAX_SLOPE = 0.1
BREAKING_H_OVER_H = 0.78         # depth-limited breaking (McCowan), measured on the pre-run
SHALLOW_FRACTION = 0.10          # the pre-run stops where h < this x offshore depth
EVANESCENT_TOLERANCE = 0.05      # geometry limits: margin where exp(-k_1 d) falls to this
GEOMETRY_LIMITS = ("steep bathymetry", "obstacle")   # margins from evanescent decay


def evanescent_wavenumber(period: float, depth: float, g: float = 9.81) -> float:
    """First evanescent root k_1 of omega^2 = -g k tan(k h), k_1 h in (pi/2, pi).

    y tan y + omega^2 h / g is increasing on (pi/2, pi), from -inf to omega^2 h / g > 0:
    bisection to 1e-12."""
    if period <= 0 or depth <= 0:
        raise ValueError(f"evanescent_wavenumber: period={period} and depth={depth} must be > 0")
    c = (2 * math.pi / period) ** 2 * depth / g
    lo, hi = 0.5 * math.pi * (1 + 1e-12), math.pi
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid * math.tan(mid) + c < 0:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12:
            break
    return 0.5 * (lo + hi) / depth


@dataclass
class Plan:
    interface_x: float
    limit_x: float
    limit: str                              # what ends the wave model's validity
    reasons: dict[str, float | None] = field(default_factory=dict)
    margin_m: float = 0.0
    margin_rule: str = ""
    particles_planned: float = math.nan
    particles_full_sph: float = math.nan
    pre_run_wall_s: float = math.nan

    @property
    def cost_ratio(self) -> float:
        return self.particles_planned / self.particles_full_sph

    def text(self) -> str:
        lines = [f"interface at x = {self.interface_x:.3f} m ({self.margin_m:.2f} m seaward "
                 f"of {self.limit} at x = {self.limit_x:.3f} m; {self.margin_rule})"]
        for k, v in self.reasons.items():
            lines.append(f"  {k:<22} {'-' if v is None else f'x = {v:.3f} m'}")
        lines.append(f"  SPH particles: planned ~{self.particles_planned:,.0f}, full SPH "
                     f"~{self.particles_full_sph:,.0f} (cost ratio {self.cost_ratio:.2f}; "
                     "same SPH time step in both)")
        return "\n".join(lines)


def water_area(points: list, x0: float, x1: float, n: int = 2000) -> float:
    xs = np.linspace(x0, x1, n)
    return float(np.trapezoid(np.maximum(0.0, [depth_at(points, x) for x in xs]), xs))


def first_breaking_height(nc: Path, points: list) -> float | None:
    """First x where the pre-run's wave height (crest-to-trough range of eta over the run)
    reaches BREAKING_H_OVER_H times the still-water depth."""
    if not nc.exists():
        return None
    import xarray as xr

    with xr.open_dataset(nc, decode_times=False) as ds:
        eta = ds["eta"].values
        x = ds["x"].values
    if eta.shape[0] < 2:
        return None
    H = np.nanmax(eta, axis=0) - np.nanmin(eta, axis=0)
    h = np.array([depth_at(points, xi) for xi in x])
    hit = np.nonzero((h > 0) & (H >= BREAKING_H_OVER_H * h))[0]
    return float(x[hit[0]]) if hit.size else None


def shoaling_breaking_x(nc: Path, points: list, period: float, g: float = 9.81
                        ) -> float | None:
    """Where linear shoaling (energy flux H^2 c_g constant) of the pre-run's wave, measured
    where the bed starts to rise, reaches H/h = BREAKING_H_OVER_H. The wave model itself
    cannot carry a breaking wave (it stops at the first one, often while the wave train is
    still ramping up), so its own indicator alone would place breaking too far shoreward."""
    if not nc.exists():
        return None
    import xarray as xr

    with xr.open_dataset(nc, decode_times=False) as ds:
        eta, x = ds["eta"].values, ds["x"].values
    h = np.array([depth_at(points, xi) for xi in x])
    h0 = h[0]
    rising = np.nonzero(h < 0.98 * h0)[0]
    if rising.size == 0 or eta.shape[0] < 2:
        return None
    i0 = max(rising[0] - 1, 0)
    H0 = float(np.nanmax(eta[:, i0]) - np.nanmin(eta[:, i0]))

    c0 = group_velocity(period, h[i0], g)
    for i in range(i0, x.size):
        if h[i] <= 0:
            return float(x[i])
        if H0 * math.sqrt(c0 / group_velocity(period, h[i], g)) >= BREAKING_H_OVER_H * h[i]:
            return float(x[i])
    return None


def first_steep(points: list, x_from: float) -> float | None:
    p = np.asarray(points, dtype=float)
    for (xa, za), (xb, zb) in zip(p[:-1], p[1:], strict=True):
        if xb > x_from and abs(zb - za) / (xb - xa) > MAX_SLOPE:
            return float(max(xa, x_from))
    return None


def pre_run_scene(base: Scene, duration: float | None) -> tuple[dict, float]:
    """The wave model alone up to where it becomes too shallow; returns (scene, x_end).

    The pre-run ends where h < SHALLOW_FRACTION h0, in a sponge over the part shallower
    than twice that, or, deep to the end, in a sponge one wavelength long past the end, so
    nothing reflects back over the region being judged.
    """
    d = copy.deepcopy(base.resolved())
    pts = d["bathymetry"]["points"]
    b = d["boussinesq"]
    h0 = depth_at(pts, b.get("x0", pts[0][0]))
    xs = np.linspace(pts[0][0], pts[-1][0], 4000)
    depth = np.array([depth_at(pts, x) for x in xs])
    shallow = xs[depth < SHALLOW_FRACTION * h0]
    x_end = float(shallow[0]) if shallow.size else float(pts[-1][0])
    dx = (b.get("x1", pts[-1][0]) - b["x0"]) / (b["nx"] - 1)
    b["x1"], b["nx"] = x_end, int(round((x_end - b["x0"]) / dx)) + 1
    sponge = b.setdefault("sponge", {})
    if shallow.size:
        x_sp = float(xs[depth < 2 * SHALLOW_FRACTION * h0][0])
        b["right"], sponge["right"] = "sponge", max(x_end - x_sp, 4 * dx)
    else:
        # deep to the end (a flume closed by a structure or a wall): absorb past it, over a
        # flat wavelength appended to the bed. A wall here would make a standing wave whose
        # slopes pass the progressive-wave Miche limit the indicator uses, so the plan
        # would report breaking where none happens (seed case A did: x = -3.5 m); what the
        # structure reflects is SPH's to model.
        period = d.get("waves", {}).get("period") or 1.0
        L = airy_wavelength(period, max(depth_at(pts, x_end), 1e-3), d["scene"]["g"])
        pts.append([x_end + L, pts[-1][1]])
        b["x1"] = x_end + L
        b["nx"] = int(round((b["x1"] - b["x0"]) / dx)) + 1
        b["right"], sponge["right"] = "sponge", L
    d.pop("sph", None)
    d["obstacles"], d["gauges"], d["probes"] = [], [], []
    d["coupling"] = {"mode": "none", "transport": "library"}
    d["output"] = {**d.get("output", {}), "every": max(b["dt"], 0.05)}
    if duration is not None:
        d["scene"]["duration"] = duration
    return d, x_end


def make_plan(base: Scene, margin_wavelengths: float = 0.5,
              duration: float | None = None,
              evanescent_tolerance: float = EVANESCENT_TOLERANCE) -> Plan:
    from wavecouple import run as runmod

    if base.boussinesq is None or base.sph is None:
        raise ValueError("planning needs a scene with both [boussinesq] and [sph] tables")
    if not 0.0 < evanescent_tolerance < 1.0:
        raise ValueError(f"evanescent_tolerance={evanescent_tolerance}: expected 0 < value < 1")
    if margin_wavelengths < 0.0:
        raise ValueError(f"margin_wavelengths={margin_wavelengths}: expected >= 0")
    data, x_end = pre_run_scene(base, duration)
    with tempfile.TemporaryDirectory(prefix="wavecouple-plan-") as tmp:
        res = runmod.execute(parse(data, "pre-run"), Path(tmp), transport="library")
        nc = Path(tmp) / "boussinesq.nc"
        x_hh = first_breaking_height(nc, base.bathymetry.points)
        x_shoal = (shoaling_breaking_x(nc, base.bathymetry.points, base.waves.period,
                                       base.scene.g) if base.waves.period else None)
    if res.status != "completed" and "UnstableRun" not in res.reason \
            and "breaking" not in res.reason:
        raise RuntimeError(f"the wave-model pre-run failed: {res.reason}")
    wave_diag = (res.summary.get("diagnostics") or {}).get("wave", {})
    brk = wave_diag.get("breaking") or {}
    pts = base.bathymetry.points
    x_from = base.boussinesq.x0 if base.boussinesq.x0 is not None else pts[0][0]
    miche = any("Miche" in w for w in wave_diag.get("warnings", []))
    reasons: dict[str, float | None] = {
        "breaking onset": brk.get("x_min") if brk.get("detected") else None,
        "steeper than Miche": float(base.waves.x) if miche else None,
        "H/h >= 0.78": x_hh,
        "shoaling to H/h = 0.78": x_shoal,
        "steep bathymetry": first_steep(pts, x_from),
        "obstacle": min((min(p[0] for p in o.polygon) for o in base.obstacles), default=None),
        "too shallow": x_end if x_end < pts[-1][0] else None,
        "wall at the SPH end": base.sph.x1 if base.sph.right == "wall" else None,
    }
    if res.status != "completed" and reasons["breaking onset"] is None:
        reasons["pre-run blow-up"] = float(res.summary.get("sim_time_s", x_end))
    found = {k: v for k, v in reasons.items() if v is not None}
    limit, limit_x = min(found.items(), key=lambda kv: kv[1]) if found else ("shore",
                                                                             pts[-1][0])
    period = base.waves.period or 1.0
    depth = max(depth_at(pts, limit_x), 1e-3)
    if limit in GEOMETRY_LIMITS:
        k1 = evanescent_wavenumber(period, depth, base.scene.g)
        margin = math.log(1.0 / evanescent_tolerance) / k1
        rule = (f"evanescent decay to {evanescent_tolerance:g}, k_1 = {k1:.2f} 1/m at "
                f"h = {depth:.3f} m, T = {period:g} s")
    else:
        L = airy_wavelength(period, depth, base.scene.g)
        margin = margin_wavelengths * L
        rule = f"{margin_wavelengths:g} local wavelength{'s' * (margin_wavelengths != 1)}"
    xi = limit_x - margin
    dr = base.sph.dr
    plan_v = coupled(base, base.coupling.mode if base.coupling.mode != "none" else "one-way",
                     xi, dr, "planned")
    full_v = full_sph(base, dr, "full")
    s_p, s_f = plan_v.scene["sph"], full_v.scene["sph"]
    return Plan(interface_x=xi, limit_x=limit_x, limit=limit, reasons=reasons, margin_m=margin,
                margin_rule=rule,
                particles_planned=water_area(pts, s_p["x0"], s_p["x1"]) / dr**2,
                particles_full_sph=water_area(pts, s_f["x0"], s_f["x1"]) / dr**2,
                pre_run_wall_s=float(res.summary.get("wall_time_s", math.nan)))
