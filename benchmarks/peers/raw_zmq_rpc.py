#!/usr/bin/env python
"""Peer baseline: raw pyzmq request-reply RPC between two processes.

Request = multipart [msgpack header, raw numpy float64 buffer]; the server
unpacks the header, packs a reply header and echoes the buffer (zero-copy
for frames >= 64 KiB).  Patterns REQ/REP and DEALER/ROUTER, transports
tcp://127.0.0.1 and ipc://.  Client = this process, server = spawned child.

Prints one JSON line.  RTT = wall time of send+recv as seen by the client;
GB/s = 2 * payload_bytes / RTT (payload travels both ways).
Bounded: each repeat is capped by an iteration count and a time budget.
"""
import json
import multiprocessing as mp
import os
import platform
import statistics
import sys
import tempfile
import time

import msgpack
import numpy as np
import zmq
from bg_spin import start_bg_spin

SIZES = [8, 8 * 1024, 1024 * 1024, 10 * 1024 * 1024]          # bytes
ITERS = {8: 2000, 8192: 2000, 1048576: 200, 10485760: 30}     # per repeat
REPEATS = int(os.environ.get("PEERS_REPEATS", "7"))
REPEAT_TIME_CAP = 3.0            # seconds per repeat, hard cap
ZC_THRESHOLD = 65536             # use copy=False at/above this frame size


def server(pattern, endpoint, q):
    ctx = zmq.Context()
    s = ctx.socket(zmq.REP if pattern == "REQ/REP" else zmq.ROUTER)
    s.setsockopt(zmq.LINGER, 0)
    if endpoint.startswith("tcp://"):
        port = s.bind_to_random_port("tcp://127.0.0.1")
        endpoint = f"tcp://127.0.0.1:{port}"
    else:
        s.bind(endpoint)
    q.put(endpoint)
    router = pattern != "REQ/REP"
    while True:
        frames = s.recv_multipart(copy=False)
        ident = [frames[0]] if router else []
        body = frames[1:] if router else frames
        hdr = msgpack.unpackb(body[0].bytes)
        if hdr.get("op") == "stop":
            s.send_multipart(ident + [msgpack.packb({"ok": True})])
            break
        rep = msgpack.packb({"seq": hdr["seq"], "ok": True,
                             "dtype": hdr["dtype"], "shape": hdr["shape"]})
        s.send_multipart(ident + [rep, body[1]], copy=False)
    s.close()
    ctx.term()


def bench_one(sock, nbytes):
    n = max(1, nbytes // 8)
    arr = np.arange(n, dtype=np.float64)
    zc = arr.nbytes >= ZC_THRESHOLD
    meds = []
    iters_done = []
    for rep in range(REPEATS + 1):               # repeat 0 = warm-up
        rtts = []
        t_end = time.perf_counter() + REPEAT_TIME_CAP
        for i in range(ITERS[nbytes]):
            t0 = time.perf_counter()
            hdr = msgpack.packb({"op": "echo", "seq": i, "dtype": "<f8",
                                 "shape": [n]})
            sock.send_multipart([hdr, arr], copy=not zc)
            fr = sock.recv_multipart(copy=not zc)
            rh = msgpack.unpackb(fr[0] if not zc else fr[0].bytes)
            out = np.frombuffer(fr[1] if not zc else fr[1].buffer,
                                dtype=rh["dtype"]).reshape(rh["shape"])
            t1 = time.perf_counter()
            rtts.append(t1 - t0)
            if t1 > t_end:
                break
        if rep == 0:
            assert out.shape == arr.shape and out[-1] == arr[-1]
            continue
        meds.append(statistics.median(rtts))
        iters_done.append(len(rtts))
    med = statistics.median(meds)
    return {"bytes": arr.nbytes, "zero_copy": zc, "repeats": REPEATS,
            "iters_per_repeat": min(iters_done),
            "rtt_us_median": round(med * 1e6, 1),
            "rtt_us_min_rep": round(min(meds) * 1e6, 1),
            "rtt_us_max_rep": round(max(meds) * 1e6, 1),
            "gbps": float(f"{2 * arr.nbytes / med / 1e9:.4g}")}


def run(pattern, transport, tmpdir):
    ep = "tcp://" if transport == "tcp" else f"ipc://{tmpdir}/rpc_{pattern[0]}.ipc"
    q = mp.get_context("spawn").Queue()
    p = mp.get_context("spawn").Process(target=server, args=(pattern, ep, q))
    p.start()
    ep = q.get(timeout=30)
    ctx = zmq.Context()
    s = ctx.socket(zmq.REQ if pattern == "REQ/REP" else zmq.DEALER)
    s.setsockopt(zmq.LINGER, 0)
    s.setsockopt(zmq.RCVTIMEO, 20000)
    s.connect(ep)
    res = []
    try:
        for nb in SIZES:
            r = bench_one(s, nb)
            r.update(pattern=pattern, transport=transport)
            res.append(r)
            print(f"# {pattern} {transport} {nb} B: {r['rtt_us_median']} us "
                  f"{r['gbps']} GB/s", file=sys.stderr)
        s.send_multipart([msgpack.packb({"op": "stop"})])
        s.recv_multipart()
    finally:
        s.close()
        ctx.term()
        p.join(10)
        if p.is_alive():
            p.terminate()
    return res


def main():
    results = []
    spin = start_bg_spin()
    try:
        with tempfile.TemporaryDirectory(prefix="peers_zmq_") as td:
            for pattern in ("REQ/REP", "DEALER/ROUTER"):
                for transport in ("tcp", "ipc"):
                    results += run(pattern, transport, td)
    finally:
        if spin:
            spin.terminate()
            spin.wait()
    print(json.dumps({"bench": "raw_zmq_rpc", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
                      "python": platform.python_version(), "pyzmq": zmq.__version__,
                      "libzmq": zmq.zmq_version(), "msgpack": ".".join(map(str, msgpack.version)),
                      "numpy": np.__version__, "cpus": os.cpu_count(), "bg_spin": spin is not None,
                      "rtt_def": "client send+recv incl. msgpack pack/unpack + np.frombuffer",
                      "gbps_def": "2*bytes/rtt", "results": results}))


if __name__ == "__main__":
    main()
