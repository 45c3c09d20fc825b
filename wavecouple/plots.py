"""`wavecouple plot DIR`: the paper's figures from a run's outputs.

- ``flume.png``    (Fig. 4/5a analogue) water height over the whole flume from the wave
                   model, with the SPH particles coloured by speed and velocity arrows, at
                   a few snapshot times;
- ``pressure.png`` (Fig. 5b analogue) the SPH pressure field at the same times;
- ``gauges.png``   gauge time series, with a reference run's gauges (``--reference DIR``).
Reads only the run outputs listed in wavecouple/outputs.py, so it works on any run folder,
even a crashed one.
"""

from __future__ import annotations

import csv
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# The particle kind codes of components/sph/store.py (point array `kind`), without importing
# the solver (numba) to draw a figure.
FLUID, BUFFER = 0, 2


def read_gauges(path: Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(t, {name: values}) of gauges.csv or probes.csv; the '#' header rows are skipped."""
    rows = [r for r in csv.reader(path.open()) if not (r and r[0].startswith("#"))]
    if not rows:
        raise ValueError(f"{path}: empty gauge file")
    names = rows[0][1:]
    data = np.array([[float(v) for v in r] for r in rows[1:] if r], dtype=float).reshape(
        -1, len(names) + 1)
    return data[:, 0], {n: data[:, i + 1] for i, n in enumerate(names)}


def read_pvd(path: Path) -> list[tuple[float, Path]]:
    if not path.exists():
        return []
    text = path.read_text()
    return [(float(t), path.parent / f)
            for t, f in re.findall(r'timestep="([^"]+)"[^>]*file="([^"]+)"', text)]


def _times(available: list[float], n: int) -> list[float]:
    if not available:
        return []
    idx = np.unique(np.linspace(0, len(available) - 1, min(n, len(available))).round().astype(int))
    return [available[i] for i in idx]


def _bed(run: Path) -> np.ndarray | None:
    import tomllib

    scene = run / "scene.resolved.toml"
    if scene.exists():
        return np.array(tomllib.loads(scene.read_text())["bathymetry"]["points"], dtype=float)
    return None


def gauge_meta(path: Path) -> dict[str, dict[str, str]]:
    """{name: {"units": .., "x_m": .., "model": ..}} from the '#' header rows of gauges.csv
    (older files have none: an empty dict)."""
    meta: dict[str, list[str]] = {}
    names: list[str] = []
    for row in csv.reader(path.open()):
        if row and row[0].startswith("#") and len(row) > 1:
            meta[row[0].lstrip("# ").strip()] = row[2:]
        elif row:
            names = row[1:]
            break
    return {n: {k: v[i] for k, v in meta.items() if i < len(v)} for i, n in enumerate(names)}


@dataclass
class Layout:
    """Where each model holds the solution in a run's flume (x in m)."""

    mode: str = "none"
    wave_model: str = ""
    wave: tuple[float, float] | None = None            # the wave model's grid
    wave_solution: tuple[float, float] | None = None   # where its eta is the run's answer
    interface_x: float | None = None
    buffer: tuple[float, float] | None = None          # the driven SPH buffer
    sph: tuple[float, float] | None = None
    dr: float | None = None                            # SPH particle spacing
    sponges: list[tuple[float, float]] = field(default_factory=list)
    walls: list[float] = field(default_factory=list)   # reflecting end walls


def _derived(text: str) -> dict[str, object]:
    """The commented block of values the models derived at setup (wavecouple/outputs.py)."""
    import json

    from wavecouple.outputs import DERIVED_MARK

    if DERIVED_MARK not in text:
        return {}
    out: dict[str, object] = {}
    for line in text.split(DERIVED_MARK, 1)[1].splitlines()[1:]:
        key, sep, value = line.lstrip("# ").partition(" = ")
        if sep:
            try:
                out[key.strip()] = json.loads(value)
            except ValueError:
                continue
    return out


def read_layout(run: Path, wave_x: np.ndarray | None = None) -> Layout:
    """The interface, buffer, sponges, walls and each model's extent, from
    scene.resolved.toml (its keys and the derived ``sph.interface_x_m``) and, for the wave
    model's grid, boussinesq.nc's x when given."""
    import tomllib

    path = Path(run) / "scene.resolved.toml"
    lay = Layout()
    if not path.exists():
        if wave_x is not None and wave_x.size:
            lay.wave = lay.wave_solution = (float(wave_x[0]), float(wave_x[-1]))
        return lay
    text = path.read_text()
    raw, derived = tomllib.loads(text), _derived(text)
    pts = raw.get("bathymetry", {}).get("points") or [[0.0, 0.0]]
    lay.mode = str(raw.get("coupling", {}).get("mode", "none"))
    b, s = raw.get("boussinesq"), raw.get("sph")
    if b is not None:
        lay.wave_model = str(b.get("model", ""))
        if wave_x is not None and wave_x.size:
            lay.wave = (float(wave_x[0]), float(wave_x[-1]))
        else:
            lay.wave = (float(b.get("x0", pts[0][0])), float(b.get("x1", pts[-1][0])))
        widths = b.get("sponge") or {}
        if b.get("left") == "sponge" and widths.get("left"):
            lay.sponges.append((lay.wave[0], lay.wave[0] + float(widths["left"])))
        if b.get("right") == "sponge" and widths.get("right"):
            lay.sponges.append((lay.wave[1] - float(widths["right"]), lay.wave[1]))
        if b.get("left") == "wall":
            lay.walls.append(lay.wave[0])
        if b.get("right") == "wall":
            lay.walls.append(lay.wave[1])
    if s is not None:
        lay.sph = (float(s["x0"]), float(s["x1"]))
        lay.dr = float(s["dr"]) if s.get("dr") else None
        if s.get("right") == "wall":
            lay.walls.append(lay.sph[1])
        if s.get("left") == "wall":
            lay.walls.append(lay.sph[0])
        if b is not None and lay.mode != "none":
            xi = float(derived.get("sph.interface_x_m", s["x0"]))   # type: ignore[arg-type]
            lay.interface_x = xi
            lay.buffer = (xi - int(s.get("buffer_layers", 6)) * float(s["dr"]), xi)
    if lay.wave is not None:
        x0, x1 = lay.wave
        if lay.interface_x is not None:
            x1 = min(x1, lay.interface_x)        # SPH is the solution past the interface
        x1 = min([x1] + [w for w in lay.walls if w > x0])      # nothing past an end wall
        lay.wave_solution = (x0, x1)
        lay.sponges = [(max(a, x0), min(b, x1)) for a, b in lay.sponges if a < x1 and b > x0]
    return lay


def _gauge_meta_from_scene(run: Path, lay: Layout) -> dict[str, dict[str, str]]:
    """gauge_meta for a gauges.csv without header rows: x from the scene, the model from
    the side of the interface (SPH past it)."""
    import tomllib

    path = run / "scene.resolved.toml"
    if not path.exists():
        return {}
    out = {}
    for gauge in tomllib.loads(path.read_text()).get("gauges", []):
        x = float(gauge["x"])
        sph = lay.sph is not None and (lay.interface_x is None or x > lay.interface_x) \
            and lay.sph[0] <= x <= lay.sph[1]
        out[gauge["name"]] = {"x_m": f"{x:g}", "model": "sph" if sph else "boussinesq"}
    return out


def _mark_layout(ax, lay: Layout) -> None:
    for a, b in lay.sponges:
        ax.axvspan(a, b, color="0.85", lw=0, zorder=0)
    if lay.buffer is not None:
        ax.axvspan(*lay.buffer, color="tab:orange", alpha=0.3, lw=0, zorder=0)
    if lay.interface_x is not None:
        ax.axvline(lay.interface_x, color="tab:red", lw=1.0, ls="--", zorder=1)
    for w in lay.walls:
        ax.axvline(w, color="k", lw=2.0, zorder=1)


def _legend_handles(lay: Layout, has_wave: bool, has_sph: bool, has_walls: bool = False,
                    cmap: str = "viridis") -> list:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    h: list = []
    if has_wave and lay.wave_solution is not None:
        a, b = lay.wave_solution
        name = f" ({lay.wave_model})" if lay.wave_model else ""
        h.append(Line2D([], [], color="tab:blue", lw=1.4,
                        label=f"wave model{name} $\\eta$, where it is the solution: "
                              f"x = {a:g} to {b:g} m"))
    if lay.interface_x is not None:
        h.append(Line2D([], [], color="tab:red", lw=1.0, ls="--",
                        label=f"coupling interface x = {lay.interface_x:g} m"))
    if lay.buffer is not None:
        h.append(Patch(color="tab:orange", alpha=0.3,
                       label=f"SPH buffer driven by the wave model, x = {lay.buffer[0]:g} "
                             f"to {lay.buffer[1]:g} m (grey particles)"))
    if lay.sponges:
        h.append(Patch(color="0.85", label="wave-model sponge (absorbing layer)"))
    if lay.walls:
        h.append(Line2D([], [], color="k", lw=2.0,
                        label="end wall x = " + ", ".join(f"{w:g}" for w in sorted(set(lay.walls)))
                              + " m"))
    if has_sph:
        h.append(Line2D([], [], ls="", marker="o", ms=3, color=plt.get_cmap(cmap)(0.6),
                        label="SPH fluid particles (colour: see the bar)"))
    if has_walls:
        h.append(Line2D([], [], ls="", marker="o", ms=2, color="0.25",
                        label="SPH wall particles"))
    return h


def _snapshots(snaps: list[tuple[float, Path]], times: list[float]) -> dict[float, dict]:
    """Each chosen time's particles: x, z, velocity, pressure, kind (meshio)."""
    import meshio

    at = dict(snaps)
    out = {}
    for t in times:
        if t in at:
            m = meshio.read(at[t])
            kind = m.point_data.get("kind")
            out[t] = {"x": m.points[:, 0], "z": m.points[:, 1],
                      "vel": np.asarray(m.point_data["velocity"], dtype=float),
                      "p": np.asarray(m.point_data["pressure"], dtype=float),
                      "kind": (np.asarray(kind) if kind is not None
                               else np.zeros(m.points.shape[0], dtype=int))}
    return out


def _norms(parts: dict[float, dict]):
    """One colour scale per figure over every snapshot shown: speed 0 to the largest 99th
    percentile of the fluid particles, pressure from the smallest 1st to the largest 99th."""
    from matplotlib.colors import Normalize

    speeds = [np.hypot(d["vel"][:, 0], d["vel"][:, 1])[d["kind"] == FLUID]
              for d in parts.values()]
    press = [d["p"][d["kind"] == FLUID] for d in parts.values()]
    speeds = [v for v in speeds if v.size]
    press = [v for v in press if v.size]
    vmax = max([float(np.percentile(v, 99)) for v in speeds] + [1e-6])
    p0 = min([float(np.percentile(v, 1)) for v in press] + [0.0])
    p1 = max([float(np.percentile(v, 99)) for v in press] + [p0 + 1.0])
    return Normalize(0.0, vmax), Normalize(p0, p1)


def plot_run(run: Path, reference: Path | None = None, n_times: int = 4) -> list[Path]:
    """Write the figures into ``run``; returns their paths (ValueError when there is
    nothing to draw)."""
    run = Path(run)
    written = []
    for name, fig in figures(run, reference, n_times).items():
        path = run / f"{name}.png"
        fig.savefig(path, dpi=130)
        plt.close(fig)
        written.append(path)
    return written


def figures(run: Path, reference: Path | None = None, n_times: int = 4) -> dict[str, Any]:
    """{"flume" | "pressure" | "gauges": matplotlib Figure} of a run folder, not saved."""
    run = Path(run)
    written: dict[str, Any] = {}
    bed = _bed(run)
    nc = run / "boussinesq.nc"
    ds = None
    if nc.exists():
        import xarray as xr

        ds = xr.open_dataset(nc, decode_times=False)
    try:
        lay = read_layout(run, ds["x"].values if ds is not None else None)
        written.update(_flume_figures(run, ds, bed, lay, n_times))
        written.update(_gauge_figure(run, reference, lay))
    finally:
        if ds is not None:
            ds.close()
    if not written:
        raise ValueError(f"{run}: no snapshot and no gauge record to plot")
    return written


def _dot_size(fig, dots: list, dr: float) -> None:
    """Particle markers one spacing dr across on each laid-out panel's larger scale (x or
    z), so that the fluid reads as a continuum, not as rows with gaps."""
    fig.canvas.draw()
    for c in dots:
        ax = c.axes
        box = ax.get_window_extent()
        (x0, x1), (z0, z1) = ax.get_xlim(), ax.get_ylim()
        pt_per_m = 72.0 / fig.dpi * max(box.width / (x1 - x0), box.height / (z1 - z0))
        c.set_sizes([max(0.5, (1.3 * dr * pt_per_m) ** 2)])


def _flume_figures(run: Path, ds, bed: np.ndarray | None, lay: Layout,
                   n_times: int) -> dict[str, Any]:
    """flume.png and pressure.png: per snapshot time, the whole flume (left) and the SPH
    region close up (right), on one colour scale and one z axis for the whole figure."""
    snaps = read_pvd(run / "sph" / "fluid.pvd")
    walls = dict(read_pvd(run / "sph" / "walls.pvd"))
    t_avail = [t for t, _ in snaps] if snaps else (list(ds["t"].values) if ds is not None else [])
    times = _times(t_avail, n_times)
    if not times:
        return []
    parts = _snapshots(snaps, times)
    speed_norm, p_norm = _norms(parts)
    z_top = max([float(d["z"].max()) for d in parts.values()] + [0.0])
    if ds is not None:
        z_top = max(z_top, float(np.nanmax(ds["eta"].values)))
    z_bot = float(bed[:, 1].min()) - 0.05 if bed is not None else None
    zoom = None
    if parts:
        xs = np.concatenate([d["x"] for d in parts.values()])
        x0, x1 = float(xs.min()), float(xs.max())
        if lay.buffer is not None:
            x0 = min(x0, lay.buffer[0])
        pad = 0.08 * (x1 - x0)
        zoom = (x0 - pad, x1 + pad)
    written: dict[str, Any] = {}
    for key in ("flume", "pressure"):
        ncol = 2 if zoom is not None else 1
        fig, axes = plt.subplots(len(times), ncol, figsize=(14 if ncol == 2 else 12,
                                                            1.9 * len(times) + 1.6),
                                 squeeze=False, sharex="col", sharey=True,
                                 layout="constrained",
                                 gridspec_kw={"width_ratios": [2.2, 1][:ncol]})
        norm, cmap = (speed_norm, "viridis") if key == "flume" else (p_norm, "cividis")
        q = None
        dots = []
        for row, t in zip(axes, times, strict=True):
            for j, ax in enumerate(row):
                _mark_layout(ax, lay)
                if bed is not None:
                    ax.fill_between(bed[:, 0], bed[:, 1], bed[:, 1].min() - 0.05, color="0.6",
                                    lw=0)
                if ds is not None and lay.wave_solution is not None:
                    k = int(np.argmin(np.abs(ds["t"].values - t)))
                    x = ds["x"].values
                    sel = (x >= lay.wave_solution[0] - 1e-9) & (x <= lay.wave_solution[1] + 1e-9)
                    ax.plot(x[sel], ds["eta"].values[k][sel], color="tab:blue", lw=1.2)
                if t in walls and walls[t].exists():
                    import meshio

                    w = meshio.read(walls[t])
                    ax.scatter(w.points[:, 0], w.points[:, 1], s=0.5, color="0.25", lw=0)
                d = parts.get(t)
                if d is None:
                    continue
                fl, buf = d["kind"] == FLUID, d["kind"] == BUFFER
                dots.append(ax.scatter(d["x"][buf], d["z"][buf], s=1, color="0.5", lw=0))
                c = (np.hypot(d["vel"][fl, 0], d["vel"][fl, 1]) if key == "flume"
                     else d["p"][fl])
                dots.append(ax.scatter(d["x"][fl], d["z"][fl], c=c, s=1, cmap=cmap, norm=norm,
                                       lw=0))
                if key == "flume" and j == ncol - 1:
                    xs_, zs_, v = d["x"][fl], d["z"][fl], d["vel"][fl]
                    step = max(1, xs_.size // 300)
                    q = ax.quiver(xs_[::step], zs_[::step], v[::step, 0], v[::step, 1],
                                  angles="xy", scale_units="x",
                                  scale=norm.vmax / (0.06 * (zoom[1] - zoom[0])),
                                  width=0.002, color="k", alpha=0.6)
            row[0].set_ylabel("z (m)")
            row[0].set_title(f"t = {t:.2f} s", fontsize=9, loc="left")
            if ncol == 2:
                row[1].set_title(f"t = {t:.2f} s, SPH region", fontsize=9, loc="left")
                row[1].set_xlim(*zoom)
        if q is not None:
            # the key sits above the first close-up, right of its title (inside it, the
            # scene's structures above the still level, e.g. case B's blocks, cover it),
            # on an empty quiver of the same scale
            q = axes[0, -1].quiver([np.nan], [np.nan], [0.0], [0.0], angles="xy",
                                   scale_units="x", scale=q.scale, width=0.002, color="k",
                                   alpha=0.6)
            axes[0, -1].quiverkey(q, 0.45, 1.055, norm.vmax,
                                  f"{norm.vmax:.2g} m/s (arrow scale of every panel)",
                                  labelpos="E", coordinates="axes",
                                  fontproperties={"size": 7})
        if z_bot is not None:
            axes[0, 0].set_ylim(z_bot, z_top + 0.05)
        if parts:
            from matplotlib.cm import ScalarMappable

            label = ("SPH particle speed |u| (m/s)" if key == "flume"
                     else "SPH pressure p (Pa)") + ", one scale for all panels"
            fig.colorbar(ScalarMappable(norm, cmap), ax=axes.ravel().tolist(), label=label,
                         pad=0.01, aspect=40)
        for ax in axes[-1]:
            ax.set_xlabel("x (m)")
        title = {"flume": "Water surface over the flume" + (" and SPH velocity" if parts else ""),
                 "pressure": "SPH pressure field"}[key]
        has_walls = any(t in walls for t in parts)
        fig.legend(handles=_legend_handles(lay, ds is not None, bool(parts), has_walls, cmap),
                   loc="outside upper center", ncol=3, fontsize=8, frameon=False,
                   title=title, title_fontproperties={"size": 11})
        _dot_size(fig, dots, lay.dr or 0.01)
        written[key] = fig
        if not parts:
            break                    # no particles: the pressure figure would be empty
    return written


def _gauge_figure(run: Path, reference: Path | None, lay: Layout) -> dict[str, Any]:
    """Gauge time series on one shared eta axis (no per-panel offset: a 1e-5 ripple stays
    a ripple), each panel naming its gauge's x and the model that measured it."""
    gpath = run / "gauges.csv"
    if not gpath.exists():
        return {}
    t, g = read_gauges(gpath)
    ref = read_gauges(reference / "gauges.csv") if reference is not None else None
    meta = gauge_meta(gpath) or _gauge_meta_from_scene(run, lay)
    names = list(g)
    if not names:
        return {}
    fig, axes = plt.subplots(len(names), 1, figsize=(11, 1.6 * len(names) + 0.8),
                             squeeze=False, sharex=True, sharey=True, layout="constrained")
    for ax, name in zip(axes[:, 0], names, strict=True):
        ax.plot(t, g[name], lw=1.0, label="this run")
        if ref is not None and name in ref[1]:
            # the folder's name only: a figure shown in the docs names no path outside them
            ax.plot(ref[0], ref[1][name], lw=0.9, ls="--",
                    label=f"reference ({Path(reference).name})")
        m = meta.get(name, {})
        where = f", x = {float(m['x_m']):g} m" if m.get("x_m") else ""
        model = {"boussinesq": "wave model", "sph": "SPH"}.get(m.get("model", ""),
                                                              m.get("model", ""))
        ax.text(0.005, 0.95, f"{name}{where}" + (f", measured in {model}" if model else ""),
                transform=ax.transAxes, fontsize=8, va="top",
                bbox={"fc": "white", "ec": "none", "alpha": 0.8, "pad": 1})
        ax.set_ylabel("$\\eta$ (m)")
        ax.ticklabel_format(axis="y", style="plain", useOffset=False)
        ax.grid(alpha=0.3)
    peak = max([float(np.nanmax(np.abs(v))) for v in g.values() if v.size] + [0.0])
    if ref is not None:
        peak = max([peak] + [float(np.nanmax(np.abs(v))) for n, v in ref[1].items()
                             if n in g and v.size])
    if peak > 0:
        axes[0, 0].set_ylim(-1.15 * peak, 1.15 * peak)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel("t (s)")
    fig.suptitle("Free-surface elevation $\\eta$ at the gauges (one $\\eta$ scale for all)",
                 fontsize=10)
    return {"gauges": fig}
