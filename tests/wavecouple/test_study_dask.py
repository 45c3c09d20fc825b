"""Studies on dask.distributed: the embedded LocalCluster gives the thread pool's results
bit for bit, an existing cluster is reached by address or scheduler file, CPU time counts
a variant's own child processes on a worker, failures stay classified, and the SLURM
recipe of docs/cluster.md builds a job script that starts a one-thread worker."""

from __future__ import annotations

import ast
import json
import math
import os
import re
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from wavecouple.scene import load
from wavecouple.scene_rules import interface_x
from wavecouple.study import runner
from wavecouple.study.variants import bsq_only, coupled

ROOT = Path(__file__).resolve().parents[2]
# timings and host facts of a run; every other summary entry is its physics and bookkeeping
TIMING = re.compile(r"(wall|compute|jit_compile|setup|advance)")


def _variants() -> list:
    """Six tiny variants of the quick study's scene: five wave-model runs (in-process
    service: the least start-up) and one coupled run whose services a worker's
    `wavecouple run` starts as subprocesses."""
    base = load(ROOT / "configs" / "flat_bottom.toml",
                ["scene.duration=0.3", "sph.dr=0.025", "sph.x1=1.2",
                 "gauges=[{name = 'a', x = -2.0}, {name = 'b', x = 0.5}]",
                 "probes=[{name = 'p', x = 0.6, z = -0.3}]"])
    vs = [bsq_only(base, m, f"bsq-{m}") for m in ("nwogu", "fnl", "nlsw", "linear")]
    short = bsq_only(base, "nwogu", "bsq-nwogu-short")
    short.scene["scene"]["duration"] = 0.2
    vs.append(short)
    for v in vs:
        v.scene["coupling"]["transport"] = "library"
    vs.append(coupled(base, "one-way", interface_x(base), 0.05, "one-way", True))
    return vs


def _strip(d):
    if isinstance(d, dict):
        return {k: _strip(v) for k, v in d.items() if not TIMING.search(k) and k != "_study"}
    return d


def _same_run(a: Path, b: Path) -> None:
    """Every output file of run folder ``a`` equals ``b``'s: bytes, the netCDF files'
    variables and attributes, the summary without its timings."""
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file()
                   and p.relative_to(a).parts[0] != "logs")
    assert files == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file()
                           and p.relative_to(b).parts[0] != "logs")
    assert any(f.suffix == ".csv" for f in files), files
    for f in files:
        if f.name == "summary.json":
            sa, sb = (json.loads((x / f).read_text()) for x in (a, b))
            assert _strip(sa) == _strip(sb), f
            assert sa["_study"]["scene_sha256"] == sb["_study"]["scene_sha256"]
        elif f.suffix == ".nc":
            with xr.open_dataset(a / f) as da, xr.open_dataset(b / f) as db:
                ha, hb = da.attrs.pop("history", ""), db.attrs.pop("history", "")
                assert ha.split(" ", 1)[-1] == hb.split(" ", 1)[-1], f   # but its time stamp
                assert da.attrs == db.attrs and set(da.variables) == set(db.variables), f
                for k in da.variables:
                    assert da[k].attrs == db[k].attrs, (f, k)
                    va, vb = da[k].values, db[k].values
                    assert np.array_equal(va, vb, equal_nan=va.dtype.kind in "fc"), (f, k)
        else:
            assert (a / f).read_bytes() == (b / f).read_bytes(), f


@pytest.fixture(scope="module")
def variants():
    return _variants()


@pytest.fixture(scope="module")
def thread_pool_study(variants, tmp_path_factory):
    root = tmp_path_factory.mktemp("threads")
    out = runner.run_all(variants, root, runner.Workers(jobs=2, threads=True))
    assert [o.status for o in out] == ["completed"] * len(out), [o.reason for o in out]
    return root, out


@pytest.fixture(scope="module")
def cluster():
    """A LocalCluster standing in for a cluster someone else started."""
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=":0", host="127.0.0.1", memory_limit=0) as c:
        yield c


def test_local_cluster_study_equals_the_thread_pool_bit_for_bit(variants, thread_pool_study,
                                                                  tmp_path) -> None:
    troot, _ = thread_pool_study
    seen: list[str] = []
    progress = seen.append

    def report(o) -> None:
        progress(o.variant.name)

    report.start = lambda n: seen.append(f"total {n}")     # type: ignore[attr-defined]
    out = runner.run_all(variants, tmp_path, 2, report)     # the default: a LocalCluster
    assert [o.status for o in out] == ["completed"] * len(out), [o.reason for o in out]
    assert seen[0] == f"total {len(variants)}"
    assert sorted(seen[1:]) == sorted(v.name for v in variants)     # each reported once
    for o in out:
        _same_run(troot / "runs" / o.variant.name, tmp_path / "runs" / o.variant.name)
        assert o.out == tmp_path / "runs" / o.variant.name
        assert math.isfinite(o.cpu_s) and o.cpu_s > 0 and o.peak_rss_mb > 0
        assert o.summary["_study"]["cpu_s"] == o.cpu_s
    coupled_run = out[-1].summary
    assert coupled_run["mode"] == "one-way" and coupled_run["sph_particles"]["max"] > 0
    again = runner.run_all(variants, tmp_path, 2)            # resumes: reused, nothing run
    assert [o.wall_s for o in again] == [o.wall_s for o in out]


def test_an_existing_cluster_by_address(variants, thread_pool_study, cluster,
                                        tmp_path) -> None:
    troot, _ = thread_pool_study
    (o,) = runner.run_all(variants[:1], tmp_path,
                          runner.Workers(scheduler=cluster.scheduler_address))
    assert o.status == "completed", o.reason
    _same_run(troot / "runs" / o.variant.name, tmp_path / "runs" / o.variant.name)


def test_failures_on_a_worker_stay_classified(variants, cluster, tmp_path) -> None:
    """A run that exits with an error reports its last line; an invalid variant is
    reported without a worker; the scheduler answers for both."""
    bad = bsq_only(load(ROOT / "configs" / "flat_bottom.toml"), "nwogu", "invalid")
    bad.scene["boussinesq"]["dt"] = 10.0
    w = runner.Workers(scheduler=cluster.scheduler_address)
    o_run, o_bad = runner.run_all([variants[0], bad], tmp_path, w,
                                  extra_args=["--no-such-option"])
    assert o_run.status == "failed" and "--no-such-option" in o_run.reason, o_run.reason
    assert o_bad.status == "invalid" and "boussinesq.dt" in o_bad.reason, o_bad.reason


def test_cpu_time_on_a_worker_counts_the_processes_a_variant_starts(cluster, tmp_path) -> None:
    """The child of the measured command burns >= 0.5 s of CPU in a grandchild it waits
    for: the measure taken on a dask worker must hold it, as a variant's services."""
    from distributed import Client

    burn = ("import time\nt = time.process_time()\n"
            "while time.process_time() - t < 0.5:\n    pass\n")
    cmd = [sys.executable, "-c",
           f"import subprocess, sys; subprocess.run([sys.executable, '-c', {burn!r}])"]

    def measured() -> tuple[int, float, float, int]:
        with open(tmp_path / "log", "w") as log:
            return runner.measure(cmd, log, {})

    with Client(cluster.scheduler_address) as c:
        status, wall, cpu, _ = c.submit(measured, pure=False).result()
    assert status == 0 and cpu >= 0.5 and wall >= 0.5


@pytest.mark.parametrize("workers, message", [
    (runner.Workers(jobs=0), "--jobs"),
    (runner.Workers(numba_threads=0), "--numba-threads"),
    (runner.Workers(scheduler="/no/such/file.json"), "/no/such/file.json"),
    (runner.Workers(scheduler="tcp://127.0.0.1:1", threads=True), "--thread-pool"),
])
def test_bad_workers_are_refused_before_anything_is_written(workers, message,
                                                            tmp_path) -> None:
    with pytest.raises(ValueError, match=re.escape(message)):
        runner.run_all(_variants()[:1], tmp_path / "study", workers)
    assert not (tmp_path / "study").exists()


def test_a_scheduler_that_does_not_answer_is_one_line_of_cli_error(tmp_path) -> None:
    from typer.testing import CliRunner

    from wavecouple.cli import app

    scene = ROOT / "configs" / "flat_bottom.toml"
    r = CliRunner().invoke(app, ["study", "stability", str(scene), "--out",
                                 str(tmp_path / "s"), "--scheduler", str(tmp_path / "none")])
    assert r.exit_code == 2 and "--scheduler" in r.output and "Traceback" not in r.output
    r = CliRunner().invoke(app, ["study", "speed-accuracy", str(scene), "--out",
                                 str(tmp_path / "s"), "--scheduler", "tcp://127.0.0.1:1",
                                 "--jobs", "2"])
    assert r.exit_code == 2 and "drop --jobs" in r.output
    assert not (tmp_path / "s").exists()


def _recipe() -> str:
    text = (ROOT / "docs" / "cluster.md").read_text()
    m = re.search(r"<!-- slurm-recipe -->\s*```python\n(.*?)```", text, re.S)
    assert m, "docs/cluster.md: the SLURMCluster recipe block"
    return m.group(1)


def recipe_cluster(code: str):
    """The recipe's imports and its `cluster = SLURMCluster(...)` statement, run; the
    cluster object (its study call is left out)."""
    tree = ast.parse(code)
    keep = [n for n in tree.body if isinstance(n, ast.Import | ast.ImportFrom)
            or (isinstance(n, ast.Assign) and any(getattr(t, "id", "") == "cluster"
                                                  for t in n.targets))]
    ns: dict = {}
    exec(compile(ast.Module(keep, []), "docs/cluster.md", "exec"), ns)     # noqa: S102
    return ns["cluster"]


@pytest.mark.filterwarnings("ignore:Port 8787 is already in use")   # another dashboard here
def test_the_slurm_recipe_builds_a_job_script_for_one_thread_workers() -> None:
    """The recipe's cluster statement, run as written (no job is submitted), makes a job
    script that starts a dask worker with one thread on this Python; its study call is
    the same Workers(scheduler=...) path the tests above run on a LocalCluster."""
    pytest.importorskip("dask_jobqueue")
    code = _recipe()
    assert "runner.Workers(scheduler=cluster.scheduler_address)" in code
    cluster = recipe_cluster(code)
    try:
        script = cluster.job_script()
    finally:
        cluster.close()
    assert "#SBATCH" in script
    assert "distributed.cli.dask_worker" in script or "dask worker" in script \
        or "dask-worker" in script, script
    assert "--nthreads 1" in script and "export NUMBA_NUM_THREADS=1" in script, script


@pytest.mark.parametrize("status, expect", [
    (130 << 8, "interrupted"),           # exit 130: Ctrl-C before its summary said so
    (143 << 8, "interrupted"),           # exit 143: SIGTERM
    (2, "interrupted"),                  # killed by SIGINT
    (3 << 8, "failed"),
    (9, "failed"),                       # killed by SIGKILL
])
def test_a_run_that_ends_without_its_summary_is_classified(status, expect, tmp_path,
                                                           monkeypatch) -> None:
    def fake(cmd, log, env, cwd=None):
        log.write("Error: the last words\n ╰──────╯\n")
        return status, 1.0, 0.5, 2**20

    monkeypatch.setattr(runner, "measure", fake)
    o = runner.run_one(_variants()[0], tmp_path)
    assert o.status == expect
    assert o.reason == f"exit {os.waitstatus_to_exitcode(status)}: " \
        "Error: the last words"
    assert json.loads((o.out / "summary.json").read_text())["status"] == expect
    assert not runner.is_done(_variants()[0], tmp_path)          # run again on resume


def test_a_run_does_not_outlive_the_process_that_waits_for_it(tmp_path) -> None:
    """The process measuring a run (a dask worker, the study) is killed with SIGKILL: the
    run gets SIGTERM and ends rather than running on as an orphan."""
    import signal
    import subprocess
    import time

    import psutil

    pid_file = tmp_path / "run.pid"
    run = f"import os, time; open({str(pid_file)!r}, 'w').write(str(os.getpid())); " \
          "time.sleep(120)"
    waiter = subprocess.Popen([sys.executable, "-c",
                               "import sys; from wavecouple.study.runner import measure; "
                               f"measure([sys.executable, '-c', {run!r}], sys.stdout, {{}})"])
    try:
        t_end = time.monotonic() + 120
        while not (pid_file.exists() and pid_file.read_text()) and time.monotonic() < t_end:
            assert waiter.poll() is None, "the waiting process ended by itself"
            time.sleep(0.1)
        child = psutil.Process(int(pid_file.read_text()))
    finally:
        waiter.send_signal(signal.SIGKILL)
        waiter.wait()
    child.wait(timeout=60)       # not our child: its status is init's; it sleeps 120 s
    assert not child.is_running()
