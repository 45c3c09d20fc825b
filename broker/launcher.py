"""Launcher: start services (in-process, in a thread, or as subprocesses) or connect to running
ones, and guarantee that no service outlives the run.

Subprocesses run ``python -m broker.service`` in their own process group with
``--parent-pid`` (they exit when the launcher dies, even by kill -9), stderr goes to a log
file whose tail is quoted when the service dies, and the ready line on stdout is the
handshake. :class:`Launcher` is a context manager: on exit, exception or Ctrl-C it stops
every service it started (terminate, then kill, the whole process group).

Links are authenticated (docs/protocol.md "Authentication"): a tcp service it spawns gets
the user's --keys or, without them, per-run keys (:class:`broker.keys.RunKeys`, removed at
the end); ipc services bind in this process's private 0700 directory.
"""

from __future__ import annotations

import atexit
import json
import os
import selectors
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import weakref
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

from broker import keys as keymod
from broker import transport
from broker.errors import ServiceStartError
from broker.service import READY_PREFIX, ServiceHost, load_target
from broker.stub import ClientBase

C = TypeVar("C", bound=ClientBase)
TRANSPORTS = ("library", "inproc", "ipc", "tcp")
_live: weakref.WeakSet[ServiceProcess] = weakref.WeakSet()


class ServiceProcess:
    """A service running as a child process."""

    def __init__(self, target: str, *, name: str, bind: str, keys: Path | None = None,
                 log_dir: Path | None = None, startup_timeout: float = 120.0,
                 env: dict[str, str] | None = None, on_client_loss: str = "wait",
                 extra_args: Sequence[str] = (), prefix: Sequence[str] = (),
                 forks: bool = False, wait: bool = True):
        """``prefix`` runs the service through another launcher, e.g. ``["ip", "netns", "exec",
        "hostB"]`` or a cluster's ``["srun", "-N1", "-n1"]`` (it must exec, not fork, the
        command, so that the parent-death check and the process group still hold), or,
        with ``forks``, one that forks it, such as ``["mpiexec", "-n", "2"]``: the service
        then watches this process by pid (``--watch-pid``) instead of being its child, and
        the prefix must end every process it started when it is terminated or one of them
        dies (mpiexec does). ``wait=False`` returns once the process is launched: call
        ``wait_ready`` before using it (so that several services can start side by side)."""
        self.name, self.target = name, target
        # without a log_dir the stderr log lives in a folder of its own, removed at _close
        self._own_logs = None if log_dir else Path(tempfile.mkdtemp(prefix="wavecouple-logs-"))
        log_dir = Path(log_dir) if log_dir else self._own_logs
        log_dir.mkdir(parents=True, exist_ok=True)
        self.log_path = log_dir / f"{name}.stderr.log"
        cmd = [*prefix, sys.executable, "-m", "broker.service", target, "--bind", bind,
               "--name", name, "--watch-pid" if forks else "--parent-pid", str(os.getpid()),
               "--on-client-loss", on_client_loss, *extra_args]
        if keys is not None:
            cmd += ["--keys", str(keys)]
        if self._own_logs is not None:
            cmd += ["--orphan-cleanup", str(self._own_logs)]
        self._log = open(self.log_path, "ab")  # noqa: SIM115 - kept open for the child's life
        self.popen = subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                                      stderr=self._log, start_new_session=True,
                                      env={**os.environ, **(env or {})})
        _live.add(self)
        self.pid = self.popen.pid
        self.bind = bind                    # its socket files, if it dies before its handshake
        self.startup_timeout = startup_timeout
        self._ready_by = time.monotonic() + startup_timeout
        self._terminated = False
        if wait:
            self.wait_ready()

    def wait_ready(self) -> None:
        """Block until the service's ready handshake (its endpoints); ServiceStartError
        when it dies or stays silent until the startup timeout, counted from the launch
        (then it is killed)."""
        # at least a second: a handshake already in the pipe is read even when late
        self.info = self._wait_ready(max(self._ready_by - time.monotonic(), 1.0))
        self.endpoint, self.hb_endpoint = self.info["endpoint"], self.info["hb_endpoint"]

    def _wait_ready(self, timeout: float) -> dict:
        assert self.popen.stdout is not None
        sel = selectors.DefaultSelector()
        sel.register(self.popen.stdout, selectors.EVENT_READ)
        buf = b""
        t_end = time.monotonic() + timeout
        try:
            while time.monotonic() < t_end:
                if sel.select(timeout=0.1):
                    chunk = os.read(self.popen.stdout.fileno(), 65536)
                    if not chunk:
                        break                      # stdout closed: the child died
                    buf += chunk
                    for line in buf.decode(errors="replace").splitlines():
                        if line.startswith(READY_PREFIX):
                            return json.loads(line[len(READY_PREFIX):])
                elif self.popen.poll() is not None:
                    break
            try:              # stdout closed (it is exiting) or the time is up: its code
                code = self.popen.wait(timeout=5)
            except subprocess.TimeoutExpired:
                code = None
        finally:
            sel.close()
        if code is None:
            tail = self.stderr_tail()
            self.kill()
            raise ServiceStartError(self.name, None, tail,
                                    f"no ready handshake within {self.startup_timeout:g} s "
                                    f"of its launch ({self.target})")
        raise ServiceStartError(self.name, code, self.stderr_tail() or buf.decode(errors="replace"),
                                f"failed to start {self.target}")

    def poll(self) -> int | None:
        return self.popen.poll()

    def stderr_tail(self, lines: int = 20) -> str:
        try:
            with open(self.log_path, "rb") as f:
                f.seek(0, os.SEEK_END)
                f.seek(max(0, f.tell() - 16384))
                text = f.read().decode(errors="replace")
        except OSError:
            return ""
        return "\n".join(text.splitlines()[-lines:])

    def terminate(self) -> None:
        """SIGTERM to the process group, without waiting (``stop`` waits)."""
        if self.popen.poll() is None and not self._terminated:
            self._signal(signal.SIGTERM)
            self._terminated = True

    def stop(self, grace: float = 3.0) -> int | None:
        """Terminate the process group, kill it after ``grace`` seconds; returns the code."""
        if self.popen.poll() is None:
            self.terminate()
            try:
                self.popen.wait(timeout=grace)
            except subprocess.TimeoutExpired:
                self.kill()
        else:
            self._signal(signal.SIGKILL)          # leftovers of the group, if any
        self._close()
        return self.popen.returncode

    def kill(self) -> None:
        self._signal(signal.SIGKILL)
        try:
            self.popen.wait(timeout=5)
        except subprocess.TimeoutExpired:
            pass
        self._close()

    def _signal(self, sig: int) -> None:
        try:
            os.killpg(self.popen.pid, sig)
        except (ProcessLookupError, PermissionError):
            pass

    def _close(self) -> None:
        if self.popen.stdout is not None and not self.popen.stdout.closed:
            self.popen.stdout.close()
        if not self._log.closed:
            self._log.close()
        endpoint = getattr(self, "endpoint", self.bind)
        transport.cleanup_endpoint(endpoint)
        transport.cleanup_endpoint(getattr(self, "hb_endpoint",
                                           transport.heartbeat_endpoint(endpoint)))
        if self._own_logs is not None:
            shutil.rmtree(self._own_logs, ignore_errors=True)
        _live.discard(self)


def _end(procs: Sequence[ServiceProcess]) -> None:
    """Every process terminated at once, then each waited for (they exit side by side);
    killed if a second Ctrl-C cuts the waiting short."""
    try:
        for p in procs:
            p.terminate()
        for p in procs:
            p.stop()
    finally:
        for p in procs:
            if p.poll() is None:
                p.kill()


@atexit.register
def _stop_leftovers() -> None:
    for proc in list(_live):
        proc.stop(grace=1.0)


@dataclass
class _Pending:
    """A spawned service launched (recorded in Launcher._spawned) but not yet connected."""

    client_cls: type
    name: str
    process: ServiceProcess
    curve: Any


@dataclass
class Started:
    """One service started (or connected to) by a Launcher."""

    name: str
    client: ClientBase
    process: ServiceProcess | None = None
    host: ServiceHost | None = None


class Launcher:
    """Starts services by transport and stops them all on exit, error or Ctrl-C."""

    def __init__(self, log_dir: str | Path | None = None, keys: str | Path | None = None,
                 broker: str | None = None, client: str | None = None):
        """``keys``: a folder from `wavecouple keys` for every tcp link (spawned services
        and --connect ones); without it spawned tcp services get per-run keys and
        connections to services on this host use the user's own keys. ``client``: the
        client key name in ``keys`` (default: keys.client_curve's choice)."""
        self.log_dir = Path(log_dir) if log_dir else None
        self.keys = Path(keys) if keys else None
        self.client = client
        self.broker = broker
        self.started: list[Started] = []
        self._spawned: list[ServiceProcess] = []      # launched, not yet connected
        self._run_keys: keymod.RunKeys | None = None

    def start(self, client_cls: type[C], target: str, *, name: str, transport_name: str = "ipc",
              bind: str | None = None, connect: str | None = None,
              startup_timeout: float = 120.0, env: dict[str, str] | None = None,
              on_client_loss: str = "exit", prefix: Sequence[str] = (),
              forks: bool = False) -> C:
        """Start ``target`` (MODULE:CLASS) and return a connected client.

        ``connect`` skips starting: it connects to a service already running there, an
        address or ``@NAME`` resolved through the broker.
        """
        return self.start_many([(client_cls, target, {
            "name": name, "transport_name": transport_name, "bind": bind, "connect": connect,
            "startup_timeout": startup_timeout, "env": env, "on_client_loss": on_client_loss,
            "prefix": prefix, "forks": forks})])[0]

    def start_many(self, requests: Sequence[tuple[type[ClientBase], str, dict[str, Any]]]
                   ) -> list[Any]:
        """Several services, each ``(client_cls, target, start's keywords)``, started side by
        side: every child process is launched before the first is waited for, so their
        imports and kernel loading overlap. The connected clients, in order."""
        launched = [self._launch(cls, target, **kw) for cls, target, kw in requests]
        try:
            return [self._connect_spawned(p) if isinstance(p, _Pending) else p
                    for p in launched]
        except BaseException:        # one failed or Ctrl-C: the others launched end at once
            procs, self._spawned = self._spawned, []
            _end(procs)
            raise

    def _launch(self, client_cls: type[C], target: str, *, name: str,
                transport_name: str = "ipc", bind: str | None = None,
                connect: str | None = None, startup_timeout: float = 120.0,
                env: dict[str, str] | None = None, on_client_loss: str = "exit",
                prefix: Sequence[str] = (), forks: bool = False) -> Any:
        """A connected client, or for a spawned service its :class:`_Pending`: the process
        launched and recorded (stop_all ends it) but not yet ready."""
        if connect is not None:
            if connect.startswith("@"):
                if self.broker is None:
                    raise ValueError(f"{name}: {connect} is a name; give the broker's address "
                                     "(--broker ADDR or coupling.broker)")
                from broker import naming

                bcurve = self._curve(self.broker)
                connect = naming.resolve(connect[1:], self.broker, client_cls.INTERFACE,
                                         bcurve).endpoint
            client: Any = client_cls.connect(connect, component=name,
                                             curve=self._curve(connect))
            self.started.append(Started(name, client))
            return client
        if transport_name not in TRANSPORTS:
            raise ValueError(f"transport {transport_name!r}: expected one of "
                             f"{', '.join(TRANSPORTS)}")
        if transport_name == "library":
            client = client_cls.in_process(load_target(target)(), component=name)
            self.started.append(Started(name, client))
            return client
        if transport_name == "inproc":
            host = ServiceHost(load_target(target)(), bind or transport.default_endpoint(
                "inproc", name), component=name)
            host.start_thread()
            client = client_cls.connect(host.endpoint, component=name)
            self.started.append(Started(name, client, host=host))
            return client
        bind = bind or transport.default_endpoint(transport_name, name)
        svc_keys, curve = self._spawn_keys(name, bind)
        proc = ServiceProcess(target, name=name, bind=bind, keys=svc_keys,
                              log_dir=self.log_dir, startup_timeout=startup_timeout, env=env,
                              on_client_loss=on_client_loss, prefix=prefix, forks=forks,
                              wait=False)
        self._spawned.append(proc)
        return _Pending(client_cls, name, proc, curve)

    def _connect_spawned(self, p: _Pending) -> Any:
        """The client of a launched service, once it is ready."""
        proc = p.process
        try:
            proc.wait_ready()
            client = p.client_cls.connect(proc.endpoint, hb_endpoint=proc.hb_endpoint,
                                          component=p.name, curve=p.curve, process=proc)
        except BaseException:
            self._spawned.remove(proc)
            proc.stop()
            raise
        self.started.append(Started(p.name, client, process=proc))  # tracked before untracked
        self._spawned.remove(proc)
        return client

    def _spawn_keys(self, name: str, bind: str) -> tuple[Path | None, Any]:
        """(--keys folder of the service, client keys) for a service spawned at ``bind``:
        none for ipc (its directory is private), the user's keys or per-run ones for tcp."""
        if transport.scheme_of(bind) != "tcp":
            return None, None
        if self.keys is not None:
            return self.keys, keymod.client_curve(self.keys, self.client)
        if self._run_keys is None:
            self._run_keys = keymod.RunKeys()
        return self._run_keys.service(name)

    def _curve(self, endpoint: str) -> Any:
        """Client keys for connecting to a running service or broker: tcp is always CURVE
        (--keys, else the user's own keys on this host); ipc needs none."""
        if transport.scheme_of(endpoint) != "tcp":
            return None
        if self.keys is not None:
            return keymod.client_curve(self.keys, self.client)
        if not transport.is_loopback(endpoint):
            raise ValueError(f"{endpoint} is not on this host: CurveZMQ keys are needed "
                             "(--keys DIR from `wavecouple keys`)")
        return keymod.user_client_curve()

    def stop_all(self) -> None:
        """Every client closed, then every process terminated at once and waited for (they
        exit side by side), the in-process hosts told to stop."""
        started, self.started = list(reversed(self.started)), []
        procs, self._spawned = [*self._spawned, *(s.process for s in started
                                                  if s.process is not None)], []
        try:
            for s in started:
                try:
                    s.client.close()
                except Exception:  # closing must never stop the cleanup of the others
                    pass
        finally:                   # a second Ctrl-C while waiting still ends every one
            try:
                _end(procs)
            finally:
                for s in started:
                    if s.host is not None:
                        s.host.server.stop_requested.set()
                if self._run_keys is not None:
                    self._run_keys.remove()
                    self._run_keys = None

    def __enter__(self) -> Launcher:
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop_all()
