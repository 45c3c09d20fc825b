"""RPC over every transport with real sockets and real processes."""

from __future__ import annotations

import dataclasses

import msgpack
import numpy as np
import pytest

from broker import wire
from broker.errors import (
    ArgumentTypeError,
    BadRequest,
    LifecycleError,
    MethodNotFound,
    RemoteError,
    RemoteInterfaceMismatch,
    RemoteTypeError,
)
from broker.launcher import Launcher
from tests.broker.conftest import TARGET, make_bundle
from tests.broker.iface.echo import EchoClient


def _same(a: object, b: object) -> bool:
    if dataclasses.is_dataclass(a):
        return type(a) is type(b) and all(_same(getattr(a, f.name), getattr(b, f.name))
                                          for f in dataclasses.fields(a))
    if isinstance(a, np.ndarray):
        return (isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape
                and a.tobytes() == np.ascontiguousarray(b).tobytes())
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return type(a) is type(b) and a == b


def test_every_type_round_trips_bit_identical(echo: EchoClient) -> None:
    rng = np.random.default_rng(7)
    for n in (0, 1, 5, 300):
        b = make_bundle(rng, n)
        assert _same(echo.echo(b), b)


@pytest.mark.parametrize("nbytes", [0, 8, 8 * 1024, 2**20, 10 * 2**20])
def test_array_sizes(echo: EchoClient, nbytes: int) -> None:
    a = np.random.default_rng(1).normal(size=nbytes // 8)
    out = echo.echo_array(a)
    assert out.dtype == np.float64 and out.tobytes() == a.tobytes()
    view = np.arange(40.0)[::3]
    assert np.array_equal(echo.echo_array(view), view)


def test_remote_exception_is_typed_and_service_survives(echo: EchoClient) -> None:
    with pytest.raises(ValueError, match="bad scene key") as exc:
        echo.fail("ValueError", "bad scene key")
    if isinstance(exc.value, RemoteError):                 # remote transports
        assert "in fail" in exc.value.remote_traceback
    with pytest.raises(ZeroDivisionError if echo.rpc is None else ArithmeticError):
        echo.fail("ZeroDivisionError", "x")
    assert echo.advance(1) == 1                           # still serving


@pytest.mark.parametrize("echo", ["inproc", "ipc", "tcp"], indirect=True)   # library: as given
def test_wrong_argument_types_are_refused_client_side(echo: EchoClient) -> None:
    with pytest.raises(ArgumentTypeError, match=r"Echo.advance\(n\): expected int64, got str"):
        echo.advance("3")  # type: ignore[arg-type]
    with pytest.raises(ArgumentTypeError, match="ndim 2 != 1"):
        echo.echo_array(np.zeros((2, 2)))
    with pytest.raises(ArgumentTypeError, match="does not convert safely"):
        echo.echo_array(np.zeros(3, np.complex128))  # type: ignore[arg-type]
    assert echo.counter() == 0


def test_lifecycle_guard() -> None:
    with Launcher() as launcher:
        c = launcher.start(EchoClient, TARGET, name="echo", transport_name="ipc")
        with pytest.raises(LifecycleError, match="advance called before setup"):
            c.advance(1)
        c.setup({})
        with pytest.raises(LifecycleError, match="setup called twice"):
            c.setup({})
        c.finalize()


def _raw(client: EchoClient, header: dict) -> dict:
    rpc = client.rpc
    assert rpc is not None
    rid = rpc.new_id()
    rpc.send_raw(wire.encode({"v": 1, "id": rid, "iface": "Echo",
                              "hash": client.INTERFACE.hash, **header}))
    try:
        return {"result": rpc.wait(rid, "raw", timeout=5)}
    except RemoteError as e:
        return {"error": e}


def test_bad_requests_get_error_replies_and_service_stays_up(spawned) -> None:
    client, _ = spawned
    rpc = client.rpc
    r = _raw(client, {"method": "nope", "args": {}})
    assert isinstance(r["error"], MethodNotFound)
    r = _raw(client, {"method": "advance", "args": {"n": "x"}})
    assert isinstance(r["error"], RemoteTypeError) and "expected int64" in str(r["error"])
    r = _raw(client, {"method": "advance", "args": {"m": 1}})
    assert "missing ['n'], unexpected ['m']" in str(r["error"])
    r = _raw(client, {"method": "advance", "args": {"n": 1}, "hash": "0" * 64})
    assert isinstance(r["error"], RemoteInterfaceMismatch)
    for garbage in ([b"\xc1garbage"], [msgpack.packb({"v": 1, "id": 99})],
                    [msgpack.packb({"a": msgpack.ExtType(1, msgpack.packb([1, "<f8", [10**9]]))}),
                     b"x"]):
        rpc.send_raw(garbage)
    rpc.send_raw([b"\x00" * (17 * 2**20)])                  # oversize header
    assert client.counter() == 0 and client.advance(2) == 2  # still up, state intact


def test_bad_request_reply_is_badrequest(spawned) -> None:
    client, _ = spawned
    rpc = client.rpc
    rpc.send_raw([msgpack.packb({"v": 1, "id": 4242})])       # lacks iface, method, ...
    with pytest.raises(BadRequest, match="lacks 'iface'"):
        rpc.wait(4242, "raw", timeout=5)


def test_repeated_request_id_returns_cached_reply(spawned) -> None:
    client, _ = spawned
    rpc = client.rpc
    rid = rpc.new_id()
    first = rpc.call("advance", {"n": 5}, request_id=rid)
    again = rpc.call("advance", {"n": 5}, request_id=rid)     # a retry of the same request
    assert first == again == 5 and client.counter() == 5
    assert client.advance(5) == 10                             # a new id runs again


def test_describe_names_the_interface(spawned) -> None:
    client, proc = spawned
    d = client.describe()
    assert d["interface"] == "Echo" and d["version"] == "1.2.0" and d["pid"] == proc.pid
    assert d["hash"] == client.INTERFACE.hash and d["state"] == "ready"
    assert d["methods"]["advance"]["advances"] is True


def _no_peer(monkeypatch: pytest.MonkeyPatch) -> str:
    """A loopback tcp endpoint nobody listens on, with every DEALER connected to it made
    with ZMQ_IMMEDIATE (set before connect, or it does not apply): no queue without a
    peer, so a send blocks, as after a connection refused at the CURVE handshake."""
    import socket

    import zmq

    from broker import transport

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]

    def no_peer(endpoint, *, identity=b"", ctx=None, **kw):
        sock = (ctx or transport.context()).socket(zmq.DEALER)
        sock.setsockopt(zmq.LINGER, 0)
        if identity:
            sock.setsockopt(zmq.ROUTING_ID, identity)
        sock.setsockopt(zmq.IMMEDIATE, 1)
        sock.connect(endpoint)
        return sock

    monkeypatch.setattr(transport, "connect_dealer", no_peer)
    return f"tcp://127.0.0.1:{port}"


def test_a_handshake_whose_send_would_block_is_no_answer_within_the_timeout(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A DEALER with no peer (its only connection refused at the CURVE handshake and not
    reconnected) blocks on send; the handshake bounds the send by its timeout and says no
    answer."""
    import time

    from broker.errors import ConnectError

    endpoint = _no_peer(monkeypatch)
    t0 = time.monotonic()
    with pytest.raises(ConnectError, match="no answer from"):
        EchoClient.connect(endpoint, connect_timeout=0.5)
    assert time.monotonic() - t0 < 5.0


def test_a_request_with_no_connection_to_queue_on_is_service_died(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The same blocked send in a call: the client checks liveness while it waits and
    raises ServiceDied after its silence limit instead of hanging in send."""
    import time

    from broker import rpc
    from broker.errors import ServiceDied

    endpoint = _no_peer(monkeypatch)
    client = rpc.RpcClient(endpoint, endpoint, iface="Echo", iface_hash="0",
                           hb_period=0.1, dead_after=1.0)
    try:
        t0 = time.monotonic()
        with pytest.raises(ServiceDied, match="no heartbeat"):
            client.call("advance", {"n": 1})
        assert time.monotonic() - t0 < 5.0
    finally:
        client.close()
