"""Dam-break impact on a wall (Buchner 2002, configs/dam_break_impact.toml): the wall
pressure at sensor P1 against the measured record (data/dam_break_impact/), and the
convergence study of docs/results/sph.md.

    .venv/bin/python -m validation.sph.impact run --n 20 40 80 --out out/impact
    .venv/bin/python -m validation.sph.impact report out/impact/h20 out/impact/h40 \
        out/impact/h80 [--figure docs/figures/dam_break_impact_pressure.png]

``run`` starts ``wavecouple run configs/dam_break_impact.toml --set sph.dr=H/n`` for each
n (particles over the column height H = 0.6 m; ``--set KEY=VALUE`` adds overrides, for the
one-factor experiments); NUMBA_NUM_THREADS is passed through. ``report`` reads the run
folders, prints a markdown table and one JSON line (measures, observed order, Richardson
estimate, data values) and draws the figure.

Measures (the same on the data and on SPH, in P = p/(rho g H) and T = t sqrt(g/H)):
SPH's probe is the Shepard (kernel) average of fluid and dummy-wall pressures within 2h of
the point on the wall face, sampled every output.every = 1 ms; it is then smoothed by a
centred moving average over SMOOTH_S = 10 ms (ΔT = 0.040), which removes the single-sample
acoustic spikes of weakly compressible SPH and leaves the measured rise (ΔT ≈ 0.2 from
P = 0.1 to the peak) intact. ``peak``: max P over T < T_FIRST (the first impact);
``impulse``: ∫ P dT over IMPULSE_T; ``arrival``: first T where P >= ARRIVAL_P;
``plateau``: the mean of the samples over PLATEAU_T. The surge
front: T at which the water at each [[gauges]] point first stands FRONT_DEPTH above the bed.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from components.data import data_file
from validation.sph.resolutions import (
    resolution_label,
    run_resolutions,
    study_parser,
    zone_particles,
)

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "configs" / "dam_break_impact.toml"
H = 0.6                       # column height (m), the scene's
G = 9.81
RHO = 1000.0
SMOOTH_S = 0.010              # moving-average window of SPH's probe series (s)
T_FIRST = 4.0                 # the first impact: T < 4 (the jet's re-entry is at T ≈ 5.8)
IMPULSE_T = (2.0, 4.0)        # impulse window in T
PLATEAU_T = (3.0, 4.0)        # after the first peak: mean P (the sample mean)
ARRIVAL_P = 0.1               # arrival: P first reaches this
BED_Z = -0.6                  # the scene's bed
FRONT_DEPTH = 0.01            # the front has passed a gauge when the water there is this deep


def measured(sensor: str = "P1") -> tuple[np.ndarray, np.ndarray]:
    """(T, P) of Buchner's record at a sensor, data/dam_break_impact/buchner_2002_<s>.csv."""
    d = np.loadtxt(data_file("dam_break_impact", f"buchner_2002_{sensor}.csv"),
                   delimiter=",", skiprows=1)
    return d[:, 0], d[:, 1]


def de_courcy() -> tuple[np.ndarray, np.ndarray]:
    """(T, P) of De Courcy et al.'s (2024) delta-SPH at H/400 at the same point as P1
    (data/dam_break_impact/decourcy_2024_P4.csv; a published numerical solution, not a
    measurement), sorted by T."""
    d = np.loadtxt(data_file("dam_break_impact", "decourcy_2024_P4.csv"), delimiter=",",
                   skiprows=1)
    d = d[np.argsort(d[:, 0], kind="stable")]
    return d[:, 0], d[:, 1]


def smooth(t: np.ndarray, p: np.ndarray, window_s: float = SMOOTH_S) -> np.ndarray:
    """Centred moving average over ``window_s`` of an evenly sampled series (ends: the
    shorter window that fits)."""
    if t.size < 2 or window_s <= 0:
        return p.copy()
    dt = float(np.median(np.diff(t)))
    k = max(1, int(round(window_s / dt)) // 2)
    c = np.concatenate(([0.0], np.cumsum(p)))
    i = np.arange(p.size)
    lo = np.maximum(i - k, 0)
    hi = np.minimum(i + k + 1, p.size)
    return (c[hi] - c[lo]) / (hi - lo)


def measures(T: np.ndarray, P: np.ndarray) -> dict:
    """peak, its time, impulse and arrival time of a (T, P) series (see the module doc)."""
    first = T < T_FIRST
    k = int(np.argmax(np.where(first, P, -np.inf)))
    a, b = IMPULSE_T
    m = (T >= a) & (T <= b)
    over = np.nonzero(first & (P >= ARRIVAL_P))[0]
    arrival = math.nan
    if over.size:                       # linear between the samples around the crossing
        j = int(over[0])
        arrival = float(T[j])
        if j > 0 and P[j] > P[j - 1]:
            arrival = float(T[j - 1] + (ARRIVAL_P - P[j - 1]) / (P[j] - P[j - 1])
                            * (T[j] - T[j - 1]))
    pm = (T >= PLATEAU_T[0]) & (T <= PLATEAU_T[1])
    return {"peak": float(P[k]), "T_peak": float(T[k]),
            "impulse": float(np.trapezoid(P[m], T[m])), "arrival": arrival,
            "plateau": float(P[pm].mean()) if pm.any() else math.nan}


def sph_series(run: Path, sensor: str = "P1", smoothed: bool = True,
               window_s: float = SMOOTH_S) -> tuple[np.ndarray, np.ndarray]:
    """(T, P) of a run's probe ``sensor``, smoothed over ``window_s`` unless
    ``smoothed=False``."""
    from wavecouple.outputs import read_table

    names, _, data = read_table(Path(run) / "probes.csv")
    t = data[:, 0]
    p = data[:, names.index(sensor)]
    if smoothed:
        p = smooth(t, p, window_s)
    return t * math.sqrt(G / H), p / (RHO * G * H)


def front_arrivals(run: Path, depth: float = FRONT_DEPTH) -> dict[str, float]:
    """T at which the surge front passes each gauge of a run (the water first stands
    ``depth`` above the bed there): the front position x_f(T) at the gauges' x."""
    from wavecouple.outputs import read_table

    path = Path(run) / "gauges.csv"
    if not path.is_file():
        return {}
    names, _, data = read_table(path)
    T = data[:, 0] * math.sqrt(G / H)
    out = {}
    for j, name in enumerate(names[1:], start=1):
        wet = np.nonzero(data[:, j] - BED_Z > depth)[0]
        out[name] = float(T[wet[0]]) if wet.size else math.nan
    return out


def run_info(run: Path) -> dict:
    """dr, particles over H, fluid particles, SPH compute seconds and status of a run."""
    import tomllib

    run = Path(run)
    sc = tomllib.loads((run / "scene.resolved.toml").read_text())
    summ = json.loads((run / "summary.json").read_text())
    dr = float(sc["sph"]["dr"])
    n = round(H / dr)
    return {"run": str(run), "dr": dr, "n": n, "label": resolution_label(sc, n),
            "zone_particles": zone_particles(summ), "status": summ["status"],
            "particles": summ.get("sph_particles", {}).get("max"),
            "sph_compute_s": summ.get("coupling", {}).get("sph_compute_s"),
            "wall_time_s": summ.get("wall_time_s"),
            "steps": summ.get("sph_steps")}


def richardson(f: list[float], r: float) -> dict:
    """Observed order p = ln((f1-f2)/(f2-f3))/ln r of three values, coarse to fine, and the
    Richardson estimate f3 + (f3-f2)/(r^p - 1); nan where the differences change sign
    (no monotone convergence)."""
    f1, f2, f3 = f
    d12, d23 = f1 - f2, f2 - f3
    if d23 == 0 or d12 / d23 <= 0:
        return {"p": math.nan, "f_inf": math.nan, "monotone": False}
    p = math.log(d12 / d23) / math.log(r)
    return {"p": p, "f_inf": f3 + (f3 - f2) / (r ** p - 1.0) if p != 0 else math.nan,
            "monotone": True}


def report(runs: list[Path], figure: Path | None = None, window_s: float = SMOOTH_S) -> dict:
    runs = [Path(r) for r in runs]
    infos = [run_info(r) for r in runs]
    rows = []
    for info, r in zip(infos, runs, strict=True):
        T, P = sph_series(r, window_s=window_s)
        rows.append({**info, **measures(T, P), "front": front_arrivals(r)})
    data = measures(*measured("P1"))
    dc = measures(*de_courcy())
    out: dict = {"data": data, "de_courcy_2024": dc, "rows": rows}
    ns = [row["n"] for row in rows]
    if len(rows) >= 3 and all(b == 2 * a for a, b in zip(ns, ns[1:], strict=False)):
        last = rows[-3:]
        out["convergence"] = {q: richardson([row[q] for row in last], 2.0)
                              for q in ("peak", "impulse", "arrival", "plateau")}
        for g in sorted(set.intersection(*(set(row["front"]) for row in last))):
            out["convergence"][f"front {g}"] = richardson([row["front"][g] for row in last],
                                                          2.0)
    print("| H/dr | dr (mm) | fluid particles | peak P | T of peak | impulse | arrival T "
          "| plateau | SPH CPU s | status |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        print(f"| {row['label']} | {1e3 * row['dr']:.1f} | {row['particles']} | "
              f"{row['peak']:.3f} | {row['T_peak']:.2f} | {row['impulse']:.3f} | "
              f"{row['arrival']:.3f} | {row['plateau']:.3f} | {row['sph_compute_s']:.0f} | "
              f"{row['status']} |")
    for name, m in (("measured (Buchner)", data), ("De Courcy 2024, H/400", dc)):
        print(f"| {name} | | | {m['peak']:.3f} | {m['T_peak']:.2f} | {m['impulse']:.3f} "
              f"| {m['arrival']:.3f} | {m['plateau']:.3f} | | |")
    gauges = sorted({g for row in rows for g in row["front"]})
    if gauges:
        print("\n| H/dr | " + " | ".join(f"T at {g[1:]} m" for g in gauges) + " |")
        print("|---|" + "---|" * len(gauges))
        for row in rows:
            print(f"| {row['label']} | " + " | ".join(f"{row['front'].get(g, math.nan):.3f}"
                                                 for g in gauges) + " |")
    if "convergence" in out:
        print("\n| quantity | observed order p | Richardson estimate |\n|---|---|---|")
        for q, c in out["convergence"].items():
            print(f"| {q} | {c['p']:.2f} | {c['f_inf']:.3f} |" if c["monotone"]
                  else f"| {q} | not monotone | – |")
    print(json.dumps(out))
    if figure is not None:
        plot(runs, infos, figure)
    return out


def plot(runs: list[Path], infos: list[dict], figure: Path) -> None:
    from validation.figures import pyplot, save

    plt = pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    for ax, sensor, y in zip(axes, ("P1", "P2"), (0.160, 0.584), strict=True):
        Td, Pd = measured(sensor)
        for info, r in zip(infos, runs, strict=True):
            T, P = sph_series(r, sensor)
            ax.plot(T, P, lw=1.2, label=f"SPH H/dr = {info['label']}")
        if infos:
            T, P = sph_series(runs[-1], sensor, smoothed=False)
            ax.plot(T, P, lw=0.4, color="0.6", zorder=0,
                    label=f"H/dr = {infos[-1]['label']}, unsmoothed probe")
        ax.plot(Td, Pd, "ko", ms=3, label="Buchner (2002), measured")
        if sensor == "P1":
            Tc, Pc = de_courcy()
            ax.plot(Tc, Pc, "k:", lw=1.0,
                    label=r"De Courcy et al. (2024), $\delta$-SPH H/400 (numerical)")
        ax.set_ylabel(r"$p/(\rho g H)$")
        ax.set_title(f"sensor {sensor}, {y:.3f} m above the bed (H = 0.6 m)", fontsize=10)
        ax.set_ylim(-0.3, 1.5 if sensor == "P1" else 0.6)
        ax.grid(alpha=0.3)
    axes[0].axvspan(*IMPULSE_T, color="C0", alpha=0.05)
    axes[0].legend(fontsize=8, loc="upper left")
    axes[1].set_xlabel(r"$t\,\sqrt{g/H}$")
    axes[1].set_xlim(1.5, max(4.2, max(float(sph_series(r)[0][-1]) for r in runs)))
    fig.suptitle("Dam-break impact on a wall: SPH (10 ms moving average) vs measured",
                 fontsize=11)
    save(fig, figure)


def run(ns: list[int], out: Path, sets: list[str], tag: str = "") -> list[Path]:
    """Run the scene at H/n for each n into out/h<n><tag> through the CLI."""
    return run_resolutions(SCENE, out, "h", lambda n: H / n, ns, sets, tag)


def main(argv: list[str] | None = None) -> None:
    ap, p = study_parser(__doc__.split("\n\n")[0], [20, 40, 80], Path("out/impact"))
    p.add_argument("--smooth-ms", type=float, default=1e3 * SMOOTH_S,
                   help="moving-average window of the probe series (0: none)")
    a = ap.parse_args(argv)
    if a.cmd == "run":
        run(a.n, a.out, a.sets, a.tag)
    else:
        report(a.runs, a.figure, 1e-3 * a.smooth_ms)


if __name__ == "__main__":
    main()
