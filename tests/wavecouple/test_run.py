"""End-to-end runs through the CLI and the run driver: outputs, transports, crash safety."""

from __future__ import annotations

import json
import signal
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
WAVECOUPLE = Path(sys.executable).parent / "wavecouple"
BSQ = ROOT / "configs" / "flat_bottom_bsq_only.toml"


def _run_cli(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([str(WAVECOUPLE), *args], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT)


def _bsq_gauges(out: Path, transport: str) -> np.ndarray:
    """The 1 s wave-model-only run's gauges over ``transport``, one column per gauge."""
    res = runmod.execute(load(BSQ, ["scene.duration=1.0"]), out, transport=transport)
    assert res.status == "completed", res.reason
    t, g = read_gauges(out / "gauges.csv")
    assert t.size == 51 and np.isclose(t[-1], 1.0)
    return np.column_stack([g[n] for n in sorted(g)])


@pytest.fixture(scope="module")
def bsq_library_gauges(tmp_path_factory: pytest.TempPathFactory) -> np.ndarray:
    """The reference: the same run with the services' code in this process (library)."""
    return _bsq_gauges(tmp_path_factory.mktemp("bsq") / "library", "library")


@pytest.mark.parametrize("transport", ["ipc", "tcp"])
def test_bsq_only_gauges_agree_over_transports(tmp_path: Path, transport: str,
                                               bsq_library_gauges: np.ndarray) -> None:
    """The issue's criterion: bit-identical or within 1e-12 m of the library transport."""
    np.testing.assert_allclose(_bsq_gauges(tmp_path / transport, transport),
                               bsq_library_gauges, rtol=0, atol=1e-12)


def test_outputs_follow_the_contract(tmp_path: Path) -> None:
    r = _run_cli("run", str(BSQ), "--out", str(tmp_path), "--set", "scene.duration=0.6")
    assert r.returncode == 0, r.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    for key in ("status", "wall_time_s", "sim_time_s", "exchange_windows", "bsq_steps",
                "sph_steps", "sph_particles", "jit_compile_s", "mass_error_rel", "versions"):
        assert key in s, key
    assert s["status"] == "completed" and s["exchange_windows"] == 30
    header = next(line for line in (tmp_path / "gauges.csv").read_text().splitlines()
                  if not line.startswith("#"))
    assert header == "t,g_m5,g_m2,g_m05,g_05,g_15,g_24"
    import xarray as xr

    with xr.open_dataset(tmp_path / "boussinesq.nc", decode_times=False) as ds:
        assert ds["eta"].dims == ("t", "x") and ds["eta"].attrs["units"] == "m"
        assert ds["u"].attrs["units"] == "m s-1" and ds.sizes["t"] == 7   # every 0.1 s
    again = load(tmp_path / "scene.resolved.toml")
    assert again.scene.duration == 0.6
    r = _run_cli("plot", str(tmp_path))
    assert r.returncode == 0 and (tmp_path / "gauges.png").exists()


def test_bad_scene_is_reported_with_key(tmp_path: Path) -> None:
    r = _run_cli("run", str(BSQ), "--out", str(tmp_path), "--set", "boussinesq.modl=fnl")
    assert r.returncode == 2 and "unknown key 'boussinesq.modl'" in r.stderr
    r = _run_cli("validate", str(BSQ), "--set", "coupling.mode=sideways")
    assert r.returncode == 2 and "coupling.mode = 'sideways'" in r.stderr


def _wait_rows(path: Path, n: int, timeout: float = 120.0) -> None:
    t_end = time.monotonic() + timeout
    while time.monotonic() < t_end:
        if path.exists() and len([r for r in path.read_text().splitlines()
                                  if not r.startswith("#")]) > n:
            return
        time.sleep(0.1)
    raise AssertionError(f"{path} never reached {n} rows")


def _valid_rows(path: Path) -> int:
    t, g = read_gauges(path)
    assert np.all(np.diff(t) > 0) and all(np.isfinite(v).all() for v in g.values())
    return t.size


@pytest.mark.parametrize("sig, why", [(signal.SIGINT, "SIGINT"), (signal.SIGTERM, "SIGTERM")])
def test_ctrl_c_interrupts_cleanly(tmp_path: Path, sig: int, why: str) -> None:
    """Ctrl-C, and SIGTERM (what a batch system sends at its time limit), end the run as
    interrupted with valid files and no orphans. The run gets SIGINT's default disposition,
    as from a terminal: a suite started in the background (`make test &`) hands its children
    SIGINT ignored, and a program honours that."""
    proc = subprocess.Popen([str(WAVECOUPLE), "run", str(BSQ), "--out", str(tmp_path),
                             "--set", "scene.duration=600"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    _wait_rows(tmp_path / "gauges.csv", 20)
    kids = psutil.Process(proc.pid).children(recursive=True)
    proc.send_signal(sig)
    try:
        proc.wait(30)
    except subprocess.TimeoutExpired:       # where it waits: every thread's stack (SIGUSR1)
        proc.send_signal(signal.SIGUSR1)
        time.sleep(1.0)
        proc.kill()
        _, err = proc.communicate()
        alive = [" ".join(k.cmdline())[-90:] for k in kids if k.is_running()]
        pytest.fail(f"no exit 30 s after {why}; children alive: {alive}; stderr:\n{err[-6000:]}")
    assert proc.returncode == (143 if sig == signal.SIGTERM else 130)   # 128 + the signal
    s = json.loads((tmp_path / "summary.json").read_text())
    assert s["status"] == "interrupted" and why in s["reason"]
    assert _valid_rows(tmp_path / "gauges.csv") >= 20
    time.sleep(0.5)
    assert not [k for k in kids if k.is_running() and k.status() != psutil.STATUS_ZOMBIE]


def test_killed_service_fails_the_run_fast(tmp_path: Path) -> None:
    proc = subprocess.Popen([str(WAVECOUPLE), "run", str(BSQ), "--out", str(tmp_path),
                             "--set", "scene.duration=600"], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _wait_rows(tmp_path / "gauges.csv", 20)
    service = next(k for k in psutil.Process(proc.pid).children(recursive=True)
                   if "broker.service" in " ".join(k.cmdline()))
    kill_fails_the_run(proc, service, "wave", tmp_path, 30)
    assert _valid_rows(tmp_path / "gauges.csv") >= 20


FB = ROOT / "configs" / "flat_bottom.toml"
PROGRESS_LINE = (r"t = \d+\.\d\d/0\.10 s \(\d+ %\), window \d+/5, \d+ SPH particles, "
                 r"\d+ SPH steps/s, ETA \d\d:\d\d:\d\d")


def test_progress_without_a_terminal(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Not on a terminal (CliRunner's streams): the compile line, its duration, plain
    progress lines; summary.json has the compile time of both services."""
    import re

    from typer.testing import CliRunner

    from wavecouple import progress
    from wavecouple.cli import app

    monkeypatch.setattr(progress, "LOG_EVERY_S", 0.0)       # a line every window
    r = CliRunner().invoke(app, ["run", str(FB), "--out", str(tmp_path), "--set",
                                 "sph.dr=0.02", "--set", "scene.duration=0.1"])
    assert r.exit_code == 0, r.output
    lines = r.stderr.splitlines()
    assert progress.COMPILING in lines[0]
    assert re.search(r"kernels ready in \d+\.\d s \(.*wave \d+\.\d s, sph \d+\.\d s\)",
                     lines[1]), lines[1]
    found = [ln for ln in lines[2:] if re.search(PROGRESS_LINE, ln)]
    assert found and "window 5/5" in found[-1] and "ETA 00:00:00" in found[-1], r.stderr
    s = json.loads((tmp_path / "summary.json").read_text())
    per = s["jit_compile_by_service_s"]
    assert set(per) == {"wave", "sph"} and all(v > 0 for v in per.values())  # own processes
    assert s["jit_compile_s"] == pytest.approx(sum(per.values()))


def test_log_progress_lines_follow_the_interval() -> None:
    """Plain lines: one per interval of the (injected) clock and the last window; steps/s
    and the ETA from the last interval."""
    import io
    from types import SimpleNamespace as W

    from wavecouple.progress import LogProgress

    now = [0.0]
    out = io.StringIO()
    p = LogProgress(out, every=10.0, now=lambda: now[0])
    p.begin(duration=2.0, n_windows=4, sph=True)
    p.compiling()
    now[0] = 1.0
    p.kernels_ready({"wave": 1.0, "sph": 2.0})
    for n, wall in enumerate([3.0, 6.0, 15.0, 20.0, 22.0]):
        now[0] = wall
        p.update(W(n=n, t=0.5 * n, sph_steps=100 * n, bsq_steps=25, sph_particles=1000))
    lines = out.getvalue().splitlines()
    assert lines[:2] == [
        "[00:00:00] compiling numerical kernels (first run only, cached afterwards) …",
        "[00:00:01] kernels ready in 1.0 s (compiling or loading from the cache: wave 1.0 s, "
        "sph 2.0 s)"]
    # window 0 (3 s) starts the first interval, window 2 (15 s) closes it: 300 SPH steps
    # and 1 s of simulated time in 12 s; the last window closes a shorter one
    assert lines[2] == ("[00:00:15] t = 1.00/2.00 s (50 %), window 2/4, 1000 SPH particles, "
                        "25 SPH steps/s, ETA 00:00:12")
    assert lines[3] == ("[00:00:22] t = 2.00/2.00 s (100 %), window 4/4, 1000 SPH particles, "
                        "100 SPH steps/s, ETA 00:00:00")
    assert len(lines) == 4


def test_version() -> None:
    from importlib.metadata import version

    from typer.testing import CliRunner

    from wavecouple.cli import app

    r = CliRunner().invoke(app, ["--version"])
    assert r.exit_code == 0 and r.output.strip() == f"wavecouple {version('wavecouple')}"


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_sigint_whose_exception_a_finaliser_dropped_still_ends_the_run() -> None:
    """A handler that fires inside a finaliser has its exception dropped: the run's
    SIGINT handler also sets an event, which the window loop turns into the interrupt
    (else the run would go on). SIGINT as from a terminal: a suite
    started in the background has it ignored, and then the run leaves it so."""
    from wavecouple import run as runmod

    class Finalised:
        def __del__(self) -> None:
            signal.raise_signal(signal.SIGINT)        # the handler's exception is dropped

    outer = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with runmod._interrupting_signals() as signals:
            f = Finalised()
            del f
            assert signals.interrupted.is_set() and not signals.terminated.is_set()
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        with runmod._interrupting_signals():
            assert signal.getsignal(signal.SIGINT) == signal.SIG_IGN
    finally:
        signal.signal(signal.SIGINT, outer)
