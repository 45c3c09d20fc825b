"""RPC: request ids, the reply cache, heartbeats, timeouts and errors, over wire + transport.

Server: one ROUTER socket served in the calling thread (methods run inline, so a call costs
what raw pyzmq costs plus the codec) and a heartbeat ROUTER socket in its own thread, so
liveness never depends on how long a method runs. Client: a DEALER for calls and a
heartbeat DEALER in a background thread. A call waits for its reply while checking that
heartbeats still arrive (and, for a spawned service, that the process lives); a dead peer
raises ServiceDied, never hangs: a spawned service at once when it exits, a peer known only
by its address after PEER_DEAD_AFTER_S of silence. A late heartbeat is never a death: the
limits below are many periods long, because a loaded machine starves heartbeat threads.
A retried request id of a state-advancing method gets the cached reply, not a re-run.

Every socket is bounded (wire.Limits; heartbeat sockets wire.HEARTBEAT_LIMITS): frames by
ZMQ_MAXMSGSIZE, messages by the multipart budget, and the server's per-client tables by the
REPLY_CACHE_* and HEARTBEAT_CLIENTS constants below (docs/protocol.md "Limits").
"""

from __future__ import annotations

import _thread
import os
import threading
import time
import traceback
import uuid
from collections import OrderedDict
from collections.abc import Callable
from typing import Any, Protocol

import zmq

from broker import transport, wire
from broker.errors import MessageTooLarge, RpcTimeout, ServiceDied, WireError, remote_error

# The liveness constants, all of them (docs/protocol.md "Liveness" explains the rules).
HEARTBEAT_PERIOD_S = 0.25     # how often each side says it is alive
# A loaded machine can starve a heartbeat thread for seconds (a test suite beside a run
# on 2 cores, a first run compiling kernels), so no limit is a few periods: silence is a
# death only when long.
PEER_DEAD_AFTER_S = 10.0      # a service known only by its address (no process handle to
#                               poll: remote, tcp --connect) silent this long is dead
HUNG_AFTER_S = 30.0           # a spawned service that still runs but is silent this long is
#                               hung (its death is seen at once by its exit); and a service
#                               with on_client_loss="exit" quits after this long without a
#                               client heartbeat (a spawned one also quits when its parent dies)
# Bounded server tables (a client id costs nothing to make up: 20 000 of them grew an
# unbounded table by 35 MB, kept).
REPLY_CACHE_PER_CLIENT = 16   # cached replies of state-advancing methods, per client (LRU)
REPLY_CACHE_CLIENTS = 64      # clients with cached replies; the least recently active goes
REPLY_CACHE_BYTES = 64 * 2**20  # all cached replies together (larger ones are not kept)
HEARTBEAT_CLIENTS = 1024      # heartbeat table: the stalest goes; and a client silent for
#                               client_loss_after (HUNG_AFTER_S) is pruned with its replies


class ProcessHandle(Protocol):
    """What the client needs to know of a locally spawned service process."""

    def poll(self) -> int | None: ...
    def stderr_tail(self, lines: int = 20) -> str: ...


class RpcClient:
    """Calls one service. Not thread-safe: one caller thread per client."""

    def __init__(self, endpoint: str, hb_endpoint: str, *, iface: str, iface_hash: str,
                 component: str = "service", curve: transport.CurveClient | None = None,
                 process: ProcessHandle | None = None, ctx: zmq.Context | None = None,
                 limits: wire.Limits = wire.DEFAULT_LIMITS,
                 hb_period: float = HEARTBEAT_PERIOD_S, dead_after: float = PEER_DEAD_AFTER_S):
        """``dead_after``: seconds of heartbeat silence after which a service without a
        ``process`` handle is dead; with one, silence is a hang only after HUNG_AFTER_S."""
        self.endpoint, self.hb_endpoint = endpoint, hb_endpoint
        self.iface, self.iface_hash, self.component = iface, iface_hash, component
        self.process, self.limits = process, limits
        self.hb_period, self.dead_after = hb_period, dead_after
        self.session = uuid.uuid4().bytes
        self._ctx = ctx or transport.context()
        self._sock = transport.connect_dealer(endpoint, identity=self.session, curve=curve,
                                              ctx=self._ctx,
                                              max_msg_bytes=limits.max_frame_bytes)
        self._sock.rcvtimeo = max(1, int(hb_period * 1000 / 2))   # liveness checks between
        self._sock.sndtimeo = self._sock.rcvtimeo     # a send with no peer (_send) as well
        self._next_id = 1
        self._dead: ServiceDied | None = None
        self.last_seen = time.monotonic()
        self.server_status: dict = {}
        self._stop = threading.Event()
        self._hb = threading.Thread(target=self._heartbeat_loop, args=(curve,),
                                    name=f"hb-client-{component}", daemon=True)
        self._hb.start()

    # -- liveness ---------------------------------------------------------------------------
    def _heartbeat_loop(self, curve: transport.CurveClient | None) -> None:
        hb = wire.HEARTBEAT_LIMITS
        sock = transport.connect_dealer(self.hb_endpoint, identity=self.session + b"hb",
                                        curve=curve, ctx=self._ctx,
                                        max_msg_bytes=hb.max_frame_bytes)
        msg = wire.encode({"v": wire.PROTOCOL_VERSION, "hb": 1})
        sock.sndtimeo = max(1, int(self.hb_period * 1000))   # no peer: a beat is skipped
        try:
            while not self._stop.is_set():
                try:
                    sock.send_multipart(msg)
                except zmq.Again:
                    continue
                deadline = time.monotonic() + self.hb_period
                while (left := deadline - time.monotonic()) > 0:
                    if sock.poll(int(left * 1000) + 1, zmq.POLLIN):
                        try:
                            frames = transport.recv_frames(sock, 1, max_frames=hb.max_frames,
                                                           max_bytes=hb.max_total_bytes)
                            status = wire.decode(frames, hb)
                        except WireError:      # not a heartbeat answer: no sign of life
                            continue
                        self.last_seen = time.monotonic()
                        self.server_status = status
                    if self._stop.is_set():
                        return
        finally:
            sock.close(0)

    def check_alive(self) -> None:
        """Raise ServiceDied if the process exited or heartbeats stopped."""
        if self._dead is not None:
            raise self._dead
        if self.process is not None:
            code = self.process.poll()
            if code is not None:
                self._dead = ServiceDied(self.component, code, self.process.stderr_tail(),
                                         "the process exited")
                raise self._dead
        silent = time.monotonic() - self.last_seen
        limit = self.silence_limit()
        if silent > limit:
            tail = self.process.stderr_tail() if self.process is not None else ""
            self._dead = ServiceDied(self.component, None, tail,
                                     f"no heartbeat from {self.hb_endpoint} for {silent:.1f} s")
            raise self._dead

    def silence_limit(self) -> float:
        """Seconds without a heartbeat after which the service is declared dead."""
        if self.process is not None:          # alive (poll() above): tolerate a busy spell
            return max(self.dead_after, HUNG_AFTER_S)
        return self.dead_after

    # -- calls ------------------------------------------------------------------------------
    def new_id(self) -> int:
        rid = self._next_id
        self._next_id += 1
        return rid

    def call(self, method: str, args: dict, *, timeout: float | None = None,
             request_id: int | None = None) -> Any:
        """Send one request and wait for its reply; returns the decoded result."""
        if self._dead is not None:
            raise self._dead
        rid = self.new_id() if request_id is None else request_id
        frames = wire.request(rid, self.iface, self.iface_hash, method, args)
        wire.check_frames(frames, self.limits)    # the service would drop it unanswered
        self._send(frames)
        return self.wait(rid, method, timeout)

    def _send(self, frames: list[Any]) -> None:
        """Queue a request. A DEALER with no connection to queue it on (between a refused
        handshake and the reconnection, say) blocks in send: check liveness meanwhile, so
        that a service that never answers is ServiceDied, not a hang."""
        copy = wire.frames_send_copy_flags(frames)
        while True:
            try:
                self._sock.send_multipart(frames, copy=copy)
                return
            except zmq.Again:
                self.check_alive()

    def wait(self, rid: int, method: str, timeout: float | None = None) -> Any:
        t_end = None if timeout is None else time.monotonic() + timeout
        lim = self.limits
        while True:
            try:
                frames = transport.recv_frames(self._sock, 1, max_frames=lim.max_frames,
                                               max_bytes=lim.max_total_bytes)
            except MessageTooLarge as e:
                if e.head and wire.peek_id(e.head[0]) == rid:
                    raise WireError(f"{self.component}.{method}: the reply was refused: "
                                    f"{e}") from None
                continue                          # someone else's, or no id to tell
            if frames is not None:
                self.last_seen = time.monotonic()
                header = wire.decode(frames, self.limits)
                if header.get("id") != rid:
                    continue                      # a late reply to an abandoned request
                if header.get("ok") is True:
                    return header.get("result")
                err = header.get("error") or {}
                raise remote_error(str(err.get("type", "RemoteError")),
                                   str(err.get("message", "")), str(err.get("traceback", "")),
                                   self.component)
            self.check_alive()
            if t_end is not None and time.monotonic() > t_end:
                raise RpcTimeout(self.component, method, timeout or 0.0)

    def send_raw(self, frames: list[Any]) -> None:
        """Send frames as they are (tests and fuzzing of the service's decoder)."""
        self._send(frames)

    def close(self) -> None:
        self._stop.set()
        self._hb.join(timeout=2)
        self._sock.close(0)


class RpcServer:
    """Serves requests on a ROUTER socket; heartbeats on a second one in a thread."""

    def __init__(self, endpoint: str, handler: Callable[[str, dict], Any], *, iface: str,
                 iface_hash: str, iface_version: str = "",
                 cached_methods: frozenset[str] = frozenset(),
                 curve: transport.CurveServer | None = None, ctx: zmq.Context | None = None,
                 limits: wire.Limits = wire.DEFAULT_LIMITS,
                 status: Callable[[], dict] | None = None,
                 on_client_loss: str = "wait", parent_pid: int | None = None,
                 hb_period: float = HEARTBEAT_PERIOD_S, client_loss_after: float = HUNG_AFTER_S):
        """``on_client_loss="exit"``: stop once every client has been silent for
        ``client_loss_after`` seconds; ``parent_pid``: stop when that is no longer the parent."""
        if on_client_loss not in ("wait", "exit"):
            raise ValueError(f"on_client_loss={on_client_loss!r}: expected 'wait' or 'exit'")
        if not client_loss_after > 0:
            raise ValueError(f"client_loss_after={client_loss_after!r}: expected seconds > 0")
        self.handler, self.iface, self.iface_hash = handler, iface, iface_hash
        self.iface_version = iface_version
        self.cached_methods, self.limits, self.status = cached_methods, limits, status
        self.on_client_loss, self.parent_pid = on_client_loss, parent_pid
        self.hb_period, self.client_loss_after = hb_period, client_loss_after
        self._ctx = ctx or transport.context()
        self._sock, self.endpoint = transport.bind_router(
            endpoint, curve=curve, ctx=self._ctx, max_msg_bytes=limits.max_frame_bytes)
        try:
            self._hb_sock, self.hb_endpoint = transport.bind_router(
                transport.heartbeat_endpoint(self.endpoint), curve=curve, ctx=self._ctx,
                max_msg_bytes=wire.HEARTBEAT_LIMITS.max_frame_bytes)
        except BaseException:
            self._sock.close(0)
            transport.cleanup_endpoint(self.endpoint)
            raise
        # client id -> request id -> (reply frames, bytes); both levels least recent first
        self._cache: OrderedDict[bytes, OrderedDict[int, tuple[list[Any], int]]] = \
            OrderedDict()
        self._cache_bytes = 0
        self._cache_lock = threading.Lock()       # the heartbeat thread prunes it too
        self._sessions: OrderedDict[bytes, float] = OrderedDict()   # hb id -> last seen
        self.busy: str | None = None
        self._in_main = False
        self.stop_after_reply = False         # set by the handler (finalize, _shutdown)
        self.stop_requested = threading.Event()
        self.exit_reason = ""
        self._hb = threading.Thread(target=self._heartbeat_loop, name="hb-server", daemon=True)

    def _heartbeat_loop(self) -> None:
        sock = self._hb_sock
        hb = wire.HEARTBEAT_LIMITS
        sessions = self._sessions
        ever_seen = False
        while not self.stop_requested.is_set():
            if sock.poll(int(self.hb_period * 1000)):
                try:
                    frames = transport.recv_frames(sock, 2, max_frames=hb.max_frames,
                                                   max_bytes=hb.max_total_bytes, envelope=1)
                    ident = frames[0]
                    ok = len(frames) == 2 and wire.decode(frames[1:], hb).get("hb") == 1
                except WireError:                 # oversize or not a heartbeat: ignored
                    ok = False
                if ok:
                    sessions[ident] = time.monotonic()
                    sessions.move_to_end(ident)
                    while len(sessions) > HEARTBEAT_CLIENTS:
                        self._forget(sessions.popitem(last=False)[0])
                    ever_seen = True
                    info = {"v": wire.PROTOCOL_VERSION, "hb": 1, "busy": self.busy,
                            "pid": os.getpid()}
                    if self.status is not None:
                        try:
                            info.update(self.status())
                        except Exception:  # status is advisory; never kill liveness for it
                            pass
                    sock.send_multipart([ident, *wire.encode(info)])
            now = time.monotonic()
            if self.parent_pid is not None and os.getppid() != self.parent_pid:
                self._request_exit("parent process died")
            limit = self.client_loss_after
            while sessions and now - next(iter(sessions.values())) > limit:
                self._forget(sessions.popitem(last=False)[0])    # silent longer than that
            if ever_seen and self.on_client_loss == "exit" and not sessions:
                self._request_exit(f"no client heartbeat for {limit:g} s")

    def _forget(self, hb_ident: bytes) -> None:
        """A client left the heartbeat table: drop its cached replies too."""
        ident = hb_ident[:-2] if hb_ident.endswith(b"hb") else hb_ident
        with self._cache_lock:
            per = self._cache.pop(ident, None)
            if per is not None:
                self._cache_bytes -= sum(n for _, n in per.values())

    def _cached(self, ident: bytes, rid: int) -> list[Any] | None:
        with self._cache_lock:
            per = self._cache.get(ident)
            hit = per.get(rid) if per is not None else None
            if hit is None:
                return None
            per.move_to_end(rid)
            self._cache.move_to_end(ident)
            return hit[0]

    def _keep(self, ident: bytes, rid: int, out: list[Any]) -> None:
        size = sum(wire._nbytes(f) for f in out)
        if size > REPLY_CACHE_BYTES:
            return
        with self._cache_lock:
            cache = self._cache
            per = cache.get(ident)
            if per is None:
                per = cache[ident] = OrderedDict()
            else:
                cache.move_to_end(ident)
            old = per.pop(rid, None)
            self._cache_bytes += size - (old[1] if old is not None else 0)
            per[rid] = (out, size)
            while len(per) > REPLY_CACHE_PER_CLIENT:
                self._cache_bytes -= per.popitem(last=False)[1][1]
            while cache and (len(cache) > REPLY_CACHE_CLIENTS
                             or self._cache_bytes > REPLY_CACHE_BYTES):
                _, gone = cache.popitem(last=False)
                self._cache_bytes -= sum(n for _, n in gone.values())

    def stats(self) -> dict:
        """Sizes of the per-client tables (reported by `_describe`)."""
        with self._cache_lock:
            return {"reply_cache_clients": len(self._cache),
                    "reply_cache_replies": sum(len(p) for p in self._cache.values()),
                    "reply_cache_bytes": self._cache_bytes,
                    "heartbeat_clients": len(self._sessions)}

    def _request_exit(self, reason: str) -> None:
        if not self.stop_requested.is_set():
            self.exit_reason = reason
            self.stop_requested.set()
            if self._in_main:
                _thread.interrupt_main()      # breaks a long method in the main thread too

    def _reply(self, ident: bytes, frames: list[Any]) -> None:
        self._sock.send_multipart([ident, *frames], copy=wire.frames_send_copy_flags(frames))

    def handle(self, ident: bytes, frames: list[Any]) -> bool:
        """Handle one request; returns False when the service should stop after it."""
        rid: Any = None
        try:
            header = wire.decode(frames, self.limits)
            rid = header.get("id")
            wire.check_request(header)
        except WireError as e:
            self._reply(ident, wire.reply_error(rid if isinstance(rid, int) else None,
                                                "BadRequest", str(e)))
            return True
        method = header["method"]
        # every method, the built-ins (_describe, _shutdown, ...) included, is answered only
        # to a request naming this interface and hash
        if header["iface"] != self.iface or header["hash"] != self.iface_hash:
            self._reply(ident, wire.reply_error(
                rid, "InterfaceMismatch",
                f"the request is for {header['iface']} (hash {header['hash'][:12]}), this "
                f"service speaks {self.iface} {self.iface_version} (hash "
                f"{self.iface_hash[:12]}); rerun `wavecouple gen` and restart the stale side"))
            return True
        cached = method in self.cached_methods
        if cached:
            hit = self._cached(ident, rid)
            if hit is not None:
                self._reply(ident, hit)
                return True
        self.busy = method
        try:
            result = self.handler(method, header["args"])
            out = wire.reply_ok(rid, result)
        except KeyboardInterrupt:
            raise
        except Exception as e:
            tname = type(e).__name__
            out = wire.reply_error(rid, tname, str(e), traceback.format_exc())
        finally:
            self.busy = None
        try:
            wire.check_frames(out, self.limits)   # the client would drop it, then wait
        except WireError as e:
            out = wire.reply_error(rid, "WireError", f"the result of {method} cannot be "
                                   f"sent: {e}")
        if cached:
            self._keep(ident, rid, out)
        self._reply(ident, out)
        return not self.stop_after_reply

    def serve_forever(self) -> str:
        """Serve until a stop request; returns the reason."""
        self._in_main = threading.current_thread() is threading.main_thread()
        self._hb.start()
        sock = self._sock
        sock.rcvtimeo = int(self.hb_period * 1000)          # stop requests seen between
        lim = self.limits
        try:
            while not self.stop_requested.is_set():
                try:
                    frames = transport.recv_frames(sock, 2, max_frames=lim.max_frames,
                                                   max_bytes=lim.max_total_bytes, envelope=1)
                except MessageTooLarge as e:
                    if len(e.head) == 2:          # routing id + header: tell the sender
                        self._reply(e.head[0], wire.reply_error(
                            wire.peek_id(e.head[1]), "BadRequest", str(e)))
                    continue
                if frames is None or len(frames) < 2:
                    continue
                if not self.handle(frames[0], frames[1:]):
                    self.exit_reason = self.exit_reason or "finalized"
                    break
        except KeyboardInterrupt:
            self.exit_reason = self.exit_reason or "interrupted"
        finally:
            self.stop_requested.set()
            self._hb.join(timeout=2)
            self._sock.close(0)
            self._hb_sock.close(0)
            transport.cleanup_endpoint(self.endpoint)
            transport.cleanup_endpoint(self.hb_endpoint)
        return self.exit_reason
