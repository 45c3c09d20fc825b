"""Wire and time limits: each attack replayed against a running service.

Oversize frames and messages (service RSS measured with psutil), oversize heartbeats,
20 000 made-up client ids, advance to 1e300 / 2**64-1 / nan / inf, restore of a state of the
wrong shape. The bounds asserted here are the ones docs/protocol.md "Limits" documents.
"""

from __future__ import annotations

import copy
import json
import signal
import subprocess
import sys
import threading
import time
import tomllib
import uuid
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import psutil
import pytest
import zmq

from broker import rpc, transport, wire
from broker.errors import BadRequest, WireError
from broker.launcher import Launcher, ServiceProcess
from tests.broker.conftest import TARGET
from tests.broker.iface.echo import EchoClient

ECHO_HASH = EchoClient.INTERFACE.hash
MiB = 2**20
# docs/protocol.md: an oversize frame or heartbeat costs the service nothing it keeps
OVERSIZE_RSS_BOUND = 64 * MiB
# ... and 20 000 client ids leave it within this of where it was (measured +17 MB, the
# same at 40 000 ids: the tables stay at their caps)
CLIENT_IDS_RSS_BOUND = 32 * MiB


@contextmanager
def peak_rss(pid: int) -> Iterator[dict]:
    """Sample the RSS of ``pid`` every 5 ms; yields {"base", "peak"} (bytes)."""
    p = psutil.Process(pid)
    out = {"base": p.memory_info().rss}
    out["peak"] = out["base"]
    stop = threading.Event()

    def sample() -> None:
        while not stop.is_set():
            try:
                out["peak"] = max(out["peak"], p.memory_info().rss)
            except psutil.Error:
                return
            time.sleep(0.005)

    t = threading.Thread(target=sample, daemon=True)
    t.start()
    try:
        yield out
    finally:
        stop.set()
        t.join()
        out["after"] = p.memory_info().rss


@pytest.fixture(params=["ipc", "tcp"])
def served(request):
    """A spawned Echo service (ipc, or tcp with the launcher's per-run keys), its process
    and the client keys that reach it."""
    with Launcher() as launcher:
        client = launcher.start(EchoClient, TARGET, name="echo", transport_name=request.param)
        client.setup({})
        proc = launcher.started[-1].process
        curve = launcher._run_keys.service("echo")[1] if request.param == "tcp" else None
        time.sleep(0.3)                                  # settled before the baseline
        yield client, proc, curve


def _alive(client: EchoClient, proc: ServiceProcess) -> None:
    assert proc.poll() is None
    before = client.counter()
    assert client.advance(2) == before + 2                # still serving, state intact
    assert client.rpc.server_status.get("hb") == 1 and \
        time.monotonic() - client.rpc.last_seen < 2.0     # and heartbeating


# The intruder runs in a process of its own, as it would: libzmq asserts (session_base.cpp,
# zeromq/libzmq#3442) in a process that closes a socket whose multipart message the peer
# cut off, so the sender exits with os._exit instead of closing.
INTRUDER = r'''
import json, os, sys, time
import numpy as np, zmq
a = json.loads(sys.argv[1])
ctx = zmq.Context()
def dealer(endpoint, ident):
    s = ctx.socket(zmq.DEALER)
    s.setsockopt(zmq.LINGER, 0)
    s.setsockopt(zmq.ROUTING_ID, ident)
    if a["curve"]:
        s.curve_publickey, s.curve_secretkey, s.curve_serverkey = (k.encode() for k in a["curve"])
    s.connect(endpoint)
    return s
parts = [bytes.fromhex(a["header"])] + [np.zeros(a["frame"], np.uint8)] * a["frames"]
dealer(a["endpoint"], b"intruder").send_multipart(parts, copy=False)
huge = np.zeros(a["hb_frame"], np.uint8)
dealer(a["hb_endpoint"], b"intruderhb").send_multipart([huge] * a["hb_frames"], copy=False)
time.sleep(a["seconds"])
print("sent", flush=True)
os._exit(0)
'''


def _intrude(proc: ServiceProcess, curve, *, frame: int, frames: int, hb_frame: int,
             hb_frames: int, seconds: float = 2.0) -> None:
    head = wire.request(1, "Echo", ECHO_HASH, "advance", {"n": 1})[0]
    args = {"endpoint": proc.endpoint, "hb_endpoint": proc.hb_endpoint, "header": head.hex(),
            "frame": frame, "frames": frames, "hb_frame": hb_frame, "hb_frames": hb_frames,
            "seconds": seconds,
            "curve": None if curve is None else [k.decode() for k in
                                                 (curve.public, curve.secret,
                                                  curve.server_public)]}
    r = subprocess.run([sys.executable, "-c", INTRUDER, json.dumps(args)], capture_output=True,
                       text=True, timeout=120)
    # either it sent everything and slept, or libzmq aborted it (zeromq/libzmq#3442) when
    # the service cut off its oversize message, which is the refusal under test
    cut_off = r.returncode == -signal.SIGABRT and "session_base.cpp" in r.stderr
    assert (r.returncode == 0 and "sent" in r.stdout) or cut_off, r.stderr[-500:]


def test_oversize_frames_are_refused_before_they_are_held(served) -> None:
    """3 x 800 MiB frames and 2 x 1 GiB heartbeat frames: ZMQ_MAXMSGSIZE drops each at its
    size prefix, so the service never holds them."""
    client, proc, curve = served
    assert 800 * MiB > wire.DEFAULT_LIMITS.max_frame_bytes
    with peak_rss(proc.pid) as rss:
        _intrude(proc, curve, frame=800 * MiB, frames=3, hb_frame=2**30, hb_frames=2)
    assert rss["peak"] - rss["base"] < OVERSIZE_RSS_BOUND, rss
    _alive(client, proc)
    assert client.counter() == 2                      # the oversize advance never ran


def test_multipart_budget_answers_and_releases(tmp_path) -> None:
    """Frames each below the per-frame limit, 1.25 GB in all: libzmq holds the message
    whole (peak ~ its size, docs/protocol.md), the service drops it unread with a
    BadRequest naming the limit, gives the memory back and keeps serving."""
    with Launcher() as launcher:
        client = launcher.start(EchoClient, TARGET, name="echo", transport_name="ipc")
        client.setup({})
        proc = launcher.started[-1].process
        part = np.zeros(250 * MiB, np.uint8)
        total = 5 * part.nbytes
        assert part.nbytes < wire.DEFAULT_LIMITS.max_frame_bytes < \
            wire.DEFAULT_LIMITS.max_total_bytes < total
        with peak_rss(proc.pid) as rss:
            s = transport.connect_dealer(proc.endpoint, identity=b"intruder")
            s.send_multipart([*wire.request(77, "Echo", ECHO_HASH, "advance", {"n": 1}),
                              *[part] * 5], copy=False)
            assert s.poll(60_000), "no answer to the oversize message"
            reply = wire.decode(s.recv_multipart())
            s.close(0)
            time.sleep(0.3)
        assert reply["id"] == 77 and reply["ok"] is False
        assert reply["error"]["type"] == "BadRequest"
        assert "dropped unread" in reply["error"]["message"]
        assert rss["peak"] - rss["base"] < total + OVERSIZE_RSS_BOUND, rss
        assert rss["after"] - rss["base"] < OVERSIZE_RSS_BOUND, rss      # given back
        _alive(client, proc)
        assert client.counter() == 2


def _handle(method: str, args: dict):
    return np.zeros(args["n"], np.uint8) if method == "big" else args.get("n")


def _server(limits: wire.Limits, **kw) -> rpc.RpcServer:
    server = rpc.RpcServer(transport.default_endpoint("inproc"), _handle,
                           iface="Echo", iface_hash=ECHO_HASH, limits=limits,
                           cached_methods=frozenset({"advance"}), **kw)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server


def test_frame_count_and_total_budget_in_process() -> None:
    lim = wire.Limits(max_header_bytes=4096, max_frames=4, max_frame_bytes=MiB,
                      max_total_bytes=2 * MiB)
    server = _server(lim)
    s = transport.connect_dealer(server.endpoint, identity=b"c")
    try:
        head = wire.request(5, "Echo", ECHO_HASH, "advance", {"n": 1})
        for frames in ([*head, *[b"x" * (MiB - 1)] * 3],          # 3 MiB > 2 MiB
                       [*head, *[b"x"] * 10]):                     # 11 frames > 4
            s.send_multipart(frames)
            assert s.poll(5000)
            r = wire.decode(s.recv_multipart())
            assert (r["id"], r["ok"], r["error"]["type"]) == (5, False, "BadRequest")
            assert "dropped unread" in r["error"]["message"]
        s.send_multipart(wire.request(6, "Echo", ECHO_HASH, "advance", {"n": 3}))
        assert s.poll(5000) and wire.decode(s.recv_multipart())["result"] == 3
        # a result its client would drop is an error reply, not silence
        s.send_multipart(wire.request(7, "Echo", ECHO_HASH, "big", {"n": 2 * MiB}))
        assert s.poll(5000)
        r = wire.decode(s.recv_multipart())
        assert (r["id"], r["ok"]) == (7, False) and "cannot be sent" in r["error"]["message"]
        # a sender refuses what its receiver would drop, instead of waiting for an answer
        with pytest.raises(WireError, match="per-frame limit"):
            wire.check_frames([b"h", b"x" * (MiB + 1)], lim)
    finally:
        s.close(0)
        server.stop_requested.set()


def test_a_request_over_the_limit_is_refused_before_it_is_sent(spawned) -> None:
    client, _ = spawned
    big = np.zeros(wire.DEFAULT_LIMITS.max_frame_bytes // 8 + 1)     # 256 MiB + 8 bytes
    with pytest.raises(WireError, match="per-frame limit"):
        client.echo_array(big)                    # refused before it is sent
    assert client.counter() == 0


def test_reply_cache_and_heartbeat_table_are_bounded_in_process() -> None:
    server = _server(wire.DEFAULT_LIMITS, client_loss_after=3.0)
    hb = wire.encode({"v": 1, "hb": 1})
    socks = []
    try:
        for i in range(3 * rpc.REPLY_CACHE_CLIENTS):
            ident = f"client-{i}".encode()
            s = transport.connect_dealer(server.endpoint, identity=ident)
            h = transport.connect_dealer(server.hb_endpoint, identity=ident + b"hb")
            for rid in range(1, rpc.REPLY_CACHE_PER_CLIENT + 5):
                s.send_multipart(wire.request(rid, "Echo", ECHO_HASH, "advance", {"n": rid}))
            h.send_multipart(hb)
            socks += [s, h]
            for _ in range(rpc.REPLY_CACHE_PER_CLIENT + 4):
                assert s.poll(5000)
                s.recv_multipart()
            assert h.poll(5000)
            h.recv_multipart()
        st = server.stats()
        assert st["reply_cache_clients"] == rpc.REPLY_CACHE_CLIENTS
        assert st["reply_cache_replies"] == rpc.REPLY_CACHE_CLIENTS * rpc.REPLY_CACHE_PER_CLIENT
        assert 0 < st["heartbeat_clients"] <= 3 * rpc.REPLY_CACHE_CLIENTS
        # a retry of a recent request still gets its cached reply (LRU, not a re-run)
        last = socks[-2]
        last.send_multipart(wire.request(rpc.REPLY_CACHE_PER_CLIENT + 4, "Echo", ECHO_HASH,
                                         "advance", {"n": -1}))
        assert last.poll(5000)
        assert wire.decode(last.recv_multipart())["result"] == rpc.REPLY_CACHE_PER_CLIENT + 4
        time.sleep(3.8)                           # silent > client_loss_after: pruned
        st = server.stats()
        assert st["heartbeat_clients"] == 0 and st["reply_cache_clients"] == 0, st
    finally:
        for s in socks:
            s.close(0)
        server.stop_requested.set()


def test_twenty_thousand_client_ids_keep_memory_bounded() -> None:
    """20 000 made-up client ids, each a request of a cached method and a heartbeat: the
    tables stay at their caps and the service's RSS within a bound."""
    with Launcher() as launcher:
        client = launcher.start(EchoClient, TARGET, name="echo", transport_name="ipc")
        client.setup({})
        proc = launcher.started[-1].process
        ctx = zmq.Context()                       # its own: 1023 sockets per context
        hb = wire.encode({"v": 1, "hb": 1})

        def batch(n: int) -> None:
            socks = []
            for _ in range(n):
                ident = uuid.uuid4().bytes
                s = transport.connect_dealer(proc.endpoint, identity=ident, ctx=ctx)
                h = transport.connect_dealer(proc.hb_endpoint, identity=ident + b"hb", ctx=ctx)
                s.send_multipart(wire.request(1, "Echo", ECHO_HASH, "advance", {"n": 0}))
                h.send_multipart(hb)
                socks += [s, h]
            for s in socks:
                assert s.poll(20_000), "no answer"
                s.recv_multipart()
                s.close(0)

        try:
            batch(200)                            # allocator warm-up before the baseline
            time.sleep(0.3)
            base = psutil.Process(proc.pid).memory_info().rss
            for _ in range(20_000 // 200):
                batch(200)
            time.sleep(0.3)
            grown = psutil.Process(proc.pid).memory_info().rss - base
        finally:
            ctx.destroy(linger=0)
        st = client.describe()["rpc"]
        assert st["reply_cache_clients"] <= rpc.REPLY_CACHE_CLIENTS
        assert st["reply_cache_replies"] <= rpc.REPLY_CACHE_CLIENTS * rpc.REPLY_CACHE_PER_CLIENT
        assert st["reply_cache_bytes"] <= rpc.REPLY_CACHE_BYTES
        assert st["heartbeat_clients"] <= rpc.HEARTBEAT_CLIENTS
        assert grown < CLIENT_IDS_RSS_BOUND, grown / MiB
        _alive(client, proc)


def test_garbage_on_the_heartbeat_socket_is_not_a_client(spawned) -> None:
    client, proc = spawned
    h = transport.connect_dealer(proc.hb_endpoint, identity=b"garbagehb")
    h.send_multipart([b"\xc1not msgpack"])
    h.send_multipart([wire.encode({"v": 1, "hb": 1})[0], b"second frame"])
    assert not h.poll(700)                        # no answer, no table entry
    h.close(0)
    assert client.describe()["rpc"]["heartbeat_clients"] == 1      # just the real client


# --- time limits and argument checks of the two services ------------------------------

WAVE_SCENE = Path(__file__).parents[2] / "validation" / "boussinesq" / "scenes" / \
    "flat_bottom_bsq.toml"


@pytest.fixture(scope="module")
def wave():
    from interfaces.wave_model import WaveModelClient

    with Launcher() as launcher:
        c = launcher.start(WaveModelClient, "components.boussinesq:BoussinesqService",
                           name="wave", transport_name="ipc")
        info = c.setup(tomllib.loads(WAVE_SCENE.read_text()))
        c.advance(10 * info.dt)
        yield c, info


@pytest.mark.parametrize("t_end", [1e300, float(2**64 - 1), float("nan"), float("inf"),
                                   float("-inf")])
def test_wave_advance_refuses_unbounded_and_non_finite_times(wave, t_end) -> None:
    c, info = wave
    before = c.fields()
    t0 = time.monotonic()
    with pytest.raises(ValueError, match="not a finite time|MAX_ADVANCE_STEPS"):
        c.advance(t_end)
    assert time.monotonic() - t0 < 5.0            # refused, not stepped
    after = c.fields()
    assert after.t == before.t and np.array_equal(after.eta, before.eta)
    from components.boussinesq.service import BoussinesqService

    limit = before.t + BoussinesqService.MAX_ADVANCE_STEPS * info.dt
    with pytest.raises(ValueError, match="MAX_ADVANCE_STEPS = 100000"):
        c.advance(limit + 2 * info.dt)
    assert c.advance(before.t + info.dt).steps == 1    # within the limit: fine


def test_wave_restore_refuses_a_wrong_shape_and_changes_nothing(wave) -> None:
    """η became 1e6 everywhere from a (1,)-shaped array; now nothing changes."""
    c, info = wave
    good = c.checkpoint()
    before = c.fields()
    bad_states = []
    for key, value in (("h0_X", np.array([1e6])), ("h1_u", np.full(3, 1e6)),
                       ("h0_X", np.full((2, info.x.size), 1e6, np.float32))):
        bad = copy.deepcopy(good)
        a = np.ascontiguousarray(value)
        bad["state"]["integrator"]["arrays"][key] = {"$array": a.tobytes(), "dtype": a.dtype.str,
                                                     "shape": list(a.shape)}
        bad_states.append(bad)
    bad = copy.deepcopy(good)
    a = np.full(7, 1e6)
    bad["state"]["monitor"]["eta_max"] = {"$array": a.tobytes(), "dtype": a.dtype.str,
                                          "shape": [7]}
    bad_states.append(bad)
    bad = copy.deepcopy(good)
    del bad["state"]["monitor"]
    bad_states.append(bad)
    bad = copy.deepcopy(good)
    bad["state"]["integrator"]["steps"] = -3
    bad_states.append(bad)
    bad_states.append({"model": "nwogu"})
    for bad in bad_states:
        with pytest.raises(ValueError, match="restore: .*(nothing was changed|not a wave)"):
            c.restore(bad)
        after = c.fields()
        assert after.t == before.t and np.array_equal(after.eta, before.eta) \
            and np.array_equal(after.u, before.u)
    c.restore(good)                                # the real one still restores
    assert np.array_equal(c.fields().eta, before.eta)


SPH_SCENE = {"scene": {"g": 9.81}, "bathymetry": {"points": [[-1.0, 0.0], [2.0, 0.0]]},
             "sph": {"x0": 0.0, "x1": 1.0, "dr": 0.05, "c0": 10 * (9.81 * 0.5) ** 0.5,
                     "z1": 0.8, "left": "wall", "right": "wall", "walls": "dummy",
                     "viscosity": "artificial", "alpha": 0.02, "h_over_dr": 1.5,
                     "fluid": [{"box": [0.0, 0.0, 1.0, 0.5]}]}}


@pytest.fixture(scope="module")
def sph():
    from components.sph.service import SPHService

    svc = SPHService()
    svc.setup(copy.deepcopy(SPH_SCENE))
    svc.advance(0.01)
    return svc


def _sph_state(svc) -> tuple:
    s = svc.solver
    return s.t, s.step_count, s.store["x"].copy(), s.store["u"].copy()


@pytest.mark.parametrize("t_end", [float("nan"), float("inf"), 1e300, float(2**64 - 1)])
def test_sph_advance_refuses_unbounded_and_non_finite_times(sph, t_end) -> None:
    """advance(nan) returned ok with 0 steps, advance(inf) moved the state, then raised."""
    before = _sph_state(sph)
    with pytest.raises(ValueError, match="not a finite time|MAX_ADVANCE_STEPS"):
        sph.advance(t_end)
    after = _sph_state(sph)
    assert after[:2] == before[:2] and all(np.array_equal(a, b) for a, b in
                                           zip(after[2:], before[2:], strict=True))
    dt = sph.solver.integ.dt_rest
    with pytest.raises(ValueError, match="MAX_ADVANCE_STEPS = 100000"):
        sph.advance(sph.solver.t + (sph.MAX_ADVANCE_STEPS + 2) * dt)


def test_sph_restore_refuses_a_wrong_shape_and_changes_nothing(sph) -> None:
    good = sph.checkpoint()
    before = _sph_state(sph)
    n = good["store"]["n"]
    variants = {
        "x of one element": ("x", np.array([1e6])),
        "u float32": ("u", good["store"]["u"].astype(np.float32)),
        "x with a nan": ("x", np.where(np.arange(n) == 3, np.nan, good["store"]["x"])),
        "kind 7": ("kind", np.full(n, 7, good["store"]["kind"].dtype)),
        "n too large": ("n", n + 5),
        "t nan": (None, ("t", float("nan"))),
        "stats missing": (None, ("stats", None)),
    }
    for what, (key, value) in variants.items():
        bad = copy.deepcopy(good)
        if key is None:
            k, v = value
            bad[k] = v
        else:
            bad["store"][key] = value
        with pytest.raises(ValueError, match="nothing was changed"):
            sph.restore(bad)
        after = _sph_state(sph)
        assert after[:2] == before[:2], what
        assert all(np.array_equal(a, b) for a, b in zip(after[2:], before[2:], strict=True)), \
            what
    sph.restore(good)
    assert _sph_state(sph)[1] == before[1]


def test_sph_restore_of_a_store_past_the_budget_is_refused_by_its_size(sph) -> None:
    """A checkpoint claiming more particles than the setup's limits allow is refused with the
    setup's budget message, before the store would grow to hold it."""
    bad = copy.deepcopy(sph.checkpoint())
    bad["store"]["n"] = 2 * 10 ** 8
    before = _sph_state(sph)
    with pytest.raises(ValueError, match=r"store.n = 200000000.*particles"):
        sph.restore(bad)
    assert _sph_state(sph)[:2] == before[:2]


def test_bad_request_reply_names_the_limit(spawned) -> None:
    client, _ = spawned
    rpc_ = client.rpc
    rid = rpc_.new_id()
    rpc_.send_raw([*wire.request(rid, "Echo", ECHO_HASH, "advance", {"n": 1}),
                   *[b"x"] * (wire.DEFAULT_LIMITS.max_frames + 1)])
    with pytest.raises(BadRequest, match="4096 frames"):
        rpc_.wait(rid, "raw", timeout=10)
    assert client.counter() == 0


def test_protocol_md_states_the_limits_of_the_code() -> None:
    from components.boussinesq.service import BoussinesqService
    from components.sph.service import SPHService

    text = (Path(__file__).parents[2] / "docs" / "protocol.md").read_text()
    lim, hb = wire.DEFAULT_LIMITS, wire.HEARTBEAT_LIMITS
    for name, value in (("REPLY_CACHE_PER_CLIENT", rpc.REPLY_CACHE_PER_CLIENT),
                        ("REPLY_CACHE_CLIENTS", rpc.REPLY_CACHE_CLIENTS),
                        ("REPLY_CACHE_BYTES", f"{rpc.REPLY_CACHE_BYTES // MiB} MiB"),
                        ("HEARTBEAT_CLIENTS", rpc.HEARTBEAT_CLIENTS),
                        ("MAX_ADVANCE_STEPS", f"{BoussinesqService.MAX_ADVANCE_STEPS:,}"
                         .replace(",", " "))):
        assert f"`{name}` = {value}" in text, name
    assert BoussinesqService.MAX_ADVANCE_STEPS == SPHService.MAX_ADVANCE_STEPS
    assert f"header ≤ {lim.max_header_bytes // MiB} MiB, ≤ {lim.max_frames} frames, each " \
           f"frame ≤ {lim.max_frame_bytes // MiB} MiB" in text.replace("\n", " ")
    assert f"≤ {lim.max_total_bytes // 2**30} GiB in all" in text
    assert hb.max_frames == 1 and f"one frame of ≤ {hb.max_frame_bytes // 1024} KiB" in text
    assert f"+{OVERSIZE_RSS_BOUND // MiB} MiB" in text and \
        f"+{CLIENT_IDS_RSS_BOUND // MiB} MiB" in text
