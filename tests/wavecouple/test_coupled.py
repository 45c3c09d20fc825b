"""Coupled runs end to end (real wave model + real SPH): transports, restart, crashes."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from wavecouple import run as runmod
from wavecouple.plots import read_gauges
from wavecouple.scene import load

from .service_kill import kill_fails_the_run

ROOT = Path(__file__).resolve().parents[2]
FB = ROOT / "configs" / "flat_bottom.toml"
WAVECOUPLE = Path(sys.executable).parent / "wavecouple"
# a coarse, short version of seed case A: ~3 300 particles, a few windows; SPH steps from
# t = 0 (the wave reaches it only after ~3 s)
COARSE = ["sph.dr=0.02", "output.every=0.02", "coupling.sph_start_tolerance=0"]


def _gauges(out: Path) -> np.ndarray:
    t, g = read_gauges(out / "gauges.csv")
    return np.column_stack([t] + [g[k] for k in sorted(g)])


def test_coupled_gauges_agree_over_library_ipc_tcp(tmp_path: Path) -> None:
    scene = load(FB, [*COARSE, "scene.duration=0.1"])
    runs = {}
    for transport in ("library", "ipc", "tcp"):
        res = runmod.execute(scene, tmp_path / transport, transport=transport)
        assert res.status == "completed", res.reason
        runs[transport] = _gauges(tmp_path / transport)
    assert runs["library"].shape == (6, 7)
    # bit-identical or within 1e-12 m (the in-process run and the service processes may
    # compile the wave model's kernels differently)
    np.testing.assert_allclose(runs["ipc"], runs["library"], rtol=0, atol=1e-12)
    assert np.array_equal(runs["ipc"], runs["tcp"])            # same service processes
    s = json.loads((tmp_path / "ipc" / "summary.json").read_text())
    assert s["exchange_windows"] == 5 and s["sph_steps"] > 5 and s["sph_particles"]["max"] > 3000
    assert (tmp_path / "ipc" / "sph" / "fluid.pvd").exists()
    assert (tmp_path / "ipc" / "sph" / "walls.vtu").exists()


def test_restart_gives_the_same_gauges(tmp_path: Path) -> None:
    over = [*COARSE, "scene.duration=0.2", "coupling.checkpoint_every=4",
            "probes=[{name = 'p1', x = 1.0, z = -0.25}, {name = 'p2', x = 2.0, z = -0.45}]"]
    straight = runmod.execute(load(FB, over), tmp_path / "straight", transport="library")
    assert straight.status == "completed", straight.reason
    part = runmod.execute(load(FB, over), tmp_path / "cut", transport="library",
                          stop_after_windows=6)
    assert part.status == "interrupted"
    resumed = runmod.restart(tmp_path / "cut", transport="library")
    assert resumed.status == "completed", resumed.reason
    a, b = _gauges(tmp_path / "straight"), _gauges(tmp_path / "cut")
    assert a.shape == b.shape
    assert np.max(np.abs(a - b)) <= 1e-10
    # pressure probes: the same after the restart, and hydrostatic in still water (the
    # wave reaches SPH only after ~4 s): rho0 g depth within 6 % at this coarse h/dr = 25
    # (measured +4.5 %; the same probes in the closed hydrostatic tank read +3.5..4 % at
    # h/dr = 25 and -2..+0.4 % at h/dr = 50, docs/results.md)
    tp, p = read_gauges(tmp_path / "straight" / "probes.csv")
    tq, q = read_gauges(tmp_path / "cut" / "probes.csv")
    assert tp.shape == tq.shape == (a.shape[0],)
    for name, depth in (("p1", 0.25), ("p2", 0.45)):
        assert np.max(np.abs(p[name] - q[name])) <= 1e-6
        assert np.median(p[name][1:]) == pytest.approx(1000.0 * 9.81 * depth, rel=0.06)


def test_killing_the_sph_service_fails_the_run_and_stops_the_wave_model(tmp_path: Path) -> None:
    proc = subprocess.Popen([str(WAVECOUPLE), "run", str(FB), "--out", str(tmp_path), "--set",
                             "sph.dr=0.02", "--set",
                             "scene.duration=100"], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    gauges = tmp_path / "gauges.csv"
    t_end = time.monotonic() + 300
    def data_rows() -> int:                 # the header's '#' lines and its column names
        lines = gauges.read_text().splitlines() if gauges.exists() else []
        return max(0, sum(1 for ln in lines if not ln.startswith("#")) - 1)

    while time.monotonic() < t_end and data_rows() < 4:
        time.sleep(0.2)
    kids = psutil.Process(proc.pid).children(recursive=True)
    sph = next(k for k in kids if "sph" in " ".join(k.cmdline()))
    kill_fails_the_run(proc, sph, "sph", tmp_path, 60)
    rows = _gauges(tmp_path)
    assert rows.shape[0] >= 4 and np.all(np.isfinite(rows))
    time.sleep(1.0)
    assert not [k for k in kids if k.is_running() and k.status() != psutil.STATUS_ZOMBIE]


@pytest.mark.parametrize("mode", ["two-way", "implicit"])
def test_feedback_modes_run(tmp_path: Path, mode: str) -> None:
    scene = load(ROOT / "configs" / "flat_bottom_two_way.toml",
                 [*COARSE, "scene.duration=0.1", f"coupling.mode={mode}"])
    res = runmod.execute(scene, tmp_path, transport="library")
    assert res.status == "completed", res.reason
    c = res.summary["coupling"]
    assert c["unconverged_windows"] == 0
    if mode == "implicit":
        assert c["iterations"] <= 5 * 5


def test_coupled_run_completes_beside_four_cpu_burners(tmp_path: Path) -> None:
    """A user's first run must not fail because their machine is busy: the coupled demo,
    services as subprocesses, SPH stepping from ~0.9 s, while 4 processes burn the 2 cores
    (each stops by itself after 180 s; killed when the run ends)."""
    burn = "import time\nt = time.time()\nwhile time.time() - t < 180: pass"
    burners = [subprocess.Popen([sys.executable, "-c", burn]) for _ in range(4)]
    try:
        proc = subprocess.run([str(WAVECOUPLE), "run", str(ROOT / "configs" / "demo.toml"),
                               "--out", str(tmp_path), "--set", "sph.dr=0.05", "--set",
                               "scene.duration=1.5"], cwd=ROOT, capture_output=True, text=True,
                              timeout=400)
    finally:
        for b in burners:
            b.kill()
            b.wait()
    assert proc.returncode == 0, proc.stderr[-2000:]
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "completed" and s["sph_steps"] > 100, s
