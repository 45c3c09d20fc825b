"""Structure of the figures (not pixels): `wavecouple plot`'s flume / pressure / gauges and
the study charts."""

from __future__ import annotations

import csv
import subprocess
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.collections import PathCollection  # noqa: E402

from wavecouple import plots  # noqa: E402

SCENE = """\
[scene]
name = "synthetic"
duration = 1.0
g = 9.81

[bathymetry]
points = [[-4.0, -0.5], [3.0, -0.5]]

[boussinesq]
model = "nwogu"
x0 = -4.0
x1 = 3.0
nx = 71
dt = 0.02
left = "sponge"
right = "sponge"
sponge = { left = 1.0, right = 3.0 }

[sph]
x0 = 0.5
x1 = 2.0
dr = 0.05
buffer_layers = 4
left = "open"
right = "wall"

[coupling]
mode = "one-way"

[[gauges]]
name = "g_m1"
x = -1.0

[[gauges]]
name = "g_1"
x = 1.0

# derived by the models at setup (not scene keys; units in the names):
#   sph.interface_x_m = 0.5
"""


def _run_folder(root: Path) -> Path:
    """A run folder with every output `plot` reads: scene, boussinesq.nc, two particle
    snapshots whose speeds differ tenfold, gauges.csv with its header rows."""
    import meshio
    import xarray as xr

    root.mkdir(parents=True, exist_ok=True)
    (root / "scene.resolved.toml").write_text(SCENE)
    x = np.linspace(-4.0, 3.0, 71)
    t = np.array([0.0, 0.5, 1.0])
    eta = 0.01 * np.sin(x[None, :] - t[:, None])
    xr.Dataset({"eta": (("t", "x"), eta)}, coords={"t": t, "x": x}).to_netcdf(
        root / "boussinesq.nc")
    (root / "sph").mkdir()
    xs, zs = np.meshgrid(np.arange(0.3, 2.0, 0.05), np.arange(-0.475, 0.0, 0.05))
    pts = np.c_[xs.ravel(), zs.ravel(), np.zeros(xs.size)]
    kind = np.where(pts[:, 0] < 0.5, 2, 0).astype(np.int32)
    entries = []
    for i, (tt, speed) in enumerate(((0.0, 0.01), (1.0, 0.1))):
        vel = np.zeros_like(pts)
        vel[:, 0] = speed * (1 + pts[:, 0])
        name = f"fluid_{i:05d}.vtu"
        meshio.write(root / "sph" / name, meshio.Mesh(
            pts, [("vertex", np.arange(len(pts)).reshape(-1, 1))],
            point_data={"velocity": vel, "pressure": 9810.0 * -pts[:, 1] * (1 + i),
                        "kind": kind}))
        entries.append(f'<DataSet timestep="{tt}" part="0" file="{name}"/>')
    (root / "sph" / "fluid.pvd").write_text(
        '<?xml version="1.0"?>\n<VTKFile type="Collection"><Collection>\n'
        + "\n".join(entries) + "\n</Collection></VTKFile>\n")
    with (root / "gauges.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["# free-surface elevation"])
        w.writerow(["# units", "s", "m", "m"])
        w.writerow(["# x_m", "", "-1.0", "1.0"])
        w.writerow(["# model", "", "boussinesq", "sph"])
        w.writerow(["t", "g_m1", "g_1"])
        for tt in np.linspace(0, 1, 11):
            w.writerow([tt, 0.02 * np.sin(6 * tt), 1e-5 + 1e-7 * tt])   # a 1e-5 offset
    return root


@pytest.fixture(scope="module")
def figs(tmp_path_factory):
    """The figures of one run folder, drawn once: the tests below only inspect them."""
    out = plots.figures(_run_folder(tmp_path_factory.mktemp("figs") / "run"), n_times=2)
    yield out
    for f in out.values():
        plt.close(f)


def _coloured(fig) -> list[PathCollection]:
    return [c for ax in fig.axes for c in ax.collections
            if isinstance(c, PathCollection) and c.get_array() is not None]


def test_layout_from_the_run_outputs(tmp_path: Path) -> None:
    lay = plots.read_layout(_run_folder(tmp_path / "run"))
    assert lay.interface_x == 0.5 and lay.mode == "one-way"
    assert lay.buffer == pytest.approx((0.3, 0.5))          # 4 layers of 0.05 m
    assert lay.wave_solution == (-4.0, 0.5)                 # not past the interface
    assert lay.walls == [2.0]
    assert lay.sponges == [(-4.0, -3.0), (0.0, 0.5)]      # clipped at the interface


def test_kind_codes_are_the_solvers() -> None:
    from components.sph import store

    assert (plots.FLUID, plots.BUFFER) == (store.FLUID, store.BUFFER)


def test_one_colour_norm_per_figure(figs) -> None:
    for key in ("flume", "pressure"):
        cols = _coloured(figs[key])
        assert len(cols) >= 4                        # 2 times x (flume, close-up)
        assert len({id(c.norm) for c in cols}) == 1, key
        norm = cols[0].norm
        assert all(norm.vmin <= c.get_array().min() and c.get_array().max() <= norm.vmax * 1.1
                   for c in cols)
        cbar_labels = [ax.get_ylabel() for ax in figs[key].axes]
        assert any("one scale for all panels" in s for s in cbar_labels), key
    # the slow and the fast snapshot share one scale: the slow one stays dark
    assert _coloured(figs["flume"])[0].norm.vmax > 0.1


def test_wave_model_line_ends_at_the_interface(figs) -> None:
    lines = [ln for ax in figs["flume"].axes for ln in ax.get_lines()
             if ln.get_color() == "tab:blue" and len(ln.get_xdata()) > 2]
    assert lines
    for ln in lines:
        xs = np.asarray(ln.get_xdata())
        assert xs.min() == pytest.approx(-4.0) and xs.max() <= 0.5 + 1e-9


def test_interface_and_buffer_are_marked(figs) -> None:
    text = " ".join(t.get_text() for t in figs["flume"].legends[0].get_texts())
    assert "interface x = 0.5 m" in text and "buffer" in text and "end wall x = 2 m" in text


def test_gauges_share_one_axis_without_offset(figs) -> None:
    fig = figs["gauges"]
    fig.canvas.draw()
    axes = [ax for ax in fig.axes if ax.get_ylabel()]
    assert len(axes) == 2 and len({ax.get_ylim() for ax in axes}) == 1
    for ax in axes:
        assert ax.yaxis.get_major_formatter().get_offset() == ""
        assert "(m)" in ax.get_ylabel()
    assert axes[-1].get_xlabel() == "t (s)"
    labels = " ".join(t.get_text() for ax in axes for t in ax.texts)
    assert "x = 1 m, measured in SPH" in labels


def test_plot_on_an_empty_folder_is_a_one_line_error(tmp_path: Path) -> None:
    r = subprocess.run([str(Path(sys.executable).parent / "wavecouple"), "plot", str(tmp_path)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode != 0
    assert len(r.stderr.strip().splitlines()) == 1 and str(tmp_path) in r.stderr
    (tmp_path / "sph").mkdir()
    (tmp_path / "sph" / "fluid.pvd").write_text("<VTKFile/>")         # no snapshot listed
    with pytest.raises(ValueError, match="no snapshot and no gauge record"):
        plots.plot_run(tmp_path)


def test_speed_accuracy_chart_is_cpu_time_with_a_key(tmp_path: Path, monkeypatch) -> None:
    from wavecouple.study import speed_accuracy

    root = Path(__file__).resolve().parents[2]
    csv_path = root / "benchmarks" / "results" / "study_case_a_quick_hdr2.csv"
    rows = speed_accuracy.read_rows(csv_path)
    seen = {}
    monkeypatch.setattr(plt.Figure, "savefig", lambda fig, *a, **k: seen.setdefault("fig", fig))
    speed_accuracy.chart(rows, tmp_path / "x.png", "t")
    fig = seen["fig"]
    cpu = {r["cpu_s"] for r in rows}
    wall_only = {r["wall_s"] for r in rows} - cpu
    drawn = [tuple(p) for ax in fig.axes for c in ax.collections for p in c.get_offsets()]
    assert drawn and all(x in cpu for x, _ in drawn)
    assert not any(x in wall_only for x, _ in drawn)
    assert all("CPU time" in ax.get_xlabel() for ax in fig.axes[:2])
    text = " ".join(t.get_text() for ax in fig.axes for t in ax.texts)
    for part in ("L0 / L1 / plan", "dr1 / dr2", "one-way-plan-dr1", "bsq-<model>"):
        assert part in text
    plt.close(fig)


def test_stability_maps_are_2d_and_explain_every_label(tmp_path: Path, monkeypatch) -> None:
    from wavecouple.study import stability

    rows = [{"name": f"p{i}", "model": "coupled", "x": x, "y": y, "label": lab,
             "detail": "", "wall_s": 1.0, "depth_m": 0.5}
            for i, (x, y, lab) in enumerate([(0.02, 2.5, "invalid"), (0.02, 20.0, "ok"),
                                             (0.1, 2.5, "invalid"), (0.1, 20.0, "invalid")])]
    seen = []
    monkeypatch.setattr(plt.Figure, "savefig", lambda fig, *a, **k: seen.append(fig))
    stability.maps(rows, tmp_path)
    (fig,) = seen
    ax = fig.axes[0]
    offsets = {tuple(p) for c in ax.collections for p in c.get_offsets()}
    assert offsets == {(r["x"], r["y"]) for r in rows}
    assert ax.get_xlabel() == "exchange window dt_Bsq = wave-model time step (s)"
    assert ax.get_ylabel() == "speed of sound c0 (m/s)"
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0.02", "0.1"]
    legend = " ".join(t.get_text() for t in fig.legends[0].get_texts())
    assert "invalid: not run: refused by the scene rules (c0 < 5 sqrt(g h)" in legend
    assert "[3]" in legend
    assert "c0 >= 5 sqrt(g h) = 11.1 m/s" in legend
    plt.close(fig)


def test_window_sweep_is_window_by_c0() -> None:
    from wavecouple.scene import load
    from wavecouple.study.stability import sph_sweep

    root = Path(__file__).resolve().parents[2]
    base = load(root / "configs" / "demo.toml")
    vs = sph_sweep(base, [base.sph.dr], [2.5, 20.0], [0.02, 0.1], duration=0.1)
    grid = {(v.scene["_axes"]["x"], v.scene["_axes"]["y"]) for v in vs if v.family == "window"}
    assert grid == {(0.02, 2.5), (0.02, 20.0), (0.1, 2.5), (0.1, 20.0)}
    assert all(v.scene["sph"]["c0"] == v.scene["_axes"]["y"] for v in vs)
    assert all(v.scene["coupling"]["sph_start_tolerance"] == 0.0 for v in vs)   # SPH steps


def test_wave_model_alone_ends_at_its_wall(tmp_path: Path) -> None:
    (tmp_path / "scene.resolved.toml").write_text(
        '[bathymetry]\npoints = [[-4.0, -0.5], [3.0, -0.5]]\n[coupling]\nmode = "none"\n'
        '[boussinesq]\nmodel = "fnl"\nx0 = -4.0\nx1 = 2.5\nleft = "sponge"\nright = "wall"\n'
        'sponge = { left = 1.0 }\n')
    lay = plots.read_layout(tmp_path, np.linspace(-4.0, 2.5, 66))
    assert lay.interface_x is None and lay.buffer is None
    assert lay.wave_solution == (-4.0, 2.5) and lay.walls == [2.5]
    assert lay.sponges == [(-4.0, -3.0)]
