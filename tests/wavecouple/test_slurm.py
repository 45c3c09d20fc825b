"""docs/cluster.md's cluster lines run on a real SLURM: a one-node cluster on this machine
(tests/slurm.py; root and Debian's SLURM packages, else skipped).

Each test takes the lines from the docs' code blocks (by their <!-- marker -->) and runs
them with only the cluster's names replaced: the node names by this node's, the head's
address by the broker's loopback port, `wavecouple` and `dask` by the venv's, the scene
by the coupled demo cut short (the docs' scenes run for hours), and `--exclusive` dropped
(one node here: an exclusive service would leave none for the next). Oracles: the
registry lists each service once; the coupled run completes with the SPH service the
recipe started (which the run finalises; its rank count); a rank killed with SIGKILL
ends the other and the job, and the name is then refused; a study variant on a worker that
SLURM started equals the thread pool's bit for bit.
"""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from tests import slurm

pytestmark = pytest.mark.skipif(bool(slurm.unavailable()), reason=slurm.unavailable())

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(sys.executable).parent
DEMO = ["--set", "sph.dr=0.05", "--set", "scene.duration=0.5"]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    with slurm.cluster(tmp_path_factory.mktemp("slurm")) as env:
        yield env


@pytest.fixture(scope="module")
def variant_on_threads(tmp_path_factory):
    """A study variant (test_study_dask's short wave-model run) and its run on the thread
    pool: what a worker that SLURM started must give bit for bit."""
    from tests.wavecouple.test_study_dask import _variants
    from wavecouple.study import runner

    variant = _variants()[4:5]
    (ref,) = runner.run_all(variant, tmp_path_factory.mktemp("threads"),
                            runner.Workers(jobs=1, threads=True))
    assert ref.status == "completed", ref.reason
    return variant, ref


def block(marker: str) -> list[str]:
    """The commands of the code block after <!-- marker --> in docs/cluster.md: lines
    joined at a trailing backslash, comments and a trailing `&` removed."""
    text = (ROOT / "docs" / "cluster.md").read_text()
    m = re.search(rf"<!-- {marker} -->\s*```\n(.*?)```", text, re.S)
    assert m, f"docs/cluster.md: no code block after <!-- {marker} -->"
    joined = re.sub(r"\\\n\s*", " ", m.group(1))
    out = []
    for line in joined.splitlines():
        line = re.sub(r"\s+#.*$", "", line).strip()
        if line:
            out.append(line.removesuffix("&").strip())
    return out


def here(line: str, head: str, scene: list[str] | None = None) -> list[str]:
    """A docs line as this machine runs it (the module docstring's replacements)."""
    node = slurm.node_name()
    line = re.sub(r"-w \S+", f"-w {node}", line).replace("tcp://head:5550", head)
    argv = [a for a in shlex.split(line) if a != "--exclusive"]
    argv = [str(BIN / a) if a in ("wavecouple", "dask", "mpiexec") else a for a in argv]
    if scene is not None and "run" in argv:
        at = argv.index("run") + 1
        argv[at:at + 1] = [str(ROOT / "configs" / "demo.toml")]
        argv += scene
    return argv


class Jobs:
    """Processes started in the background, as the docs' `&`; stopped on leaving."""

    def __init__(self, cwd: Path, env: dict) -> None:
        self.cwd, self.procs, self.logs = cwd, [], []
        self.env = {**env, "NUMBA_NUM_THREADS": "1"}     # the services' own count

    def start(self, argv: list[str], name: str) -> subprocess.Popen:
        self.logs.append(open(self.cwd / f"{name}.out", "w"))
        p = subprocess.Popen(argv, cwd=self.cwd, env=self.env, stdout=self.logs[-1],
                             stderr=subprocess.STDOUT, start_new_session=True)
        self.procs.append(p)
        return p

    def __enter__(self) -> Jobs:
        return self

    def __exit__(self, *exc) -> None:
        for p in reversed(self.procs):
            if p.poll() is None:
                p.send_signal(signal.SIGINT)          # srun passes it to its tasks
        for p in reversed(self.procs):
            try:
                p.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()
        for f in self.logs:
            f.close()


def _listed(table: str) -> list[str]:
    """The name column of `wavecouple ls`'s table (rich's box characters)."""
    names = []
    for ln in table.splitlines():
        cells = [c.strip() for c in re.split(r"[│┃]", ln)]
        if len(cells) > 2 and cells[1] and cells[1] != "name":
            names.append(cells[1])
    return names


def _wait_names(head: str, names: set[str], cwd: Path, env: dict, timeout: float = 60,
                gone: bool = False) -> str:
    """`wavecouple ls` until every name is listed (gone: until none is); its output."""
    ls = here(block("check-and-run")[0], head)
    t_end = time.monotonic() + timeout
    while True:
        r = subprocess.run(ls, cwd=cwd, env=env, capture_output=True, text=True, timeout=60)
        listed = set(_listed(r.stdout))
        if r.returncode == 0 and (not names & listed if gone else names <= listed):
            return r.stdout
        assert time.monotonic() < t_end, \
            f"{'still' if gone else 'not'} registered after {timeout} s: {r.stdout}{r.stderr}"
        time.sleep(0.3)


def _broker(jobs: Jobs) -> str:
    """The docs' broker line on a free port; its loopback address."""
    port = slurm.free_port()
    (line,) = block("broker-line")
    jobs.start(here(line.replace(":5550", f":{port}"), ""), "broker")
    return f"tcp://127.0.0.1:{port}"


def _keys(cwd: Path) -> None:
    subprocess.run([str(BIN / "wavecouple"), "keys", "keys/"], cwd=cwd, check=True,
                   capture_output=True)


def test_services_started_by_srun_run_a_coupled_scene_by_name(cluster, tmp_path) -> None:
    """Sections 2-4: the broker, the SPH service and the wave model each started by its
    line (the services by srun), `wavecouple ls` lists both, the coupled run connects to
    them by name over CurveZMQ and completes."""
    _keys(tmp_path)
    with Jobs(tmp_path, cluster) as jobs:
        head = _broker(jobs)
        services = []
        for k, line in enumerate(block("srun-services")):
            assert line.startswith("srun "), line
            services.append(jobs.start(here(line, head), f"service{k}"))
        listing = _wait_names(head, {"sph", "wave"}, tmp_path, cluster)
        assert _listed(listing).count("sph") == 1
        run = here(block("check-and-run")[1], head, DEMO)
        r = subprocess.run(run, cwd=tmp_path, env=cluster, capture_output=True, text=True,
                           timeout=600)
        assert r.returncode == 0, r.stdout[-1500:] + r.stderr[-1500:]
        for p in services:                    # the run finalised them: their jobs end
            assert p.wait(timeout=60) == 0
    for name in ("service0", "service1"):
        assert "stopped (finalized)" in (tmp_path / f"{name}.out").read_text()
    summary = json.loads((tmp_path / "out" / "fb" / "summary.json").read_text())
    assert summary["status"] == "completed"
    assert summary["diagnostics"]["sph"]["n_active"] > 0


def _ranks(cluster: dict) -> list[psutil.Process]:
    """The MPI SPH ranks of this cluster's job (started by mpiexec's proxies, which srun
    started; not the launchers whose command lines name them too, nor another test's)."""
    launchers = ("salloc", "srun", "mpiexec", "hydra_pmi_proxy")
    out = []
    for p in psutil.process_iter(["cmdline"]):
        argv = p.info["cmdline"] or [""]
        if ("components.sph.mpi.service:MPISPHService" not in " ".join(argv)
                or Path(argv[0]).name.startswith(launchers)):
            continue
        try:
            if p.environ().get("SLURM_CONF") == cluster["SLURM_CONF"]:
                out.append(p)
        except psutil.Error:
            pass
    return out


def test_mpi_sph_in_a_slurm_allocation_serves_a_run_and_a_killed_rank_ends_the_job(
        cluster, tmp_path) -> None:
    """Section 6: the MPI SPH line, the mpich wheel's mpiexec inside salloc: rank 0 alone
    registers; a coupled run with sph.ranks equal to the job's ranks connects by name,
    completes on both ranks and finalises the job; started again, a rank killed with
    SIGKILL ends the other and the allocation, and a run that asks for the name is
    refused."""
    _keys(tmp_path)
    (line, run_line) = block("mpi-job")
    line = re.sub(r"-N\d+ -n\d+", "-N1 -n2", line).replace("mpiexec -n 8", "mpiexec -n 2")
    assert line.startswith("salloc "), line
    with Jobs(tmp_path, cluster) as jobs:
        head = _broker(jobs)
        job = jobs.start(here(line, head), "sph")
        listing = _wait_names(head, {"sph"}, tmp_path, cluster)
        assert _listed(listing).count("sph") == 1
        run = here(run_line, head, DEMO + ["--set", "sph.ranks=2"])
        r = subprocess.run(run, cwd=tmp_path, env=cluster, capture_output=True, text=True,
                           timeout=600)
        assert r.returncode == 0, r.stdout[-1500:] + r.stderr[-1500:]
        summary = json.loads((tmp_path / "out" / "run" / "summary.json").read_text())
        assert summary["status"] == "completed"
        assert summary["diagnostics"]["sph"]["mpi"]["ranks"] == 2

        assert job.wait(timeout=60) == 0        # the run finalised it: the job ends

        job = jobs.start(here(line, head), "sph-again")          # the same line again
        _wait_names(head, {"sph"}, tmp_path, cluster)
        t_end = time.monotonic() + 30
        while len(ranks := _ranks(cluster)) < 2 and time.monotonic() < t_end:
            time.sleep(0.1)
        assert len(ranks) == 2, ranks
        ranks[-1].send_signal(signal.SIGKILL)
        gone, alive = psutil.wait_procs(ranks, timeout=30)
        assert not alive, f"ranks left behind: {alive}"
        job.wait(timeout=30)
        assert job.returncode != 0
        _wait_names(head, {"sph"}, tmp_path, cluster, timeout=20, gone=True)   # 1.5 s silent
        after = [a if a != "out/run" else "out/after" for a in run]
        r = subprocess.run(after, cwd=tmp_path, env=cluster, capture_output=True, text=True,
                           timeout=120)
        assert r.returncode != 0 and "no live service named 'sph'" in r.stderr, r.stderr


def test_a_dask_worker_started_by_srun_runs_a_study_variant(cluster, variant_on_threads,
                                                            tmp_path) -> None:
    """Section 5: `dask scheduler`, the `srun ... dask worker` line (one node, one task
    here), a study variant through the scheduler file, equal to the thread pool's."""
    from tests.wavecouple.test_study_dask import _same_run
    from wavecouple.study import runner

    lines = block("dask-lines")
    sched = tmp_path / "dask-scheduler.json"
    lines = [ln.replace("~/dask-scheduler.json", str(sched)) for ln in lines]
    lines[1] = re.sub(r"-N\d+ --ntasks-per-node=\d+", "-N1 --ntasks-per-node=1", lines[1])
    variant, ref = variant_on_threads
    with Jobs(tmp_path, cluster) as jobs:
        jobs.start(here(lines[0], "") + ["--host", "127.0.0.1", "--port", "0",
                                         "--no-dashboard"], "scheduler")
        t_end = time.monotonic() + 120
        while not sched.exists():
            assert time.monotonic() < t_end, "dask scheduler wrote no scheduler file"
            time.sleep(0.2)
        assert lines[1].startswith("srun "), lines[1]
        jobs.start(here(lines[1], "") + ["--no-dashboard"], "worker")
        (o,) = runner.run_all(variant, tmp_path / "study", runner.Workers(scheduler=str(sched)))
    assert o.status == "completed", o.reason
    _same_run(ref.out, o.out)


@pytest.mark.filterwarnings("ignore:Port 8787 is already in use")   # another dashboard here
def test_the_dask_jobqueue_recipe_submits_workers_that_run_a_study_variant(
        cluster, variant_on_threads, tmp_path, monkeypatch) -> None:
    """The SLURMCluster recipe as written, but for the environment's interpreter path:
    sbatch submits its job, the worker joins the study's scheduler, and a variant runs on
    it as on the thread pool (the recipe's whole study takes hours; its call is this
    Workers(scheduler=...) path)."""
    pytest.importorskip("dask_jobqueue")
    from tests.wavecouple.test_study_dask import _recipe, _same_run, recipe_cluster
    from wavecouple.study import runner

    for k, v in cluster.items():
        monkeypatch.setenv(k, v)
    monkeypatch.chdir(tmp_path)                  # sbatch's job output lands here
    code = _recipe().replace("/opt/wavecouple/.venv/bin/python", sys.executable)
    c = recipe_cluster(code)
    variant, ref = variant_on_threads
    try:
        assert "cluster.scale(jobs=16)" in code
        c.scale(jobs=1)                          # one job here, not the recipe's 16
        (o,) = runner.run_all(variant, tmp_path / "study",
                              runner.Workers(scheduler=c.scheduler_address))
        jobs = subprocess.run(["squeue", "-h", "-o", "%j %T"], capture_output=True,
                              text=True, timeout=20).stdout
    finally:
        c.close()
    assert "RUNNING" in jobs, jobs
    assert o.status == "completed", o.reason
    _same_run(ref.out, o.out)


def test_the_cluster_refuses_a_client_without_its_munge_key(cluster, tmp_path) -> None:
    """SLURM's daemons listen on every address; the cluster takes only credentials made
    with its own munge key (a client of another munge daemon, another key, is refused)."""
    with slurm._munge() as other:
        conf = Path(cluster["SLURM_CONF"]).read_text()
        foreign = tmp_path / "foreign.conf"
        foreign.write_text(re.sub(r"AuthInfo=socket=\S+", f"AuthInfo=socket={other}", conf))
        r = subprocess.run(["srun", "-n1", "true"], env={**cluster, "SLURM_CONF": str(foreign)},
                           capture_output=True, text=True, timeout=60)
    assert r.returncode != 0, r.stdout + r.stderr
    assert subprocess.run(["srun", "-n1", "true"], env=cluster, timeout=60).returncode == 0
