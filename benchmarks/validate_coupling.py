#!/usr/bin/env python
"""Coupling validation on seed case A (coarse SPH, dr = 0.02 m): one-way, two-way and
implicit against wave-model-only references. Writes JSON to benchmarks/results/ and the
figure docs/figures/coupling_validation.png.

Checks (issue: coupled runs end to end):
- one-way vs the wave model alone over the whole flume: before the wall's reflection
  returns, the SPH gauge at x = 0.5 m agrees within 10 % of H (RMS);
- with the wall at x = 2.5 m, a wave-model gauge (x = -2 m) against the wave model alone
  with the same wall: two-way RMS error < 10 % of H over 10 periods, below one-way's --
  at the seed's H = 0.12 m and at a linear H = 0.03 m (where both models describe the
  same reflected wave);
- implicit converges in <= 5 iterations per window;
- two-way runs with both feedback kinds: coupling.feedback = characteristic (the scene's)
  and state (the earlier Dirichlet end);
- mass: water volume in both domains plus the interface flux balances within 1 %.
Beside the wave-model references: full SPH from 0.75 wavelength past the source to the
wall (the coupled system's monolithic reference, which carries the wall's echo through
x = -2 m in SPH), and the echo itself (gauge minus the no-wall gauge) in amplitude and
phase, with the wave model's wavenumber at both heights against Stokes' third order.

    python benchmarks/validate_coupling.py [--duration 20] [--dr 0.02] [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from wavecouple import run as runmod  # noqa: E402
from wavecouple.plots import read_gauges  # noqa: E402
from wavecouple.scene import load  # noqa: E402

H, T = 0.12, 1.2
H_LINEAR = 0.03            # a/h = 0.03: the linear check of the two-way feedback
# one-way with the wall: the wave model runs on past the interface into a sponge
ONE_WAY_WALL = ["coupling.mode=one-way", "boussinesq.right=sponge", "boussinesq.x1=3.0",
                "boussinesq.nx=325", "boussinesq.sponge.right=3.0",
                "bathymetry.points=[[-10.0,-0.5],[3.0,-0.5]]"]


SPH_SET: list[str] = []    # --set: extra [sph] overrides of every coupled run


def coarse(dr: float) -> list[str]:
    return [f"sph.dr={dr}"] + SPH_SET


def rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a ** 2))) if a.size else math.nan


def gauge(out: Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    t, g = read_gauges(out / "gauges.csv")
    return t, g[name]


def compare(a: Path, b: Path, name: str, t0: float, t1: float, height: float = H) -> float:
    ta, ya = gauge(a, name)
    tb, yb = gauge(b, name)
    m = (ta >= t0) & (ta <= t1)
    return rms(ya[m] - np.interp(ta[m], tb, yb)) / height


def run(config: str, out: Path, overrides: list[str], transport: str = "ipc",
        scene=None) -> dict:
    """Run a config (or an already built ``scene``) into ``out``; a completed run is kept."""
    if (out / "summary.json").exists():
        s = json.loads((out / "summary.json").read_text())
        if s.get("status") == "completed":
            return s
    t0 = time.perf_counter()
    if scene is None:
        scene = load(ROOT / "configs" / config, overrides)
    res = runmod.execute(scene, out, transport=transport, overwrite=True)  # a run not completed
    print(f"{out.name}: {res.status} in {time.perf_counter() - t0:.0f} s {res.reason[:200]}",
          file=sys.stderr)
    if res.status == "interrupted":     # Ctrl-C or SIGTERM ends the validation, not one run
        raise SystemExit(res.exit_code)
    return res.summary


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--implicit-duration", type=float, default=8.0)
    ap.add_argument("--dr", type=float, default=0.02)
    ap.add_argument("--out", type=Path, default=Path("out/validate_coupling"))
    ap.add_argument("--skip-state", action="store_true",
                    help="leave out the two-way run with the Dirichlet state end")
    ap.add_argument("--set", action="append", default=[], metavar="sph.KEY=VALUE",
                    help="override an [sph] key in every coupled run (e.g. "
                         "sph.buffer_motion=horizontal); wave-model references unchanged")
    ns = ap.parse_args(argv)
    bad = [k for k in ns.set if not k.startswith("sph.")]
    if bad:
        ap.error(f"--set {bad[0]!r}: only sph.KEY=VALUE (the references are wave-model runs)")
    SPH_SET[:] = ns.set
    d, out = ns.duration, ns.out
    dur = [f"scene.duration={d}"]
    runs = {
        "bsq_only": run("flat_bottom_bsq_only.toml", out / "bsq_only", dur),
        "bsq_wall": run("flat_bottom_bsq_wall.toml", out / "bsq_wall", dur),
        "one_way": run("flat_bottom.toml", out / "one_way", dur + coarse(ns.dr)),
        "one_way_wall": run("flat_bottom_two_way.toml", out / "one_way_wall",
                            dur + coarse(ns.dr) + ONE_WAY_WALL),
        "two_way": run("flat_bottom_two_way.toml", out / "two_way", dur + coarse(ns.dr)),
        "implicit": run("flat_bottom_two_way.toml", out / "implicit",
                        [f"scene.duration={ns.implicit_duration}", "coupling.mode=implicit"]
                        + coarse(ns.dr)),
    }
    if not ns.skip_state:   # the earlier Dirichlet end, for comparison only
        runs["two_way_state"] = run("flat_bottom_two_way.toml", out / "two_way_state",
                                    dur + coarse(ns.dr) + ["coupling.feedback=state"])
    # the same wall comparison at a linear height, where the weakly nonlinear wave model and
    # the fully nonlinear SPH describe the same wave (at H = 0.12 m the wall's standing wave
    # reaches H/h ~ 0.5 and the two models' reflected waves differ in their own physics)
    lin = [f"waves.height={H_LINEAR}"]
    runs["bsq_wall_linear"] = run("flat_bottom_bsq_wall.toml", out / "bsq_wall_linear",
                                  dur + lin)
    runs["two_way_linear"] = run("flat_bottom_two_way.toml", out / "two_way_linear",
                                 dur + coarse(ns.dr) + lin)
    runs["one_way_wall_linear"] = run("flat_bottom_two_way.toml", out / "one_way_wall_linear",
                                      dur + coarse(ns.dr) + lin + ONE_WAY_WALL)
    runs["bsq_only_linear"] = run("flat_bottom_bsq_only.toml", out / "bsq_only_linear",
                                  dur + lin)
    # the monolithic reference of the coupled system: SPH from 0.75 wavelength past the
    # source to the wall (the study's full-SPH variant), which carries the wall's echo
    # through x = -2 m in SPH itself
    from wavecouple.scene import parse
    from wavecouple.study.variants import full_sph

    fs = full_sph(load(ROOT / "configs" / "flat_bottom.toml", dur + coarse(ns.dr)), ns.dr,
                  "full_sph")
    runs["full_sph"] = run("", out / "full_sph", [], scene=parse(fs.scene, "full_sph"))
    # reflection of the wall back at x = 0.5: front speed c_g = 1.10 m/s (kh = 1.53)
    cg = 1.10
    t_front = (0.5 - (-6.5)) / cg
    t_back = t_front + 2 * (2.5 - 0.5) / cg
    res: dict = {"dr": ns.dr, "duration": d, "H": H, "T": T,
                 "one_way_vs_bsq_only_g05_before_reflection": compare(
                     out / "one_way", out / "bsq_only", "g_05", 3.0, t_back),
                 "window_s": [3.0, t_back]}
    t0, t1 = max(d - 10 * T, 0.0), d
    res["two_way_vs_bsq_wall_gm2"] = compare(out / "two_way", out / "bsq_wall", "g_m2", t0, t1)
    if "two_way_state" in runs:
        res["two_way_state_vs_bsq_wall_gm2"] = compare(out / "two_way_state",
                                                       out / "bsq_wall", "g_m2", t0, t1)
    res["one_way_vs_bsq_wall_gm2"] = compare(out / "one_way_wall", out / "bsq_wall", "g_m2",
                                             t0, t1)
    res["last_10_periods_s"] = [t0, t1]
    res["H_linear"] = H_LINEAR
    for name, a in (("two_way_linear", "two_way_linear"),
                    ("one_way_linear", "one_way_wall_linear")):
        res[f"{name}_vs_bsq_wall_gm2"] = compare(out / a, out / "bsq_wall_linear", "g_m2", t0,
                                                 t1, H_LINEAR)
    t_back_m2 = (2.5 - (-6.5)) / cg + (2.5 - (-2.0)) / cg     # the wall's echo at x = -2 m
    res["two_way_linear_vs_bsq_wall_gm2_before_reflection"] = compare(
        out / "two_way_linear", out / "bsq_wall_linear", "g_m2", min(t0, t_back_m2 - 4 * T),
        t_back_m2, H_LINEAR)
    res["reflected_wave"] = reflected_wave(out, t1, d)
    res["full_sph_x0"] = float(fs.scene["sph"]["x0"])
    for name in ("two_way", "one_way_wall", "bsq_wall"):
        res[f"{name}_vs_full_sph_gm2"] = compare(out / name, out / "full_sph", "g_m2", t0, t1)
    ti = min(t1, ns.implicit_duration)
    if ti > t0 + T:                        # the implicit run reaches into the same window
        res["implicit_vs_bsq_wall_gm2"] = compare(out / "implicit", out / "bsq_wall", "g_m2",
                                                  t0, ti)
        res["implicit_window_s"] = [t0, ti]
    imp = runs["implicit"].get("coupling") or {}
    res["implicit"] = {"windows": runs["implicit"].get("exchange_windows"),
                       "iterations": imp.get("iterations"),
                       "iterations_per_window": (imp.get("iterations", 0)
                                                 / max(1, runs["implicit"].get(
                                                     "exchange_windows", 1))),
                       "unconverged_windows": imp.get("unconverged_windows"),
                       "max_residual": imp.get("max_residual")}
    for name, s in runs.items():
        diag = (s.get("diagnostics") or {})
        res[f"{name}_summary"] = {k: s.get(k) for k in ("status", "wall_time_s", "sph_steps",
                                                        "bsq_steps", "sph_particles",
                                                        "mass_error_rel")}
        ob = ((diag.get("sph") or {}).get("open_boundary")) or {}
        if ob:
            res[f"{name}_open_boundary"] = ob
    (ROOT / "benchmarks" / "results").mkdir(parents=True, exist_ok=True)
    (ROOT / "benchmarks" / "results" / "validate_coupling.json").write_text(
        json.dumps(res, indent=1, default=str))
    figure(out, ROOT / "docs" / "figures" / "coupling_validation.png", t_back)
    print(json.dumps({k: v for k, v in res.items() if not k.endswith(("_summary",
                                                                      "_boundary"))}, indent=1))
    return 0


def first_harmonic(t: np.ndarray, y: np.ndarray, t0: float, t1: float
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Amplitude and phase of the wave period's first harmonic over [t0, t1] (least squares
    with a mean); ``y`` is (time,) or (time, points)."""
    w = 2 * math.pi / T
    m = (t >= t0) & (t <= t1)
    M = np.c_[np.cos(w * t[m]), np.sin(w * t[m]), np.ones(m.sum())]
    c, *_ = np.linalg.lstsq(M, y[m], rcond=None)
    return np.hypot(c[0], c[1]), np.arctan2(c[1], c[0])


def wrap(phase: float) -> float:
    """Phase difference to (-pi, pi]."""
    return float((phase + math.pi) % (2 * math.pi) - math.pi)


def model_wavenumber(run_dir: Path, t0: float, t1: float) -> float:
    """k of the wave model's progressive wave: slope of the first-harmonic phase along
    x in [-6, -0.5] m (between the source and the interface) from boussinesq.nc."""
    import xarray as xr

    with xr.open_dataset(run_dir / "boussinesq.nc", decode_times=False) as ds:   # t in s
        t, x, eta = ds["t"].values, ds["x"].values, ds["eta"].values
    _, phase = first_harmonic(t, eta, t0, t1)
    sel = (x >= -6.0) & (x <= -0.5)
    return float(np.polyfit(x[sel], np.unwrap(phase[sel]), 1)[0])


def stokes_wavenumber(a: float, h: float = 0.5, g: float = 9.81) -> float:
    """k at the period T from Stokes' third-order dispersion relation,
    omega^2 = g k tanh(kh) [1 + (ka)^2 (9 - 10 s^2 + 9 s^4) / (8 s^4)], s = tanh(kh)."""
    w2 = (2 * math.pi / T) ** 2
    lo, hi = 0.1, 20.0
    for _ in range(200):            # the right-hand side increases with k here
        k = 0.5 * (lo + hi)
        s = math.tanh(k * h)
        f = g * k * s * (1 + (k * a) ** 2 * (9 - 10 * s * s + 9 * s ** 4) / (8 * s ** 4))
        lo, hi = (k, hi) if f < w2 else (lo, k)
    return 0.5 * (lo + hi)


def reflected_wave(out: Path, t1: float, duration: float) -> dict:
    """Where the wall comparison differs between heights: the wall's echo at x = -2 m
    (gauge minus the wave model's gauge without wall, i.e. the incident wave), first
    harmonic over the last 5 periods, two-way (and full SPH at H) against the wave model
    with the wall; and the progressive wave's k in the wave model at both heights against
    Stokes' third order (a fully nonlinear wave of H = 0.12 m is ~3 % longer)."""
    res: dict = {"window_s": [t1 - 5 * T, t1]}
    for tag, height, tw, bw, bo in (("H", H, "two_way", "bsq_wall", "bsq_only"),
                                    ("H_linear", H_LINEAR, "two_way_linear",
                                     "bsq_wall_linear", "bsq_only_linear")):
        ti, inc = gauge(out / bo, "g_m2")
        echo = {}
        names = (tw, bw, "full_sph") if tag == "H" else (tw, bw)
        for name in names:
            t, y = gauge(out / name, "g_m2")
            amp, phase = first_harmonic(t, y - np.interp(t, ti, inc), t1 - 5 * T, t1)
            echo[name] = (float(amp), float(phase))
        k_model = model_wavenumber(out / bo, max(duration - 8.0, 0.0), duration)
        k_stokes, k_lin = stokes_wavenumber(height / 2), stokes_wavenumber(0.0)
        res[tag] = {"height": height,
                    "echo_amplitude_two_way": echo[tw][0], "echo_amplitude_bsq_wall": echo[bw][0],
                    "echo_phase_two_way_minus_bsq_wall_rad": wrap(echo[tw][1] - echo[bw][1]),
                    "k_wave_model": k_model, "k_stokes3": k_stokes, "k_linear": k_lin}
        if "full_sph" in echo:
            res[tag]["echo_amplitude_full_sph"] = echo["full_sph"][0]
            res[tag]["echo_phase_full_sph_minus_bsq_wall_rad"] = wrap(echo["full_sph"][1]
                                                                      - echo[bw][1])
    return res


def figure(out: Path, path: Path, t_back: float) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(11, 6), sharex=True)
    ax = axes[0]
    for run_, label, style in (("bsq_only", "wave model alone (no wall)", "k-"),
                               ("one_way", "one-way coupled (SPH gauge)", "C0-")):
        t, y = gauge(out / run_, "g_05")
        ax.plot(t, y, style, lw=1, label=label)
    ax.axvline(t_back, color="0.5", ls=":", lw=1)
    ax.text(t_back, 0.97, " reflection from the SPH wall returns", fontsize=8, va="top",
            transform=ax.get_xaxis_transform())
    ax.set_ylabel("$\\eta$ at x = 0.5 m (m)")
    ax.legend(fontsize=8, loc="upper left")
    ax = axes[1]
    t_end = gauge(out / "bsq_wall", "g_m2")[0][-1]
    for run_, label, style in (("bsq_wall", "wave model alone, wall at 2.5 m", "k-"),
                               ("full_sph", "full SPH (from x = -4.96 m), wall at 2.5 m",
                                "C4-"),
                               ("one_way_wall", "one-way", "C1-"),
                               ("two_way_state", "two-way, Dirichlet state fed back", "C3:"),
                               ("two_way", "two-way, incoming characteristic fed back", "C0-"),
                               ("implicit", "implicit", "C2--")):
        if (out / run_ / "gauges.csv").exists():
            t, y = gauge(out / run_, "g_m2")
            if t[-1] < t_end - 1e-9:  # a shorter run (implicit): say where it ends
                label = f"{label} (to t = {t[-1]:g} s)"
            ax.plot(t, y, style, lw=1, label=label)
    ax.set_ylabel("$\\eta$ at x = -2 m (m)")
    ax.set_xlabel("t (s)")
    ax.legend(fontsize=8, loc="upper left")
    fig.suptitle("Seed case A (T = 1.2 s, H = 0.12 m): coupled against wave-model references")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=130)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
