"""Solitary-wave run-up on a plane beach (Synolakis 1987, configs/solitary_runup.toml):
SPH's maximum run-up against the measured one (data/solitary_runup/), and the convergence
study of docs/results/sph.md.

    .venv/bin/python -m validation.sph.runup run --n 5 10 20 --out out/runup
    .venv/bin/python -m validation.sph.runup report out/runup/n5 out/runup/n10 \
        out/runup/n20 [--figure docs/figures/solitary_runup.png]

``run`` starts ``wavecouple run configs/solitary_runup.toml --set sph.dr=dr_for(n)`` for
each n (``--set KEY=VALUE`` adds overrides); NUMBA_NUM_THREADS is passed through.
``report`` reads the run folders' particle snapshots (sph/fluid.pvd, meshio), prints a
markdown table and one JSON line (run-up per run, observed order, Richardson estimate, the
measured value) and draws the figure.

Resolution n: rows of still water at the seaward face of the driven buffer (x0 - 6 dr),
i.e. the interface depth h_i = d/2 is (n - 6/19.85) dr: dr = h_i / (n - 6/19.85), which
puts the still level on a particle-row face (``wavecouple validate`` checks it).

The run-up rule (the same at every resolution, in units of that run's dr):
1. the fluid particles (kind 0) of a snapshot are linked when closer than LINK = 1.5 dr;
   the bulk is the linked cluster with the most particles;
2. a fluid particle touches the bed when its centre lies within BED_BAND = 1.5 dr above
   the bed (vertically; the first layer sits 0.5 dr above it);
3. the contact line starts at the bulk's most shoreward bed-touching particle and is
   carried shoreward from one bed-touching particle (of any cluster) to the next while
   they are at most GAP = 2.5 dr apart in x: a run-up film one or two particles thick
   that tears (a hole of one particle) still counts, a drop thrown onto the beach further
   ahead, or one in the air, does not;
4. the shoreline x_s is the last particle's x plus dr/2 (the edge of its volume), the
   run-up of the snapshot is the bed's elevation there, z_b(x_s) (the elevation above
   still water the wet fluid reaches on the slope, as Synolakis measured it), and the
   maximum run-up R is the largest over the snapshots (every output.every = 0.05 s; near
   the maximum the shoreline moves by less than dr per snapshot).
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
    zone_of,
    zone_particles,
)

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "configs" / "solitary_runup.toml"
D = 0.1562                    # still-water depth (m), the scene's and the experiment's
H_OVER_D = 0.3                # the scene's wave
COT_BETA = 19.85              # beach slope 1:19.85
H_I = 0.5 * D                 # depth at the interface (sph.x0)
BUFFER = 6                    # sph.buffer_layers
G = 9.81
LINK = 1.5                    # cluster link length (dr)
BED_BAND = 1.5                # bed contact band (dr)
GAP = 2.5                     # largest step along the bed-touching particles (dr)
R_LAB = 0.551                 # measured R/d at H/d = 0.298, d = 15.62 cm (SOURCE.md)
PROFILE_T = (20.0, 25.0, 30.0)   # t sqrt(g/d) of the measured profiles drawn


def dr_for(n: int) -> float:
    """Particle spacing with n rows of still water at the buffer's seaward face."""
    return H_I / (n - BUFFER / COT_BETA)


def lab_runup() -> np.ndarray:
    """Synolakis' measured (H/d, R/d, d in cm) rows, data/solitary_runup/."""
    return np.loadtxt(data_file("solitary_runup", "synolakis_1987_runup.csv"),
                      delimiter=",", skiprows=2, ndmin=2)


def lab_profiles() -> np.ndarray:
    """Measured (t sqrt(g/d), x/d offshore, eta/d) rows of the H/d = 0.3 wave."""
    return np.loadtxt(data_file("solitary_runup", "synolakis_1987_profiles_h030.csv"),
                      delimiter=",", skiprows=2, ndmin=2)


def runup_law(h_over_d: float, cot_beta: float = COT_BETA) -> float:
    """Synolakis' run-up law R/d = 2.831 sqrt(cot beta) (H/d)^(5/4), non-breaking waves."""
    return 2.831 * math.sqrt(cot_beta) * h_over_d ** 1.25


def _scene(run: Path) -> dict:
    import tomllib

    return tomllib.loads((Path(run) / "scene.resolved.toml").read_text())


def bed_of(scene: dict):
    """z_b(x) of a scene: the [bathymetry] polyline, constant beyond its ends."""
    pts = np.asarray(scene["bathymetry"]["points"], dtype=float)
    return lambda x: np.interp(x, pts[:, 0], pts[:, 1])


def wet_body(x: np.ndarray, z: np.ndarray, dr: float) -> np.ndarray:
    """Mask of the largest cluster of points linked closer than LINK dr (rule 1)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    n = x.size
    if n == 0:
        return np.zeros(0, dtype=bool)
    pairs = cKDTree(np.column_stack([x, z])).query_pairs(LINK * dr, output_type="ndarray")
    g = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, label = connected_components(g, directed=False)
    return label == np.argmax(np.bincount(label))


def frame_runup(x: np.ndarray, z: np.ndarray, dr: float, bed) -> tuple[float, float]:
    """(shoreline x_s, run-up z_b(x_s)) of one snapshot's fluid particles (rules 1-4)."""
    body = wet_body(x, z, dr)
    touch = z - bed(x) <= BED_BAND * dr
    if not (body & touch).any():
        return math.nan, math.nan
    xc = float(x[body & touch].max())
    for xi in np.sort(x[touch & (x > xc)]):
        if xi - xc > GAP * dr:
            break
        xc = float(xi)
    xs = xc + 0.5 * dr
    return xs, float(bed(xs))


def shore_particles(scene: dict) -> tuple[float, float]:
    """(dr, x_min) of the particles the run-up rule reads: the scene's, or with a
    [[sph.refine]] zone the zone's finer ones (x >= its x0, where the shore lies)."""
    dr = float(scene["sph"]["dr"])
    zone = zone_of(scene)
    return (dr, -math.inf) if zone is None else (dr / zone[1], zone[0])


def runup_series(run: Path) -> dict:
    """t (s), shoreline x_s (m) and run-up z_b(x_s) (m) of every particle snapshot."""
    import meshio

    from wavecouple.plots import read_pvd

    run = Path(run)
    sc = _scene(run)
    dr, x_min = shore_particles(sc)
    bed = bed_of(sc)
    t, xs, rs = [], [], []
    for ti, path in read_pvd(run / "sph" / "fluid.pvd"):
        m = meshio.read(path)
        fluid = (np.asarray(m.point_data["kind"]) == 0) & (m.points[:, 0] >= x_min)
        x = np.asarray(m.points[fluid, 0], dtype=float)
        z = np.asarray(m.points[fluid, 1], dtype=float)
        a, b = frame_runup(x, z, dr, bed)
        t.append(ti)
        xs.append(a)
        rs.append(b)
    return {"t": np.array(t), "x_s": np.array(xs), "R": np.array(rs), "dr": dr}


def max_runup(series: dict) -> dict:
    """Maximum run-up R (m), R/d and the time of the maximum of a run-up series."""
    r = np.where(np.isfinite(series["R"]), series["R"], -np.inf)
    k = int(np.argmax(r))
    return {"R": float(r[k]), "R_over_d": float(r[k]) / D, "t_max": float(series["t"][k]),
            "T_max": float(series["t"][k]) * math.sqrt(G / D)}


def surface(x: np.ndarray, z: np.ndarray, dr: float, bins: np.ndarray) -> np.ndarray:
    """Free-surface elevation of the wet body on x bins: the highest particle + dr/2."""
    body = wet_body(x, z, dr)
    x, z = x[body], z[body]
    k = np.digitize(x, bins) - 1
    out = np.full(bins.size - 1, np.nan)
    ok = (k >= 0) & (k < out.size)
    np.fmax.at(out, k[ok], z[ok] + 0.5 * dr)
    return out


def run_info(run: Path) -> dict:
    """dr, n, fluid particles, SPH compute seconds and status of a run."""
    run = Path(run)
    sc = _scene(run)
    summ = json.loads((run / "summary.json").read_text())
    dr = float(sc["sph"]["dr"])
    n = round(H_I / dr + BUFFER / COT_BETA)
    return {"run": str(run), "dr": dr, "n": n, "label": resolution_label(sc, n),
            "zone_particles": zone_particles(summ), "status": summ["status"],
            "particles": summ.get("sph_particles", {}).get("max"),
            "sph_compute_s": summ.get("coupling", {}).get("sph_compute_s"),
            "wall_time_s": summ.get("wall_time_s"), "steps": summ.get("sph_steps")}


def richardson(f: list[float], r: float) -> dict:
    """Observed order and Richardson estimate of three values, coarse to fine (as
    validation/sph/impact.py)."""
    from validation.sph.impact import richardson as rich

    return rich(f, r)


def report(runs: list[Path], figure: Path | None = None) -> dict:
    runs = [Path(r) for r in runs]
    rows, series = [], []
    for r in runs:
        s = runup_series(r)
        series.append(s)
        rows.append({**run_info(r), **max_runup(s)})
    out: dict = {"lab_R_over_d": R_LAB, "rows": rows}
    ns = [row["n"] for row in rows]
    if len(rows) >= 3 and all(b == 2 * a for a, b in zip(ns, ns[1:], strict=False)):
        c = richardson([row["R_over_d"] for row in rows[-3:]], 2.0)
        out["convergence"] = c
    print("| n | dr (mm) | fluid particles | R/d | vs measured | t sqrt(g/d) of max "
          "| SPH CPU s | wall s | status |")
    print("|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        cpu = row["sph_compute_s"]
        print(f"| {row['label']} | {1e3 * row['dr']:.2f} | {row['particles']} | "
              f"{row['R_over_d']:.3f} | {100 * (row['R_over_d'] / R_LAB - 1):+.1f} % | "
              f"{row['T_max']:.1f} | {cpu if cpu is None else round(cpu)} | "
              f"{row['wall_time_s']:.0f} | {row['status']} |")
    print(f"| measured (Synolakis 1987, H/d = 0.298) | | | {R_LAB:.3f} | | | | | |")
    if "convergence" in out:
        c = out["convergence"]
        print("\nobserved order p = " + (f"{c['p']:.2f}, Richardson R/d = {c['f_inf']:.3f}"
                                         if c["monotone"] else "not monotone"))
    print(json.dumps(out))
    if figure is not None:
        c = out.get("convergence", {})
        plot(runs, rows, series, figure, c.get("f_inf") if c.get("monotone") else None)
    return out


def plot(runs: list[Path], rows: list[dict], series: list[dict], figure: Path,
         f_inf: float | None = None) -> None:
    import meshio

    from validation.figures import pyplot, save
    from wavecouple.plots import read_pvd

    plt = pyplot()
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(8, 7.5))
    ts = math.sqrt(G / D)
    for row, s in zip(rows, series, strict=True):
        ax.plot(s["t"] * ts, s["R"] / D, lw=1.3,
                label=f"SPH n = {row['label']} (dr = {1e3 * row['dr']:.1f} mm): "
                      f"max {row['R_over_d']:.3f}")
    ax.axhline(R_LAB, color="k", lw=1.2, label=f"measured max run-up (Synolakis 1987), "
                                                 f"{R_LAB}")
    ax.axhspan(0.9 * R_LAB, 1.1 * R_LAB, color="k", alpha=0.08, label="±10 % of measured")
    if f_inf is not None:
        ax.axhline(f_inf, color="C2", ls="--", lw=1.0,
                   label=f"Richardson estimate from the three SPH runs, {f_inf:.3f}")
    lab = lab_runup()
    near = lab[(lab[:, 0] >= 0.27) & (lab[:, 0] <= 0.33), 1]
    ax.plot(np.full(near.size, 49.0), near, "k_", ms=8,
            label="measured, all 9 tests with 0.27 ≤ H/d ≤ 0.33")
    ax.set_xlim(0, 50)
    ax.set_ylim(-0.05, 0.75)
    ax.set_xlabel(r"$t\,\sqrt{g/d}$ (from the initial crest at $X_1$)")
    ax.set_ylabel(r"run-up $z_b(x_s)/d$")
    ax.set_title("shoreline elevation of the wet body (rule in validation/sph/runup.py)",
                 fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7.5, loc="upper left")
    # profiles of the finest run against the measured ones
    sc = _scene(runs[-1])
    bed = bed_of(sc)
    dr = rows[-1]["dr"]
    frames = read_pvd(runs[-1] / "sph" / "fluid.pvd")
    times = np.array([f[0] for f in frames])
    prof = lab_profiles()
    xb = np.linspace(-12 * D, 10 * D, 160)
    bins = np.arange(float(sc["sph"]["x0"]), float(sc["sph"]["x1"]) + 2 * dr, 2 * dr)
    for j, T in enumerate(PROFILE_T):
        i = int(np.argmin(np.abs(times - T / ts)))
        m = meshio.read(frames[i][1])
        fl = np.asarray(m.point_data["kind"]) == 0
        eta = surface(np.asarray(m.points[fl, 0], float), np.asarray(m.points[fl, 1], float),
                      dr, bins)
        xc = 0.5 * (bins[1:] + bins[:-1])
        bx.plot(-xc / D, eta / D, color=f"C{j}", lw=1.2,
                label=f"SPH n = {rows[-1]['label']}, t√(g/d) = {times[i] * ts:.1f}")
        p = prof[prof[:, 0] == T]
        bx.plot(p[:, 1], p[:, 2], "o", color=f"C{j}", ms=2.5, mfc="none",
                label=f"measured, t√(g/d) = {T:.0f}")
    bx.plot(-xb / D, bed(xb) / D, color="0.4", lw=1.0, label="bed")
    bx.axvline(-float(sc["sph"]["x0"]) / D, color="0.6", ls=":", lw=1.0,
               label="interface (wave model seaward of it)")
    bx.set_xlim(12, -12)
    bx.set_ylim(-0.55, 0.75)
    bx.set_xlabel(r"$x/d$ from the still-water shoreline, positive offshore")
    bx.set_ylabel(r"$\eta/d$")
    bx.set_title("free surface on the slope, SPH (finest run) vs measured", fontsize=10)
    bx.grid(alpha=0.3)
    bx.legend(fontsize=7, loc="lower left", ncol=2)
    fig.suptitle("Solitary-wave run-up, H/d = 0.3, 1:19.85 beach, d = 0.1562 m", fontsize=11)
    save(fig, figure)


def run(ns: list[int], out: Path, sets: list[str], tag: str = "") -> list[Path]:
    """Run the scene at dr_for(n) for each n into out/n<n><tag> through the CLI."""
    return run_resolutions(SCENE, out, "n", dr_for, ns, sets, tag)


def main(argv: list[str] | None = None) -> None:
    ap, _ = study_parser(__doc__.split("\n\n")[0], [5, 10, 20], Path("out/runup"))
    a = ap.parse_args(argv)
    if a.cmd == "run":
        run(a.n, a.out, a.sets, a.tag)
    else:
        report(a.runs, a.figure)


if __name__ == "__main__":
    main()
