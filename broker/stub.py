"""Base classes of generated clients and services, and the two kinds of channel.

A generated ``<Name>Client`` calls ``self._call(method, args)``; the channel behind it is
either a :class:`LibraryChannel` (the CTL "library" mode: a direct in-process call, no
serialisation) or a :class:`RemoteChannel` (typed conversion + :class:`broker.rpc.RpcClient`
over inproc, ipc or tcp). Connecting performs a ``_describe`` handshake and refuses a
service generated from another interface file, naming both versions and hashes. A tcp
connection without ``curve`` uses the user's own keys (:func:`broker.keys.user_keys`):
tcp is always CurveZMQ.
"""

from __future__ import annotations

import abc
import time
from typing import Any, ClassVar, Self

import zmq

from broker import keys, rpc, transport, wire
from broker.dispatch import Dispatcher
from broker.errors import ConnectError, InterfaceMismatch, ServiceDied
from broker.interface import Interface


class ServiceBase(abc.ABC):  # noqa: B024 - generated subclasses add the abstract methods
    """Base of generated Service classes. Subclass the generated one, not this."""

    INTERFACE: ClassVar[Interface]


class LibraryChannel:
    """Direct in-process calls through the lifecycle guard (no serialisation)."""

    def __init__(self, service: ServiceBase, component: str | None = None):
        self.dispatcher = Dispatcher(service, component)
        self.component = self.dispatcher.component

    def call(self, method: str, args: tuple) -> Any:
        return self.dispatcher.call_local(method, args)

    def describe(self) -> dict:
        return self.dispatcher.describe()

    def close(self) -> None:
        pass


class RemoteChannel:
    """Typed calls over an RpcClient: converts arguments and results by the interface."""

    def __init__(self, iface: Interface, client: rpc.RpcClient,
                 call_timeout: float | None = None):
        self.iface, self.rpc, self.call_timeout = iface, client, call_timeout
        self.component = client.component

    def call(self, method: str, args: tuple) -> Any:
        plan = self.iface.plans[method]
        wire_args = {name: conv(v, path) for name, conv, v, path in
                     zip(plan.names, plan.args_to_wire, args, plan.client_paths, strict=True)}
        result = self.rpc.call(method, wire_args, timeout=self.call_timeout)
        return plan.result_from_wire(result, f"{self.iface.name}.{method} result")

    def describe(self) -> dict:
        return self.rpc.call("_describe", {}, timeout=10.0)

    def close(self) -> None:
        self.rpc.close()


class ClientBase:
    """Base of generated Client classes."""

    INTERFACE: ClassVar[Interface]

    def __init__(self, channel: LibraryChannel | RemoteChannel):
        self._channel = channel
        self.component = channel.component

    def _call(self, method: str, args: tuple) -> Any:
        return self._channel.call(method, args)

    @classmethod
    def in_process(cls, service: ServiceBase, component: str | None = None) -> Self:
        """A client calling ``service`` directly in this process (library transport)."""
        if type(service).INTERFACE.hash != cls.INTERFACE.hash:
            raise InterfaceMismatch(_mismatch_text(cls.INTERFACE, type(service).INTERFACE.version,
                                                   type(service).INTERFACE.hash))
        return cls(LibraryChannel(service, component))

    @classmethod
    def connect(cls, endpoint: str, *, hb_endpoint: str | None = None,
                component: str | None = None, curve: transport.CurveClient | None = None,
                process: rpc.ProcessHandle | None = None, connect_timeout: float = 10.0,
                call_timeout: float | None = None, ctx: zmq.Context | None = None,
                dead_after: float = rpc.PEER_DEAD_AFTER_S) -> Self:
        """Connect to a running service and check that it implements this interface.

        ``hb_endpoint`` defaults to what the service reports in its handshake;
        ``dead_after``: see :class:`broker.rpc.RpcClient`. tcp without ``curve``: the user's
        own keys (a service started by hand on loopback without --keys has them too).
        """
        name = component or cls.INTERFACE.name
        if curve is None and transport.scheme_of(endpoint) == "tcp":
            curve = keys.user_client_curve()
        desc = _handshake(endpoint, cls.INTERFACE, name, curve, connect_timeout, process, ctx)
        if desc["hash"] != cls.INTERFACE.hash:
            raise InterfaceMismatch(_mismatch_text(cls.INTERFACE, desc["version"], desc["hash"],
                                                   endpoint))
        client = rpc.RpcClient(endpoint, hb_endpoint or desc["hb_endpoint"],
                               iface=cls.INTERFACE.name, iface_hash=cls.INTERFACE.hash,
                               component=name, curve=curve, process=process, ctx=ctx,
                               dead_after=dead_after)
        return cls(RemoteChannel(cls.INTERFACE, client, call_timeout))

    def describe(self) -> dict:
        """The service's identity: interface, version, hash, state, pid, host, methods."""
        return self._channel.describe()

    @property
    def rpc(self) -> rpc.RpcClient | None:
        """The RPC client of a remote channel (None in library mode)."""
        return getattr(self._channel, "rpc", None)

    def close(self) -> None:
        self._channel.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _mismatch_text(iface: Interface, other_version: str, other_hash: str, where: str = "") -> str:
    at = f" at {where}" if where else ""
    return (f"interface mismatch{at}: client speaks {iface.name} {iface.version} "
            f"(hash {iface.hash[:12]}), service speaks {iface.name} {other_version} "
            f"(hash {other_hash[:12]}); rerun `wavecouple gen` and restart the service")


def _handshake(endpoint: str, iface: Interface, component: str,
               curve: transport.CurveClient | None, timeout: float,
               process: rpc.ProcessHandle | None, ctx: zmq.Context | None) -> dict:
    """Ask `_describe` over a bare DEALER (no heartbeats yet) within ``timeout``."""
    ctx = ctx or transport.context()
    lim = wire.DEFAULT_LIMITS
    sock = transport.connect_dealer(endpoint, identity=b"hs" + time.time_ns().to_bytes(8, "big"),
                                    curve=curve, ctx=ctx, max_msg_bytes=lim.max_frame_bytes)
    no_answer = (f"no answer from {endpoint} within {timeout:g} s (wrong address, service not "
                 "running, or its CurveZMQ keys refused this client)")
    try:
        # a DEALER whose only connection failed its CURVE handshake has no peer and is not
        # reconnected: its send would block for ever, so it is bounded by the timeout too
        sock.setsockopt(zmq.SNDTIMEO, max(int(timeout * 1000), 1))
        try:
            sock.send_multipart(wire.request(0, iface.name, iface.hash, "_describe", {}))
        except zmq.Again:
            raise ConnectError(no_answer) from None
        t_end = time.monotonic() + timeout
        while time.monotonic() < t_end:
            if process is not None and (code := process.poll()) is not None:
                raise ServiceDied(component, code, process.stderr_tail(),
                                  "the process exited before the handshake")
            if sock.poll(100):
                header = wire.decode(transport.recv_frames(
                    sock, 1, max_frames=lim.max_frames, max_bytes=lim.max_total_bytes), lim)
                if header.get("ok"):
                    return header["result"]
                err = header.get("error") or {}
                if err.get("type") == "InterfaceMismatch":
                    raise InterfaceMismatch(
                        f"interface mismatch at {endpoint}: client speaks {iface.name} "
                        f"{iface.version} (hash {iface.hash[:12]}); {err.get('message')}")
                raise ConnectError(f"{endpoint}: handshake refused: {err.get('message')}")
        raise ConnectError(no_answer)
    finally:
        sock.close(0)
