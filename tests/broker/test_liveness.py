"""Liveness and process hygiene: dead services, dead clients, startup errors, orphans, and
late heartbeats (a stopped or starved peer) that must not end a healthy run."""

from __future__ import annotations

import inspect
import os
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import psutil
import pytest

from broker import rpc
from broker.errors import ServiceDied, ServiceStartError
from broker.launcher import Launcher, ServiceProcess
from broker.service import ServiceHost
from broker.transport import default_endpoint
from tests.broker.conftest import TARGET
from tests.broker.iface.echo import EchoClient

DEATH_LIMIT_S = 2.0
PAUSE_S = 3.0            # a heartbeat delay the old 1 s limits turned into a death


def _kill_later(pid: int, delay: float) -> list[float]:
    when: list[float] = []

    def run() -> None:
        time.sleep(delay)
        when.append(time.monotonic())
        os.kill(pid, signal.SIGKILL)

    threading.Thread(target=run, daemon=True).start()
    return when


def test_long_method_outlives_many_heartbeat_periods(spawned) -> None:
    client, _ = spawned
    seconds = rpc.HEARTBEAT_PERIOD_S * 10
    assert client.sleep(seconds) >= seconds


def test_liveness_limits_are_long_and_consistent() -> None:
    assert rpc.PEER_DEAD_AFTER_S >= 20 * rpc.HEARTBEAT_PERIOD_S
    assert rpc.HUNG_AFTER_S >= rpc.PEER_DEAD_AFTER_S
    c = inspect.signature(rpc.RpcClient).parameters
    srv = inspect.signature(rpc.RpcServer).parameters
    assert c["dead_after"].default == rpc.PEER_DEAD_AFTER_S
    assert srv["client_loss_after"].default == rpc.HUNG_AFTER_S
    assert inspect.signature(ServiceHost).parameters["client_loss_after"].default == \
        rpc.HUNG_AFTER_S


def test_kill9_mid_call_of_spawned_service_raises_servicedied_fast(spawned) -> None:
    client, proc = spawned
    when = _kill_later(proc.pid, 0.5)
    with pytest.raises(ServiceDied) as exc:
        client.sleep(30.0)
    detected = time.monotonic() - when[0]
    assert detected < DEATH_LIMIT_S, detected
    assert exc.value.exit_code == -signal.SIGKILL and "echo" in str(exc.value)
    with pytest.raises(ServiceDied):                  # later calls fail at once
        client.counter()


def test_kill9_of_service_known_only_by_address_detected_by_heartbeats(tmp_path) -> None:
    proc = ServiceProcess(TARGET, name="remote-echo", bind=default_endpoint("tcp"),
                          log_dir=tmp_path)
    try:
        client = EchoClient.connect(proc.endpoint, component="remote-echo",  # no process handle
                                    dead_after=1.0)      # the default is PEER_DEAD_AFTER_S
        client.setup({})
        when = _kill_later(proc.pid, 0.3)
        with pytest.raises(ServiceDied, match="no heartbeat") as exc:
            client.sleep(30.0)
        assert time.monotonic() - when[0] < DEATH_LIMIT_S
        assert exc.value.exit_code is None
        client.close()
    finally:
        proc.stop()


def test_exit_code_and_stderr_tail_are_reported(spawned) -> None:
    client, _ = spawned
    with pytest.raises(ServiceDied, match="exit code 7"):
        client.crash(7)


def test_startup_error_is_readable(tmp_path) -> None:
    with pytest.raises(ServiceStartError, match="cannot import module 'tests.broker.nosuch'"):
        ServiceProcess("tests.broker.nosuch:Thing", name="bad", bind=default_endpoint("ipc"),
                       log_dir=tmp_path)
    with pytest.raises(ServiceStartError, match="expected MODULE:CLASS"):
        ServiceProcess("no-colon", name="bad", bind=default_endpoint("ipc"), log_dir=tmp_path)


def _echo_pids() -> set[int]:
    return {p.pid for p in psutil.Process().children(recursive=True)
            if p.status() != psutil.STATUS_ZOMBIE and TARGET in " ".join(p.cmdline())}


def test_services_started_side_by_side_answer_and_a_failed_one_ends_the_others(
        tmp_path) -> None:
    """Launcher.start_many: two services launched before either is waited for both answer;
    when the first of three fails to start, the two launched after it are ended at once (no
    process, no ipc socket file left), and the error names the failed one."""
    with Launcher(log_dir=tmp_path / "ok") as launcher:
        a, b = launcher.start_many([(EchoClient, TARGET, {"name": n, "transport_name": t})
                                    for n, t in (("a", "ipc"), ("b", "tcp"))])
        a.setup({})
        b.setup({})
        assert a.advance(2) == 2 and b.advance(3) == 3
        assert len(_echo_pids()) == 2
    assert _echo_pids() == set()
    launcher = Launcher(log_dir=tmp_path / "bad")
    requests = [(EchoClient, "tests.broker.nosuch:Thing", {"name": "bad"}),
                (EchoClient, TARGET, {"name": "c"}), (EchoClient, TARGET, {"name": "d"})]
    with pytest.raises(ServiceStartError, match="(?s)exit code 1.*cannot import module"):
        launcher.start_many(requests)
    assert launcher.started == [] and launcher._spawned == []
    assert _echo_pids() == set()                       # ended without the Launcher's exit
    sockets = [f for f in os.listdir(os.path.dirname(default_endpoint("ipc")[len("ipc://"):]))
               if f.startswith(("c-", "d-"))]
    assert sockets == []


_CLIENT = textwrap.dedent("""
    import sys, time
    from broker.launcher import Launcher, ServiceProcess
    from tests.broker.iface.echo import EchoClient
    mode = sys.argv[1]
    if mode == "parent":           # parent POLICY: the launcher spawns the service
        launcher = Launcher()
        c = launcher.start(EchoClient, "tests.broker.echo_service:EchoService", name="e",
                           transport_name="ipc", on_client_loss=sys.argv[2])
        c.setup({})
        proc = launcher.started[0].process
        print(proc.pid, proc.log_path.parent, proc.endpoint[len("ipc://"):], flush=True)
    else:                          # connect ENDPOINT: a client known to the service by address
        c = EchoClient.connect(sys.argv[2])
        c.setup({})
        print("connected", flush=True)
    for line in sys.stdin:         # each line: one call, its result printed
        print(c.advance(1), flush=True)
    time.sleep(60)
""")


def _run_client(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", _CLIENT, *args], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, cwd=os.getcwd())


def _ask(client: subprocess.Popen) -> str:
    """One call through the client subprocess; its printed result."""
    client.stdin.write("call\n")
    client.stdin.flush()
    return client.stdout.readline().strip()


def _pause(pid: int, seconds: float) -> None:
    """SIGSTOP ``pid`` for ``seconds``: its heartbeats stop as on a starved machine."""
    os.kill(pid, signal.SIGSTOP)
    try:
        time.sleep(seconds)
    finally:
        os.kill(pid, signal.SIGCONT)


def _alive(pid: int) -> bool:
    return psutil.pid_exists(pid) and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE


def _gone_within(pid: int, seconds: float) -> bool:
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        if not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE:
            return True
        time.sleep(0.05)
    return False


@pytest.mark.parametrize("policy", ["exit", "wait"])    # "exit": what the launcher uses
def test_service_exits_when_its_launcher_is_killed(policy: str) -> None:
    """... and leaves nothing in the temporary folder: the launcher's log folder and its
    private ipc folder, which the SIGKILLed launcher could not remove, go with it."""
    parent = _run_client("parent", policy)
    pid, log_dir, socket = parent.stdout.readline().split()
    svc_pid = int(pid)
    assert _alive(svc_pid)
    assert Path(log_dir).is_dir() and Path(socket).exists()
    parent.kill()
    parent.wait()
    assert _gone_within(svc_pid, 3.0), "service outlived its killed parent"
    log = Path(log_dir) / "e.stderr.log"
    assert not Path(log_dir).exists(), log.read_text() if log.exists() else "no log"
    assert not Path(socket).parent.exists(), list(Path(socket).parent.iterdir())


def test_parent_pid_rule_stops_the_server() -> None:
    """The --parent-pid check on its own (PR_SET_PDEATHSIG hides it in a real process)."""
    server = rpc.RpcServer(default_endpoint("inproc"), lambda m, a: None, iface="x",
                           iface_hash="0", parent_pid=os.getppid() + 1_000_000)
    done: list[str] = []
    t = threading.Thread(target=lambda: done.append(server.serve_forever()), daemon=True)
    t.start()
    t.join(DEATH_LIMIT_S)
    assert done == ["parent process died"]


def test_spawned_service_survives_its_parent_client_being_stopped() -> None:
    """A launcher's client whose heartbeats are late by seconds (the issue's cold run)."""
    parent = _run_client("parent", "exit")
    try:
        svc_pid = int(parent.stdout.readline().split()[0])
        assert _ask(parent) == "1"
        _pause(parent.pid, PAUSE_S)
        assert _alive(svc_pid), "service quit while its client was late"
        assert _ask(parent) == "2"
    finally:
        parent.kill()
        parent.wait()
    assert _gone_within(svc_pid, 3.0)


def test_service_survives_a_client_by_address_being_stopped(tmp_path) -> None:
    proc = ServiceProcess(TARGET, name="e", bind=default_endpoint("tcp"), log_dir=tmp_path,
                          on_client_loss="exit")               # default limit: HUNG_AFTER_S
    client = _run_client("connect", proc.endpoint)
    try:
        assert client.stdout.readline().strip() == "connected"
        assert _ask(client) == "1"
        _pause(client.pid, PAUSE_S)
        assert proc.poll() is None, proc.stderr_tail()
        assert _ask(client) == "2"
    finally:
        client.kill()
        client.wait()
        proc.stop()


def _call_through_a_pause(client: EchoClient, pid: int) -> None:
    t = threading.Thread(target=_pause, args=(pid, PAUSE_S), daemon=True)
    t.start()
    time.sleep(0.1)
    assert client.sleep(0.2) >= 0.2                   # waits out the stopped service
    t.join()
    assert client.advance(1) == 1


def test_client_survives_a_stopped_spawned_service(spawned) -> None:
    """A service silent for seconds mid-call (starved, not dead) is waited for."""
    client, proc = spawned
    _call_through_a_pause(client, proc.pid)           # limit: HUNG_AFTER_S


def test_client_survives_a_stopped_service_known_by_address(tmp_path) -> None:
    proc = ServiceProcess(TARGET, name="e", bind=default_endpoint("tcp"), log_dir=tmp_path)
    try:
        client = EchoClient.connect(proc.endpoint, component="e")    # PEER_DEAD_AFTER_S
        client.setup({})
        _call_through_a_pause(client, proc.pid)
        client.close()
    finally:
        proc.stop()


_BURNER = "import time\nt = time.monotonic() + 60\nwhile time.monotonic() < t: pass\n"


def test_spawned_service_keeps_serving_beside_cpu_burners(tmp_path) -> None:
    """4 busy processes on the (2) cores for ~10 s: every call succeeds, nobody quits."""
    burners = [subprocess.Popen([sys.executable, "-c", _BURNER]) for _ in range(4)]
    try:
        with Launcher(log_dir=tmp_path) as launcher:
            client = launcher.start(EchoClient, TARGET, name="e", transport_name="ipc")
            proc = launcher.started[0].process
            client.setup({})
            t_end = time.monotonic() + 10.0
            n = 0
            while time.monotonic() < t_end:
                n += 1
                assert client.advance(1) == n
                client.sleep(0.3)                       # a method longer than a period
                a = np.arange(100_000.0)
                assert np.array_equal(client.echo_array(a), a)
            assert proc.poll() is None, proc.stderr_tail()
            assert n >= 3
    finally:
        for b in burners:
            b.kill()
        for b in burners:
            b.wait()


@pytest.mark.parametrize("policy, exits", [("exit", True), ("wait", False)])
def test_client_loss_policy(tmp_path, policy: str, exits: bool) -> None:
    loss_after = 1.0                                 # short here; HUNG_AFTER_S by default
    proc = ServiceProcess(TARGET, name="e", bind=default_endpoint("ipc"), log_dir=tmp_path,
                          on_client_loss=policy,
                          extra_args=["--client-loss-after", str(loss_after)])
    try:
        client = _run_client("connect", proc.endpoint)
        assert client.stdout.readline().strip() == "connected"
        time.sleep(0.5)
        client.kill()
        client.wait()
        assert _gone_within(proc.pid, loss_after + 3.0) is exits
        if not exits:
            c = EchoClient.connect(proc.endpoint)          # set up by the lost client
            assert c.advance(1) == 1
            c.close()
    finally:
        proc.stop()


def test_launcher_cleans_up_on_keyboard_interrupt() -> None:
    pids = []
    with pytest.raises(KeyboardInterrupt), Launcher() as launcher:
        launcher.start(EchoClient, TARGET, name="a", transport_name="ipc")
        launcher.start(EchoClient, TARGET, name="b", transport_name="tcp")
        pids = [s.process.pid for s in launcher.started]
        raise KeyboardInterrupt
    assert all(_gone_within(p, 1.0) for p in pids)


def test_no_orphans_and_no_fd_growth_over_20_cycles() -> None:
    """20 start-stop cycles (ipc and tcp in turn): a leak of one descriptor in either kind
    of cycle would show as 10 or more; 4 is the slack for lazily opened resources."""
    me = psutil.Process()
    # children of earlier tests in this worker (multiprocessing's resource tracker after a
    # dask cluster, say) are not this test's
    before = {p.pid for p in me.children(recursive=True)}
    for _ in range(3):                              # warm up lazily created resources
        with Launcher() as launcher:
            launcher.start(EchoClient, TARGET, name="w", transport_name="ipc").setup({})
    fds0 = me.num_fds()
    log_dirs = []
    for i in range(20):
        with Launcher() as launcher:
            c = launcher.start(EchoClient, TARGET, name=f"c{i}",
                               transport_name="ipc" if i % 2 else "tcp")
            c.setup({})
            log_dirs.append(launcher.started[-1].process.log_path.parent)
    time.sleep(0.2)
    alive = [p for p in me.children(recursive=True)
             if p.pid not in before and p.status() != psutil.STATUS_ZOMBIE]
    assert alive == []
    assert me.num_fds() - fds0 <= 4, (fds0, me.num_fds())
    assert not [d for d in log_dirs if d.exists()], "stderr folders outlived their services"


def test_the_parent_death_handler_stops_once(monkeypatch) -> None:
    """The death signal comes again as each of the launcher's threads exits: the first
    stops the service, the next ones return, and none takes a lock (one arriving while the
    handler held threading.Event's lock deadlocked a service for good)."""
    from broker import service

    monkeypatch.setattr(service, "_parent_died", False)
    with pytest.raises(KeyboardInterrupt):
        service._on_parent_death(signal.SIGHUP, None)
    assert service._parent_died is True
    service._on_parent_death(signal.SIGHUP, None)
    assert "Event" not in inspect.getsource(service._on_parent_death)
