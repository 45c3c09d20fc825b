"""A SLURM cluster of one node, this machine, for the tests of docs/cluster.md's srun and
dask-jobqueue lines.

Root only, with SLURM's daemons from Debian's packages (scripts/install_system_deps.sh
installs slurmctld, slurmd and slurm-client); skips with a reason otherwise. Private to the
tests that start it: its own slurm.conf (passed as SLURM_CONF) in a temporary folder, free
ports, a cluster name from the process id, and its own munge daemon with a fresh random
key (SLURM's daemons listen on every address: without munge's credentials anyone who
reaches the machine could run jobs on it); proctrack/pgid and task/none (no cgroups in a
container). One partition, ``compute`` (the recipe's queue),
that lets jobs share the node's CPUs: the recipes start a service per job, more jobs than
this machine has cores. On leaving, its jobs are cancelled and both daemons stopped.
"""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import psutil

DAEMONS = ("slurmctld", "slurmd", "munged", "srun", "salloc", "sbatch", "squeue", "scancel",
           "sinfo")
PARTITION = "compute"
CPUS = 8                  # declared: jobs share the 2 cores (OverSubscribe), as services do


def unavailable() -> str:
    if os.geteuid() != 0:
        return "needs root to run SLURM's daemons"
    missing = [d for d in DAEMONS if shutil.which(d) is None]
    if missing:
        return (f"needs SLURM ({', '.join(missing)} not found); "
                "scripts/install_system_deps.sh installs it")
    return ""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def node_name() -> str:
    return socket.gethostname().split(".")[0]


def _conf(d: Path, munge_socket: Path) -> str:
    mem_mb = int(psutil.virtual_memory().total / 2**20 * 0.8)
    return "\n".join([
        f"ClusterName=wc{os.getpid()}",
        f"SlurmctldHost={node_name()}(127.0.0.1)",
        f"SlurmctldPort={free_port()}", f"SlurmdPort={free_port()}",
        "SlurmUser=root", "SlurmdUser=root",
        "AuthType=auth/munge", "CredType=cred/munge", f"AuthInfo=socket={munge_socket}",
        f"StateSaveLocation={d / 'state'}", f"SlurmdSpoolDir={d / 'spool'}",
        f"SlurmctldPidFile={d / 'slurmctld.pid'}", f"SlurmdPidFile={d / 'slurmd.pid'}",
        f"SlurmctldLogFile={d / 'slurmctld.log'}", f"SlurmdLogFile={d / 'slurmd.log'}",
        "ProctrackType=proctrack/pgid", "TaskPlugin=task/none",
        "SelectType=select/cons_tres", "SelectTypeParameters=CR_Core",
        "SlurmdParameters=config_overrides",        # CPUS beyond the cores: not an error
        "MpiDefault=none", "JobAcctGatherType=jobacct_gather/none",
        "AccountingStorageType=accounting_storage/none", "ReturnToService=2",
        "KillWait=5", "MessageTimeout=10",
        f"NodeName={node_name()} NodeAddr=127.0.0.1 CPUs={CPUS} RealMemory={mem_mb} "
        "State=UNKNOWN",
        f"PartitionName={PARTITION} Nodes={node_name()} Default=YES MaxTime=INFINITE "
        "State=UP OverSubscribe=FORCE:4",
    ]) + "\n"


def _idle(env: dict) -> bool:
    r = subprocess.run(["sinfo", "-h", "-o", "%T"], env=env, capture_output=True, text=True,
                       timeout=10)
    return r.returncode == 0 and r.stdout.strip() in ("idle", "mixed")


@contextmanager
def _munge() -> Iterator[Path]:
    """A munge daemon with a fresh random key; yields its socket. Its folder is outside the
    tests' private ones: munged wants the socket's folder searchable by every user."""
    import tempfile

    d = Path(tempfile.mkdtemp(prefix="wavecouple-munge-"))
    d.chmod(0o711)
    key = d / "munge.key"
    key.write_bytes(os.urandom(1024))
    key.chmod(0o400)
    sock = d / "munge.socket"
    p = subprocess.Popen(["munged", "-F", f"--socket={sock}", f"--key-file={key}",
                          f"--pid-file={d / 'munged.pid'}", f"--log-file={d / 'munged.log'}",
                          f"--seed-file={d / 'munged.seed'}"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                         start_new_session=True)
    try:
        t_end = time.monotonic() + 20
        while not sock.exists():
            if p.poll() is not None:
                raise RuntimeError(f"munged exited {p.returncode}: {p.stderr.read()[-500:]}")
            if time.monotonic() > t_end:
                raise RuntimeError("munged: no socket after 20 s")
            time.sleep(0.05)
        yield sock
    finally:
        p.terminate()
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()
        shutil.rmtree(d, ignore_errors=True)


@contextmanager
def cluster(d: Path) -> Iterator[dict]:
    """Start the cluster in folder d; yields the environment (os.environ + SLURM_CONF)
    that srun, sbatch and dask-jobqueue need."""
    for sub in ("state", "spool"):
        (d / sub).mkdir(parents=True, exist_ok=True)
    with _munge() as munge_socket:
        conf = d / "slurm.conf"
        conf.write_text(_conf(d, munge_socket))
        env = {**os.environ, "SLURM_CONF": str(conf)}
        procs: list[subprocess.Popen] = []
        logs = []
        try:
            for daemon in ("slurmctld", "slurmd"):
                logs.append(open(d / f"{daemon}.out", "w"))
                procs.append(subprocess.Popen([daemon, "-D"], env=env,
                                              stdout=subprocess.DEVNULL, stderr=logs[-1],
                                              start_new_session=True))
                time.sleep(0.5)
            t_end = time.monotonic() + 30
            while not _idle(env):
                for p in procs:
                    if p.poll() is not None:
                        raise RuntimeError(f"SLURM: {p.args[0]} exited {p.returncode}: "
                                           f"{(d / (p.args[0] + '.out')).read_text()[-500:]}")
                if time.monotonic() > t_end:
                    raise RuntimeError(f"SLURM: the node is not idle after 30 s; see {d}")
                time.sleep(0.2)
            yield env
        finally:
            _stop(env, procs)
            for f in logs:
                f.close()


def _stop(env: dict, procs: list[subprocess.Popen]) -> None:
    """Cancel the cluster's jobs, wait for them to leave the queue, stop the daemons."""
    subprocess.run(["scancel", "--full", "--partition", PARTITION], env=env,
                   capture_output=True, timeout=20)
    t_end = time.monotonic() + 20
    while time.monotonic() < t_end:
        r = subprocess.run(["squeue", "-h"], env=env, capture_output=True, text=True,
                           timeout=10)
        if r.returncode != 0 or not r.stdout.strip():
            break
        time.sleep(0.3)
    for p in reversed(procs):
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGTERM)
    for p in reversed(procs):
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
