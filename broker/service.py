"""Service runner: serves any generated Service implementation over inproc, ipc or tcp.

``wavecouple serve MODULE:CLASS --bind ADDR`` (or ``python -m broker.service``). After the
sockets are bound it prints one ready line, ``WAVECOUPLE-READY {json}``, on stdout (the
launcher's handshake), then sends stdout to stderr. Built-in methods every service answers:
``_ping``, ``_describe`` (identity, version, hash, methods, state, endpoints) and
``_shutdown``. SIGTERM, a finalize call, a dead parent (``--parent-pid``) or, with
``--on-client-loss exit``, clients silent for ``--client-loss-after`` seconds (default
``broker.rpc.HUNG_AFTER_S``) stop it cleanly.
"""

from __future__ import annotations

import argparse
import ctypes
import importlib
import json
import os
import shutil
import signal
import sys
import threading
import time
from pathlib import Path
from typing import Any

import zmq

from broker import keys, rpc, transport
from broker.dispatch import Dispatcher

READY_PREFIX = "WAVECOUPLE-READY "


def load_target(target: str) -> type:
    """Import ``module:Class`` and return the class, with errors that say what is wrong."""
    mod_name, sep, cls_name = target.partition(":")
    if not sep or not mod_name or not cls_name:
        raise ValueError(f"service target {target!r}: expected MODULE:CLASS, e.g. "
                         "components.boussinesq.service:NwoguService")
    try:
        mod = importlib.import_module(mod_name)
    except ImportError as e:
        raise ValueError(f"service target {target!r}: cannot import module {mod_name!r}: {e}") \
            from e
    cls = getattr(mod, cls_name, None)
    if cls is None:
        raise ValueError(f"service target {target!r}: module {mod_name!r} has no {cls_name!r}")
    if not hasattr(cls, "INTERFACE"):
        raise ValueError(f"service target {target!r}: {cls_name} does not subclass a generated "
                         "Service class (no INTERFACE)")
    return cls


class ServiceHost:
    """Binds a service's sockets and serves it; usable in a thread (inproc) or a process."""

    def __init__(self, service: Any, bind: str, *, component: str | None = None,
                 curve: transport.CurveServer | None = None, ctx: zmq.Context | None = None,
                 on_client_loss: str = "wait", parent_pid: int | None = None,
                 client_loss_after: float = rpc.HUNG_AFTER_S):
        self.dispatcher = Dispatcher(service, component)
        iface = self.dispatcher.iface
        cached = frozenset(n for n, m in iface.methods.items() if m.advances or m.role != "call")
        self.server = rpc.RpcServer(bind, self._handle, iface=iface.name, iface_hash=iface.hash,
                                    iface_version=iface.version,
                                    cached_methods=cached, curve=curve, ctx=ctx,
                                    status=self._status, on_client_loss=on_client_loss,
                                    parent_pid=parent_pid, client_loss_after=client_loss_after)
        self.endpoint, self.hb_endpoint = self.server.endpoint, self.server.hb_endpoint

    def _status(self) -> dict:
        return {"state": self.dispatcher.state, "calls": self.dispatcher.calls}

    def load(self) -> dict:
        """What the registry shows of this service (`wavecouple ls`)."""
        return {**self._status(), "busy": self.server.busy}

    def _handle(self, method: str, args: dict) -> Any:
        d = self.dispatcher
        if method[:1] != "_":
            result = d.call_wire(method, args)
            if d.state == "finalized":
                self.server.stop_after_reply = True
            return result
        if method == "_ping":
            return {"t": time.time(), "state": d.state}
        if method == "_describe":
            return {**d.describe(), "endpoint": self.endpoint, "hb_endpoint": self.hb_endpoint,
                    "rpc": self.server.stats()}
        if method == "_shutdown":
            self.server.stop_after_reply = True
            return None
        return d.call_wire(method, args)               # raises MethodNotFound

    def ready_info(self) -> dict:
        i = self.dispatcher.iface
        return {"endpoint": self.endpoint, "hb_endpoint": self.hb_endpoint, "pid": os.getpid(),
                "interface": i.name, "version": i.version, "hash": i.hash,
                "component": self.dispatcher.component}

    def serve_forever(self) -> str:
        return self.server.serve_forever()

    def start_thread(self) -> threading.Thread:
        """Serve from a daemon thread (the inproc transport and tests)."""
        t = threading.Thread(target=self.serve_forever, name=f"svc-{self.dispatcher.component}",
                             daemon=True)
        t.start()
        return t


ORPHAN_WAIT_S = 10.0   # after the death signal, how long the launcher's process may take to go
PARENT_DEATH_SIGNAL = signal.SIGHUP   # the service runs in a session of its own: no terminal's
# set by the handler alone: a plain flag, no lock (a signal that comes again while the
# handler holds a lock, such as threading.Event.set's, would deadlock on it)
_parent_died = False


def _on_parent_death(signum: int, frame: object) -> None:
    """Stop, once: the signal comes again as each of the launcher's threads exits, and a
    second one must not cut the clean-up short."""
    global _parent_died
    if not _parent_died:
        _parent_died = True
        raise KeyboardInterrupt("the launcher died")


def _die_with_parent() -> None:
    """Linux: get PARENT_DEATH_SIGNAL when the parent dies (the launcher also passes
    --parent-pid); a signal of its own, so that the service knows why it stops."""
    signal.signal(PARENT_DEATH_SIGNAL, _on_parent_death)
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, PARENT_DEATH_SIGNAL, 0, 0, 0)      # PR_SET_PDEATHSIG
    except OSError:
        pass


WATCH_S = 0.5   # --watch-pid polling interval


def _watch(pid: int) -> None:
    """A daemon thread: SIGTERM to this process once ``pid`` is gone, exit 1 after 5 s
    more (a rank blocked in a collective whose peers died cannot run the handler)."""
    def loop() -> None:
        while True:
            time.sleep(WATCH_S)
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                break
            except PermissionError:
                continue
        print(f"watched process {pid} is gone: stopping", file=sys.stderr)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5.0)
        os._exit(1)

    threading.Thread(target=loop, name="watch-pid", daemon=True).start()


def _orphaned(ns: argparse.Namespace) -> bool:
    """Whether the process that launched this service is gone. The death signal comes
    when the thread that started the service exits, which may be a moment before its
    process has gone (this one is handed to a sibling thread first): wait for that."""
    if ns.parent_pid is not None:
        t_end = time.monotonic() + (ORPHAN_WAIT_S if _parent_died else 0.0)
        while os.getppid() == ns.parent_pid and time.monotonic() < t_end:
            time.sleep(0.02)
        if os.getppid() != ns.parent_pid:
            return True
        if _parent_died:
            print(f"the launcher's thread is gone but its process {ns.parent_pid} is still "
                  f"there after {ORPHAN_WAIT_S:g} s: its files are kept", file=sys.stderr)
        return False
    if ns.watch_pid is not None:
        try:
            os.kill(ns.watch_pid, 0)
        except ProcessLookupError:
            return True
        except PermissionError:
            pass
    return False


def _clean_up_after_parent(ns: argparse.Namespace) -> None:
    """A launcher killed outright (SIGKILL, the OOM killer) runs none of its clean-up: its
    service, exiting after it, removes the launcher's temporary log folder (no one is left
    to read the log) and the ipc socket files of its endpoints, with their folder once it is
    empty (the launcher's private ipc folder, shared by its services: the last one out
    removes it)."""
    if ns.orphan_cleanup is not None:
        shutil.rmtree(ns.orphan_cleanup, ignore_errors=True)
    endpoint = ns.bind
    for ep in (endpoint, transport.heartbeat_endpoint(endpoint)):
        transport.cleanup_endpoint(ep)
    if transport.scheme_of(endpoint) == "ipc":
        folder = Path(endpoint[len("ipc://"):]).parent
        if folder.name.startswith(f"wavecouple-{os.geteuid()}-"):
            try:
                folder.rmdir()
            except OSError:
                pass                      # not empty: a sibling service is still in it


def _on_sigterm(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="wavecouple serve", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("target", help="MODULE:CLASS of a generated Service subclass")
    ap.add_argument("--bind", default="tcp://127.0.0.1:0",
                    help="endpoint to bind (tcp://127.0.0.1:0 picks a free loopback port)")
    ap.add_argument("--name", default=None, help="component name used in messages")
    ap.add_argument("--keys", type=Path, default=None,
                    help="CurveZMQ key directory from `wavecouple keys` (needed for public "
                         "binds; a loopback tcp bind without it uses your own keys, "
                         "broker.keys.user_keys())")
    ap.add_argument("--on-client-loss", choices=("wait", "exit"), default="wait",
                    help="what to do when every client stops heartbeating")
    ap.add_argument("--client-loss-after", type=float, default=rpc.HUNG_AFTER_S,
                    metavar="SECONDS",
                    help="with --on-client-loss exit: how long every client must be silent "
                         "(default %(default)g s; short limits kill healthy runs on a busy host)")
    ap.add_argument("--parent-pid", type=int, default=None,
                    help="exit when this process is no longer the parent (set by the launcher)")
    ap.add_argument("--watch-pid", type=int, default=None,
                    help="exit when this process is gone (set by the launcher instead of "
                         "--parent-pid when a prefix such as mpiexec forks the service)")
    ap.add_argument("--register", default=None, metavar="BROKER",
                    help="register under --name with the broker at this address")
    ap.add_argument("--advertise", default=None,
                    help="address to register (default: the bound one, wildcard -> host IP)")
    ap.add_argument("--orphan-cleanup", type=Path, default=None, metavar="DIR",
                    help="a folder the launcher made for this service's log: removed if the "
                         "service exits after its launcher died (set by the launcher)")
    ns = ap.parse_args(argv)
    try:
        return _serve(ns)
    finally:
        if _orphaned(ns):
            _clean_up_after_parent(ns)


def _serve(ns: argparse.Namespace) -> int:
    signal.signal(signal.SIGTERM, _on_sigterm)
    if ns.parent_pid is not None:
        _die_with_parent()
        if os.getppid() != ns.parent_pid:
            print(f"parent {ns.parent_pid} already gone", file=sys.stderr)
            return 3
    if ns.watch_pid is not None:
        _die_with_parent()
        _watch(ns.watch_pid)
    cls = load_target(ns.target)
    worker = getattr(cls, "serve_as_worker", None)
    if worker is not None and worker():   # an MPI rank > 0: follows rank 0, serves nothing
        return 0
    curve = keys.server_curve(ns.keys) if ns.keys is not None else None
    if curve is None and transport.scheme_of(ns.bind) == "tcp" and transport.is_loopback(ns.bind):
        curve = keys.user_server_curve()          # tcp is always CurveZMQ, loopback included
    service = cls()
    host = ServiceHost(service, ns.bind, component=ns.name or cls.__name__, curve=curve,
                       on_client_loss=ns.on_client_loss, parent_pid=ns.parent_pid,
                       client_loss_after=ns.client_loss_after)
    registrar = None
    if ns.register is not None:
        from broker import naming

        if not ns.name:
            raise ValueError("--register needs --name (the name clients resolve as @NAME)")
        entry = naming.make_entry(ns.name, host.dispatcher.iface, ns.advertise or host.endpoint)
        client_keys = None                       # tcp is always CurveZMQ
        if transport.scheme_of(ns.register) == "tcp":
            client_keys = keys.client_curve(ns.keys) if ns.keys is not None \
                else keys.user_client_curve()
        registrar = naming.Registrar(ns.register, entry, host.load, client_keys)
        registrar.start()
    sys.stdout.write(READY_PREFIX + json.dumps(host.ready_info()) + "\n")
    sys.stdout.flush()
    os.dup2(sys.stderr.fileno(), sys.stdout.fileno())   # later prints go to the log
    try:
        reason = host.serve_forever()
    finally:
        if registrar is not None:
            registrar.stop()
    print(f"{host.dispatcher.component}: stopped ({reason})", file=sys.stderr)
    transport.stop_authenticators()
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except KeyboardInterrupt:
        sys.exit(130)
