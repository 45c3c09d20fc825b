"""The MPI SPH service behind the ParticleModel interface, started as `wavecouple run`
starts it for sph.ranks = 2 (the venv's mpiexec as the launcher's prefix).

Oracles: the serial service in this process on the same scene (particles, probes, mass);
a rank killed with SIGKILL is ServiceDied for the client within seconds and leaves no rank
behind.
"""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import psutil
import pytest

from broker.errors import ServiceDied
from broker.launcher import Launcher
from components.sph.mpi.launch import DEFAULT_TARGET, mpiexec, sph_launch
from components.sph.service import SPHService
from interfaces.particle_model import ParticleModelClient
from validation.sph.scenes import dam_break_scene


def _scene(ranks: int) -> dict:
    sc = dam_break_scene(0.2, 10)
    sc["sph"]["ranks"] = ranks
    return sc


def test_every_interface_method_runs_on_every_rank():
    """A method rank 0 ran alone would leave the workers out of its collectives."""
    from components.sph.mpi.service import MPISPHService

    for name in ParticleModelClient.INTERFACE.methods:
        assert name in vars(MPISPHService), name
        assert getattr(MPISPHService, name).on_every_rank, name


def test_launch_refuses_what_it_cannot_start():
    assert sph_launch(1, DEFAULT_TARGET, "library", None) == {"target": DEFAULT_TARGET}
    with pytest.raises(ValueError, match="coupling.transport = 'inproc'"):
        sph_launch(2, DEFAULT_TARGET, "inproc", None)
    assert sph_launch(2, DEFAULT_TARGET, "ipc", "@sph") == {"target": DEFAULT_TARGET}
    assert sph_launch(2, DEFAULT_TARGET, "tcp", None)["prefix"] == [str(mpiexec()), "-n", "2"]


def test_two_rank_service_answers_as_the_serial_one(start_two_ranks):
    serial = SPHService()
    serial.setup(_scene(1))
    serial.advance(0.1)
    with Launcher() as launcher:
        sph = start_two_ranks(launcher)
        info = sph.setup(_scene(2))
        assert info.n_particles == serial._n_active()
        rep = sph.advance(0.1)
        assert rep.n_particles == info.n_particles and abs(rep.t - 0.1) < 1e-12
        a, b = serial.particles(), sph.particles()
        order = np.argsort(a.id)
        np.testing.assert_array_equal(b.id, a.id[order])     # every id once, id order
        np.testing.assert_allclose(b.x, a.x[order], rtol=0, atol=1e-9)
        np.testing.assert_allclose(b.z, a.z[order], rtol=0, atol=1e-9)
        assert sph.wall_particles().id.size == serial.wall_particles().id.size
        x = np.array([0.05, 0.15, 0.3, 0.6])
        z = np.full(4, 0.005)
        np.testing.assert_allclose(sph.sample_pressure(x, z), serial.sample_pressure(x, z),
                                   rtol=1e-6, atol=1e-3)
        np.testing.assert_allclose(sph.sample_eta(x), serial.sample_eta(x), atol=1e-6)
        d = sph.diagnostics()
        ds = serial.diagnostics()
        assert d["n_fluid"] == ds["n_fluid"] and d["n_wall"] == ds["n_wall"]
        assert d["mass"] == pytest.approx(ds["mass"], rel=1e-12)
        assert d["energy"]["kinetic"] == pytest.approx(ds["energy"]["kinetic"], rel=1e-6)
        assert d["mpi"]["ranks"] == 2 and len(set(d["mpi"]["pids"])) == 2
        with pytest.raises(Exception, match="sample_pressure: x and z differ in shape"):
            sph.sample_pressure(x, z[:2])
        sph.advance(0.12)                   # the ranks carry on after a refused call
        sph.finalize()


def test_checkpoint_restores_bit_identically_on_as_many_ranks(start_two_ranks):
    with Launcher() as launcher:
        sph = start_two_ranks(launcher)
        sph.setup(_scene(2))
        sph.advance(0.05)
        ck = sph.checkpoint()
        assert ck["mpi"]["ranks"] == 2 and sum(ck["mpi"]["counts"]) == ck["store"]["n"]
        sph.advance(0.08)
        a = sph.particles()
        sph.finalize()
    with Launcher() as launcher:
        sph = start_two_ranks(launcher)
        sph.setup(_scene(2))
        bad = {**ck, "mpi": {**ck["mpi"], "ranks": 3}}
        with pytest.raises(Exception, match="made on 3 ranks, this service runs on 2"):
            sph.restore(bad)
        broken = {**ck, "store": {**ck["store"], "x": ck["store"]["x"].copy()}}
        broken["store"]["x"][-1] = np.nan           # in the last rank's part only
        with pytest.raises(Exception, match="store.x: not finite"):
            sph.restore(broken)
        sph.restore(ck)
        sph.advance(0.08)
        b = sph.particles()
    for f in ("id", "x", "z", "u", "w", "pressure", "density"):
        np.testing.assert_array_equal(getattr(b, f), getattr(a, f), err_msg=f)
    serial = SPHService()
    serial.setup(_scene(1))
    with pytest.raises(ValueError, match="keys"):
        serial.restore(ck)                  # a 2-rank checkpoint is not a 1-rank one


def test_killing_one_rank_is_service_died_and_ends_the_others(start_two_ranks):
    with Launcher() as launcher:
        sph = start_two_ranks(launcher)
        sph.setup(_scene(2))
        pids = sph.diagnostics()["mpi"]["pids"]
        os.kill(pids[1], signal.SIGKILL)
        t0 = time.monotonic()
        with pytest.raises(ServiceDied):
            for _ in range(200):
                sph.advance(sph.diagnostics()["t"] + 0.002)
        assert time.monotonic() - t0 < 15.0
        deadline = time.monotonic() + 10.0
        while time.monotonic() < deadline and any(psutil.pid_exists(p) and psutil.Process(
                p).status() != psutil.STATUS_ZOMBIE for p in pids):
            time.sleep(0.1)
        alive = [p for p in pids if psutil.pid_exists(p)
                 and psutil.Process(p).status() != psutil.STATUS_ZOMBIE]
        assert alive == []


def test_a_stopped_job_ends_without_mpi_abort(start_two_ranks, tmp_path):
    """The launcher stops the job with SIGTERM to all its processes: rank 0 tells the
    workers to exit and they end as MPI programs do. Were a worker to abort the job on its
    own SIGTERM, hydra's proxies would be killed before removing their topology files
    (/tmp/hydra_hwloc_xmlfile_*, one left in /tmp per job)."""
    with Launcher(log_dir=tmp_path) as launcher:
        sph = start_two_ranks(launcher)
        sph.setup(_scene(2))
        sph.advance(0.01)
        proc = launcher.started[-1].process
    assert proc.poll() is not None
    log = proc.log_path.read_text()
    assert "aborting the MPI job" not in log, log
    assert "BAD TERMINATION" not in log, log


def test_registered_by_name_over_curve(mpiexec_fixture, tmp_path, monkeypatch):
    """docs/cluster.md section 6: the ranks started by the MPI launcher (here the venv's
    mpiexec in place of srun/mpirun) register rank 0 under its name; the run connects by
    name over CurveZMQ tcp and sees one service."""
    import socket

    from broker import keys
    from broker.launcher import ServiceProcess
    from broker.registry import RegistryClient
    from components.sph.mpi.launch import MPI_TARGET

    monkeypatch.setenv("WAVECOUPLE_KEYS", str(tmp_path / "keys"))   # the user's own keys
    with socket.socket() as sk:
        sk.bind(("127.0.0.1", 0))
        reg_ep = f"tcp://127.0.0.1:{sk.getsockname()[1]}"
    registry = ServiceProcess("broker.naming:RegistryService", name="broker", bind=reg_ep,
                              log_dir=tmp_path)
    svc = None
    try:
        svc = ServiceProcess(MPI_TARGET, name="sph-mpi", bind="tcp://127.0.0.1:0",
                             log_dir=tmp_path, env={"NUMBA_NUM_THREADS": "1"},
                             extra_args=["--register", registry.endpoint],
                             prefix=[str(mpiexec()), "-n", "2"], forks=True)
        deadline = time.monotonic() + 20
        names: list[str] = []
        while time.monotonic() < deadline and "sph-mpi" not in names:
            with RegistryClient.connect(registry.endpoint, connect_timeout=3.0,
                                        curve=keys.user_client_curve()) as reg:
                names = [e.name for e in reg.list_services()]
            time.sleep(0.1)
        assert names.count("sph-mpi") == 1          # rank 0 only
        with Launcher(broker=registry.endpoint) as launcher:
            sph = launcher.start(ParticleModelClient, DEFAULT_TARGET, name="sph",
                                 connect="@sph-mpi")
            sph.setup(_scene(2))
            assert sph.advance(0.01).t == pytest.approx(0.01)
            assert sph.diagnostics()["mpi"]["ranks"] == 2
    finally:
        if svc is not None:
            svc.stop()
        registry.stop()



def test_cli_coupled_run_with_sph_ranks_2(mpiexec_fixture, tmp_path):
    """`wavecouple run --sph-ranks 2` end to end on the coupled demo: the wave enters SPH
    through the open boundary on rank 0 and the run completes; the snapshots are gathered
    to rank 0 with every particle. (That 2 ranks give the serial numbers through the open
    boundary is test_mpi_open_boundary.py's; on this scene, 4 s, the gauges agreed to
    1.5e-10 m: docs/results.md section 5.)"""
    import json
    import subprocess
    import sys
    from pathlib import Path

    import meshio

    root = Path(__file__).resolve().parents[3]
    exe = Path(sys.executable).parent / "wavecouple"
    out = tmp_path / "two"
    r = subprocess.run([str(exe), "run", str(root / "configs" / "demo.toml"), "--out", str(out),
                        "--threads", "1", "--set", "sph.dr=0.04", "--set",
                        "scene.duration=2.5", "--sph-ranks", "2"],
                       capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert r.returncode == 0, r.stdout[-1500:] + r.stderr[-1500:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed"
    d = summary["diagnostics"]["sph"]
    assert d["mpi"]["ranks"] == 2 and min(f for f, _ in d["mpi"]["owned_by_rank"]) > 100
    assert d["created"] > 0                          # the wave came in through the buffer
    assert d["open_boundary"]["inlet"]["total"]["to_fluid"] > 0
    lines = [ln for ln in (out / "gauges.csv").read_text().splitlines()
             if not ln.startswith("#")]
    gauges = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    assert gauges.shape[0] == 126 and np.all(np.isfinite(gauges))   # every window, t = 0
    last = sorted((out / "sph").glob("fluid_*.vtu"))[-1]
    assert meshio.read(last).points.shape[0] == d["n_active"]
