#!/usr/bin/env python
"""Peer baseline: MUSCLE3 macro/micro ping-pong round-trip time.

macro: O_I 'out' -> micro F_INIT 'init'; micro O_F 'final' -> macro S 'back'.
The micro runs the canonical `while reuse_instance()` loop, so every RTT
includes one micro reuse cycle (as in a real macro-micro coupling).
Payload = float64 numpy array sent as libmuscle.Grid, or as raw bytes.
Runs via the Python manager API (libmuscle.runner.run_simulation): manager,
macro and micro are three separate OS processes talking TCP.

MUSCLE3 advertises only non-loopback interface addresses; to keep all traffic
on 127.0.0.1 we monkeypatch TcpTransportServer._get_if_addresses (inherited
by the forked manager/instance processes).  Prints one JSON line.
"""
import json
import os
import platform
import statistics
import sys
import tempfile
import time

from libmuscle.mcp import tcp_transport_server as _tts

# keep MUSCLE3 on loopback (it advertises only non-loopback addresses otherwise): patched
# before the rest of libmuscle is imported, and inherited by the forked processes
_tts.TcpTransportServer._get_if_addresses = lambda self: ["127.0.0.1"]

import libmuscle  # noqa: E402
import numpy as np  # noqa: E402
import ymmsl  # noqa: E402
from bg_spin import start_bg_spin  # noqa: E402
from libmuscle import Grid, Instance, Message  # noqa: E402
from libmuscle.runner import run_simulation  # noqa: E402
from ymmsl import Operator  # noqa: E402

SIZES = [8, 8 * 1024, 1024 * 1024, 10 * 1024 * 1024]
ITERS = {8: 300, 8192: 300, 1048576: 100, 10485760: 15}
REPEATS = int(os.environ.get("PEERS_REPEATS", "5"))
REPEAT_TIME_CAP = 3.0


def macro():
    inst = Instance({Operator.O_I: ["out"], Operator.S: ["back"]})
    while inst.reuse_instance():
        outfile = inst.get_setting("outfile", "str")
        modes = inst.get_setting("modes", "str").split(",")
        res = []
        t_sim = 0.0
        for mode in modes:
            for nb in SIZES:
                arr = np.arange(nb // 8, dtype=np.float64)
                meds, iters_done = [], []
                for rep in range(REPEATS + 1):          # rep 0 = warm-up
                    rtts = []
                    t_end = time.perf_counter() + REPEAT_TIME_CAP
                    for _ in range(ITERS[nb]):
                        t0 = time.perf_counter()
                        data = Grid(arr) if mode == "grid" else arr.tobytes()
                        inst.send("out", Message(t_sim, None, data))
                        msg = inst.receive("back")
                        out = (msg.data.array if mode == "grid"
                               else np.frombuffer(msg.data, dtype=np.float64))
                        t1 = time.perf_counter()
                        t_sim += 1.0
                        rtts.append(t1 - t0)
                        if t1 > t_end:
                            break
                    if rep == 0:
                        assert out.shape == arr.shape and out[-1] == arr[-1]
                        continue
                    meds.append(statistics.median(rtts))
                    iters_done.append(len(rtts))
                med = statistics.median(meds)
                res.append({"mode": mode, "bytes": nb, "repeats": REPEATS,
                            "iters_per_repeat": min(iters_done),
                            "rtt_us_median": round(med * 1e6, 1),
                            "rtt_us_min_rep": round(min(meds) * 1e6, 1),
                            "rtt_us_max_rep": round(max(meds) * 1e6, 1),
                            "gbps": float(f"{2 * nb / med / 1e9:.4g}")})
                print(f"# {mode} {nb} B: {res[-1]['rtt_us_median']} us",
                      file=sys.stderr, flush=True)
        with open(outfile, "w") as f:
            json.dump(res, f)


def micro():
    inst = Instance({Operator.F_INIT: ["init"], Operator.O_F: ["final"]})
    while inst.reuse_instance():
        msg = inst.receive("init")
        data = msg.data
        if isinstance(data, Grid):                  # touch the array as a model would
            data = Grid(data.array)
        inst.send("final", Message(msg.timestamp, None, data))


YMMSL = """
ymmsl_version: v0.1
model:
  name: pingpong
  components:
    macro:
      implementation: macro
      ports:
        o_i: out
        s: back
    micro:
      implementation: micro
      ports:
        f_init: init
        o_f: final
  conduits:
    macro.out: micro.init
    micro.final: macro.back
settings:
  outfile: {outfile}
  modes: {modes}
  muscle_profile_level: {prof}
"""


def main():
    results = []
    modes = os.environ.get("PEERS_M3_MODES", "grid,bytes")
    base = os.environ.get("PEERS_SCRATCH")
    spin = start_bg_spin()
    for prof in ("all", "none"):
        with tempfile.TemporaryDirectory(prefix="m3run_", dir=base) as td:
            cwd = os.getcwd()
            os.chdir(td)
            try:
                outfile = os.path.join(td, "macro_results.json")
                cfg = ymmsl.load(YMMSL.format(outfile=outfile, modes=modes, prof=prof))
                t0 = time.perf_counter()
                run_simulation(cfg, {"macro": macro, "micro": micro})
                wall = time.perf_counter() - t0
                with open(outfile) as f:
                    for r in json.load(f):
                        r["muscle_profile_level"] = prof
                        results.append(r)
                print(f"# profile_level={prof} total wall {wall:.1f} s", file=sys.stderr)
            finally:
                os.chdir(cwd)
    if spin:
        spin.terminate()
        spin.wait()
    print(json.dumps({"bench": "muscle3_pingpong", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
                      "python": platform.python_version(), "muscle3": libmuscle.__version__,
                      "ymmsl": ymmsl.__version__, "numpy": np.__version__, "cpus": os.cpu_count(),
                      "bg_spin": spin is not None,
                      "runner": "libmuscle.runner.run_simulation (3 processes, TCP 127.0.0.1)",
                      "rtt_def": "macro send(O_I)+receive(S), micro reuse loop F_INIT->O_F echo",
                      "gbps_def": "2*bytes/rtt", "results": results}))


if __name__ == "__main__":
    main()
