"""Transport: ZeroMQ sockets that move frames of bytes. Knows nothing of messages.

Endpoints: ``inproc://name`` (same process), ``ipc:///path`` (same host), ``tcp://host:port``
(any host; port 0 or ``*`` picks a free one). Services bind ROUTER sockets, clients connect
DEALER sockets. tcp binds to loopback unless CurveZMQ keys are given: a public bind without
keys is refused. Keys come from ``wavecouple keys DIR`` (see :mod:`broker.keys`).
"""

from __future__ import annotations

import ipaddress
import os
import tempfile
import uuid
from dataclasses import dataclass
from pathlib import Path

import zmq

from broker.errors import SecurityError

SCHEMES = ("inproc", "ipc", "tcp")
_context: zmq.Context | None = None


def context() -> zmq.Context:
    """The process-wide ZeroMQ context (inproc endpoints need a shared one)."""
    global _context
    if _context is None or _context.closed:
        _context = zmq.Context()
    return _context


def scheme_of(endpoint: str) -> str:
    scheme, sep, rest = endpoint.partition("://")
    if not sep or scheme not in SCHEMES or not rest:
        raise ValueError(f"endpoint {endpoint!r}: expected inproc://NAME, ipc:///PATH or "
                         "tcp://HOST:PORT")
    return scheme


def tcp_host(endpoint: str) -> str:
    rest = endpoint.partition("://")[2]
    host, _, port = rest.rpartition(":")
    if not host or not port:
        raise ValueError(f"endpoint {endpoint!r}: tcp needs HOST:PORT")
    return host.strip("[]")


def is_loopback(endpoint: str) -> bool:
    """True for inproc/ipc, and for tcp on 127.0.0.0/8, ::1 or localhost."""
    if scheme_of(endpoint) != "tcp":
        return True
    host = tcp_host(endpoint)
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False                        # a host name or '*': treat as public


def default_endpoint(transport: str, name: str = "svc") -> str:
    """A fresh endpoint for a transport: tcp on a free loopback port, ipc in a temp dir."""
    if transport == "tcp":
        return "tcp://127.0.0.1:0"
    if transport == "ipc":
        d = Path(tempfile.gettempdir()) / f"wavecouple-{os.getuid()}"
        d.mkdir(mode=0o700, exist_ok=True)
        return f"ipc://{d}/{name}-{uuid.uuid4().hex[:10]}.sock"
    if transport == "inproc":
        return f"inproc://{name}-{uuid.uuid4().hex[:10]}"
    raise ValueError(f"transport {transport!r}: expected one of inproc, ipc, tcp (or library, "
                     "which needs no socket)")


def heartbeat_endpoint(endpoint: str) -> str:
    """Where a service bound at ``endpoint`` binds its heartbeat socket."""
    scheme = scheme_of(endpoint)
    if scheme == "tcp":
        return f"tcp://{tcp_host(endpoint)}:0"
    return endpoint + ".hb"


@dataclass(frozen=True)
class CurveServer:
    """Server-side CurveZMQ settings: its key pair and the directory of authorised clients."""

    public: bytes
    secret: bytes
    authorized_dir: str


@dataclass(frozen=True)
class CurveClient:
    """Client-side CurveZMQ settings: its key pair and the server's public key."""

    public: bytes
    secret: bytes
    server_public: bytes


_authenticators: dict[int, object] = {}


def _start_authenticator(ctx: zmq.Context, curve: CurveServer) -> None:
    from zmq.auth.thread import ThreadAuthenticator

    key = id(ctx)
    auth = _authenticators.get(key)
    if auth is None:
        auth = ThreadAuthenticator(ctx)
        auth.start()
        _authenticators[key] = auth
    auth.configure_curve(domain="*", location=curve.authorized_dir)  # type: ignore[attr-defined]


def stop_authenticators() -> None:
    for auth in _authenticators.values():
        auth.stop()  # type: ignore[attr-defined]
    _authenticators.clear()


def bind_router(endpoint: str, *, curve: CurveServer | None = None,
                ctx: zmq.Context | None = None, max_msg_bytes: int = -1) -> tuple[zmq.Socket, str]:
    """Bind a ROUTER socket; returns it and the actual endpoint (port resolved)."""
    scheme = scheme_of(endpoint)
    if scheme == "tcp" and not is_loopback(endpoint) and curve is None:
        raise SecurityError(f"binding {endpoint} exposes the service beyond this host and needs "
                            "CurveZMQ keys: run `wavecouple keys DIR` and pass --keys DIR "
                            "(or bind tcp://127.0.0.1:PORT)")
    ctx = ctx or context()
    sock = ctx.socket(zmq.ROUTER)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt(zmq.ROUTER_HANDOVER, 1)
    if max_msg_bytes > 0:
        sock.setsockopt(zmq.MAXMSGSIZE, max_msg_bytes)
    if curve is not None:
        _start_authenticator(ctx, curve)
        sock.curve_secretkey = curve.secret
        sock.curve_publickey = curve.public
        sock.curve_server = True
    try:
        if scheme == "tcp" and (endpoint.endswith(":0") or endpoint.endswith(":*")):
            host = endpoint.rsplit(":", 1)[0]
            sock.bind(host + ":*")
        else:
            if scheme == "ipc":
                Path(endpoint[len("ipc://"):]).parent.mkdir(parents=True, exist_ok=True)
            sock.bind(endpoint)
    except zmq.ZMQError as e:
        sock.close(0)
        raise OSError(f"cannot bind {endpoint}: {e}") from e
    actual = sock.getsockopt_string(zmq.LAST_ENDPOINT)
    if scheme == "inproc":
        actual = endpoint
    return sock, actual


def connect_dealer(endpoint: str, *, identity: bytes, curve: CurveClient | None = None,
                   ctx: zmq.Context | None = None) -> zmq.Socket:
    """Connect a DEALER socket with a fixed routing identity."""
    scheme_of(endpoint)
    ctx = ctx or context()
    sock = ctx.socket(zmq.DEALER)
    sock.setsockopt(zmq.LINGER, 0)
    sock.setsockopt(zmq.ROUTING_ID, identity)
    sock.setsockopt(zmq.IMMEDIATE, 0)
    if curve is not None:
        sock.curve_secretkey = curve.secret
        sock.curve_publickey = curve.public
        sock.curve_serverkey = curve.server_public
    sock.connect(endpoint)
    return sock


def recv_frames(sock: zmq.Socket, n_copy: int) -> list | None:
    """Receive a multipart message: the first ``n_copy`` frames (routing id, header) as
    bytes, the rest (array data) as zero-copy zmq.Frames. Bytes are cheaper for the small
    frames every message has; frames avoid copying large arrays.

    On a socket with ZMQ_RCVTIMEO set, returns None when nothing came in that time. Callers
    wait that way, with a blocking receive, rather than with a poll followed by a receive:
    ~20 us less per message on an idle VM (measured beside benchmarks/bench_rpc.py). The
    rest of a multipart message is there once its first frame is.
    """
    try:
        frames: list = [sock.recv(copy=True)]
    except zmq.Again:
        return None
    while sock.rcvmore:
        frames.append(sock.recv(copy=len(frames) < n_copy))
    return frames


def cleanup_endpoint(endpoint: str) -> None:
    """Remove the socket file of an ipc endpoint (after its socket is closed)."""
    if endpoint.startswith("ipc://"):
        try:
            os.unlink(endpoint[len("ipc://"):])
        except OSError:
            pass
