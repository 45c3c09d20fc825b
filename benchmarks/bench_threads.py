#!/usr/bin/env python
"""SPH 2-thread efficiency by threading layer and OpenMP wait policy, idle and loaded.

Case: bench_sph's dam break (PySPH dam_break_2d geometry, h/dr 1.3) at dr 0.02 (~6.8 k
particles) and 0.01 (~23.6 k). Every measurement is a fresh process (bench_sph's child:
warm-up steps, then ``steps`` timed steps, wall clock). For each policy:

    efficiency = T(1 thread) / (2 T(2 threads))     (best of the repeats, each its own)

Policies: ``tbb`` (numba's TBB layer, the package default where it loads), and on OpenMP
(libgomp reads these once, before the first parallel region): ``passive`` (threads sleep
at once at the end of a region), ``spin:N`` (GOMP_SPINCOUNT=N: spin N iterations, then
sleep), ``libgomp-default`` (300 000 iterations), ``active`` (spin without limit).
``--load K`` starts K busy loops at normal priority (each ends by itself after
``--load-s`` seconds) to measure the same on a box with other work.

``--paired K`` measures the efficiency K times from adjacent pairs of processes (1 thread,
then 2 threads, then the next pair): on a host whose speed drifts between minutes (this
box: the same code 0.63-0.93 between invocations), a pair sees the same host, so the
spread of the K paired values is the measurement's own, and their median the estimate.

    .venv/bin/python benchmarks/bench_threads.py                 # idle box
    .venv/bin/python benchmarks/bench_threads.py --load 1 \
        --out benchmarks/results/bench_threads_load1.json

``--interleaved R`` measures in one process instead: R rounds, each ``--block`` steps on 1
thread and ``--block`` steps on 2 (numba.set_num_threads; the order alternates), so the two
times of a round are a fraction of a second apart. Beside the dam break it times two controls
the same way: a compute-bound loop with no memory traffic (its efficiency is what the host
gives two threads at that moment) and a memory-bound one, the STREAM triad a = b + s c
over arrays as large as the step's (its efficiency is what the memory system gives).

Results: benchmarks/results/bench_threads.json (one JSON file per invocation).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_sph import ROOT, run_once  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "bench_threads.json"
BUSY = "import time\nt = time.time() + {s}\nwhile time.time() < t: pass\n"


def start_load(k: int, seconds: float) -> list[subprocess.Popen]:
    """K busy Python loops at normal priority, each ending by itself after ``seconds``."""
    return [subprocess.Popen([sys.executable, "-c", BUSY.format(s=seconds)])
            for _ in range(k)]


def measure(dr: float, steps: int, threads: int, policy: str, repeats: int) -> dict:
    """Seconds per step of ``repeats`` fresh processes: best, median and all."""
    spec = {"dr": dr, "walls": "dummy", "threads": threads, "steps": steps, "omp": policy,
            "warm": 20}
    reps = [run_once(spec) for _ in range(repeats)]
    bad = [r for r in reps if "error" in r]
    if bad:
        raise RuntimeError(f"dr {dr} threads {threads} {policy}: {bad[0]['error']}")
    t = sorted(r["s_per_step"] for r in reps)
    out = {"dr": dr, "particles": reps[0]["particles"], "threads": threads,
           "policy": policy, "threading_layer": reps[0]["threading_layer"], "steps": steps,
           "s_per_step_best": t[0],
           "s_per_step_median": statistics.median(t), "s_per_step_all": t,
           "load_avg": os.getloadavg()}
    print(f"# dr {dr} N {out['particles']} threads {threads} {policy}: best "
          f"{t[0] * 1e3:.3f} ms, median {out['s_per_step_median'] * 1e3:.3f} ms",
          file=sys.stderr, flush=True)
    return out


def paired(dr: float, steps: int, policy: str, k: int) -> dict:
    """``k`` adjacent (1-thread, 2-thread) process pairs: each pair's efficiency T1 / (2 T2),
    their median, quartiles and range, and the efficiency of the best times of all."""
    spec = {"dr": dr, "walls": "dummy", "steps": steps, "omp": policy, "warm": 20}
    t1, t2 = [], []
    for _ in range(k):
        for threads, out in ((1, t1), (2, t2)):
            r = run_once({**spec, "threads": threads})
            if "error" in r:
                raise RuntimeError(f"dr {dr} threads {threads} {policy}: {r['error']}")
            out.append(r["s_per_step"])
            n = r["particles"]
    eff = sorted(a / (2 * b) for a, b in zip(t1, t2, strict=True))
    q = statistics.quantiles(eff, n=4) if k >= 2 else [eff[0]] * 3
    res = {"dr": dr, "particles": n, "policy": policy, "pairs": k, "steps": steps,
           "s_per_step_1": t1, "s_per_step_2": t2,
           "efficiency_median": round(statistics.median(eff), 3),
           "efficiency_quartiles": [round(q[0], 3), round(q[2], 3)],
           "efficiency_range": [round(eff[0], 3), round(eff[-1], 3)],
           "efficiency_of_best_times": round(min(t1) / (2 * min(t2)), 3)}
    print(f"# dr {dr} N {n} {policy}, {k} pairs: efficiency median "
          f"{res['efficiency_median']}, quartiles {res['efficiency_quartiles']}, range "
          f"{res['efficiency_range']}", file=sys.stderr, flush=True)
    return res


def cpu_jiffies() -> tuple[int, int] | None:
    """(total, steal) CPU time of the machine from /proc/stat (Linux), or None."""
    try:
        f = [int(v) for v in Path("/proc/stat").read_text().split("\n")[0].split()[1:]]
    except (OSError, ValueError):
        return None
    return sum(f[:8]), f[7]


def interleaved_child(spec: dict) -> dict:
    """The ``--interleaved`` measurement, in this fresh process (see the module docstring)."""
    os.environ["NUMBA_NUM_THREADS"] = "2"
    # isort: off
    import components.sph  # noqa: F401  (chooses the threading layer: before numba runs)
    import numba
    # isort: on
    import numpy as np
    from bench_sph import dam_break_scene

    from components.sph.params import params_from_scene
    from components.sph.solver import Solver

    @numba.njit(parallel=True, cache=True)
    def control(out, reps):
        for i in numba.prange(out.size):
            x = 1.0 + i * 1e-9
            for _ in range(reps):
                x = np.sqrt(x * 1.0000001 + 1e-9) * 1.0001
            out[i] = x

    @numba.njit(parallel=True, cache=True)
    def triad(a, b, c, q):
        for i in numba.prange(a.size):
            a[i] = b[i] + q * c[i]

    s = Solver(params_from_scene(dam_break_scene(spec["dr"], "dummy")))
    buf = np.zeros(256)
    # three arrays of the store's and the pair arrays' bytes together
    m = (sum(a.nbytes for a in s.store.f.values()) + s.search.nbytes()) // 24
    ta, tb, tc = np.zeros(m), np.ones(m), np.ones(m)
    block = int(spec["block"])
    for threads in (1, 2):
        numba.set_num_threads(threads)
        control(buf, 10)
        triad(ta, tb, tc, 2.0)
        for _ in range(spec.get("warm", 20)):
            s.step(s.dt)
    times = {(w, t): [] for w in ("sph", "control", "triad") for t in (1, 2)}
    j0 = cpu_jiffies()
    for r in range(int(spec["rounds"])):
        for threads in ((1, 2) if r % 2 == 0 else (2, 1)):
            numba.set_num_threads(threads)
            t0 = time.perf_counter()
            for _ in range(block):
                s.step(s.dt)
            times[("sph", threads)].append((time.perf_counter() - t0) / block)
            t0 = time.perf_counter()
            control(buf, 4000)
            times[("control", threads)].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            for _ in range(block):
                triad(ta, tb, tc, 2.0)
            times[("triad", threads)].append((time.perf_counter() - t0) / block)
    out = {"dr": spec["dr"], "particles": int(s.store.n), "rounds": int(spec["rounds"]),
           "block_steps": block, "threading_layer": numba.threading_layer(),
           "triad_bytes": 3 * 8 * m}
    j1 = cpu_jiffies()
    if j0 and j1 and j1[0] > j0[0]:
        # the share of the vCPUs' time the hypervisor gave to other guests meanwhile
        out["steal_share"] = round((j1[1] - j0[1]) / (j1[0] - j0[0]), 3)
    for w in ("sph", "control", "triad"):
        eff = sorted(a / (2 * b) for a, b in zip(times[(w, 1)], times[(w, 2)], strict=True))
        q = statistics.quantiles(eff, n=4)
        out[w] = {"efficiency_median": round(statistics.median(eff), 3),
                  "efficiency_quartiles": [round(q[0], 3), round(q[2], 3)],
                  "s_1_median": statistics.median(times[(w, 1)]),
                  "s_2_median": statistics.median(times[(w, 2)])}
    return out


def interleaved(dr: float, rounds: int, block: int) -> dict:
    """One ``--interleaved`` process for case dr (its JSON)."""
    spec = {"dr": dr, "rounds": rounds, "block": block}
    p = subprocess.run([sys.executable, os.path.abspath(__file__), "--interleaved-child",
                        json.dumps(spec)], capture_output=True, text=True, cwd=ROOT,
                       timeout=3600)
    if p.returncode != 0:
        raise RuntimeError(f"dr {dr} interleaved: {p.stderr[-1500:]}")
    r = json.loads(p.stdout.strip().splitlines()[-1])
    print(f"# dr {dr} N {r['particles']} interleaved, {rounds} rounds: efficiency median "
          f"{r['sph']['efficiency_median']}, quartiles {r['sph']['efficiency_quartiles']}; "
          f"compute control {r['control']['efficiency_median']}, memory (triad) control "
          f"{r['triad']['efficiency_median']}; steal {r.get('steal_share')}", file=sys.stderr,
          flush=True)
    return r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--policies", default="tbb,passive,spin:10000,active")
    ap.add_argument("--cases", default="0.02:600,0.01:200", help="dr:steps,...")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--load", type=int, default=0, help="busy processes beside the runs")
    ap.add_argument("--load-s", type=float, default=1800.0)
    ap.add_argument("--paired", type=int, default=0, metavar="K",
                    help="K adjacent 1/2-thread process pairs per case and policy instead")
    ap.add_argument("--interleaved", type=int, default=0, metavar="R",
                    help="R rounds of 1/2-thread blocks in one process per case instead")
    ap.add_argument("--block", type=int, default=10, help="steps per block (--interleaved)")
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args()
    cases = [(float(c.split(":")[0]), int(c.split(":")[1])) for c in a.cases.split(",")]
    res = {"bench": "bench_threads", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
           "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                       "load_avg_start": os.getloadavg()},
           "background_busy_processes": a.load,
           "metric": "wall s per step of the dam break (bench_sph), best of the repeats; "
                     "efficiency = T1 / (2 T2) per policy"}
    if a.interleaved:
        res["metric"] = (f"wall s per step of the dam break (bench_sph), {a.interleaved} "
                         f"rounds of {a.block} steps on 1 thread and {a.block} on 2 in one "
                         "process; efficiency T1 / (2 T2) per round: median, quartiles; the "
                         "same for a compute-bound and a memory-bound (triad) control")
    if a.paired:
        res["metric"] = (f"wall s per step of the dam break (bench_sph), {a.paired} adjacent "
                         "pairs of processes (1 thread, 2 threads); efficiency T1 / (2 T2) "
                         "per pair: median, quartiles, range")
    load = start_load(a.load, a.load_s)
    try:
        if load:
            time.sleep(2.0)
        runs, summary = [], []
        for dr, steps in cases:
            if a.interleaved:
                summary.append(interleaved(dr, a.interleaved, a.block))
                continue
            for pol in a.policies.split(","):
                if a.paired:
                    summary.append(paired(dr, steps, pol, a.paired))
                    continue
                one = measure(dr, steps, 1, pol, a.repeats)
                two = measure(dr, steps, 2, pol, a.repeats)
                runs += [one, two]
                summary.append({"dr": dr, "particles": one["particles"], "policy": pol,
                                "ms_1": round(one["s_per_step_best"] * 1e3, 3),
                                "ms_2": round(two["s_per_step_best"] * 1e3, 3),
                                "efficiency_best": round(one["s_per_step_best"]
                                                         / (2 * two["s_per_step_best"]), 3),
                                "efficiency_median": round(one["s_per_step_median"]
                                                           / (2 * two["s_per_step_median"]),
                                                           3)})
    finally:
        for p in load:
            p.kill()
    res["runs"] = runs
    res["summary"] = summary
    res["machine"]["load_avg_end"] = os.getloadavg()
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=1))
    for s in summary:
        print(json.dumps(s))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    if "--interleaved-child" in sys.argv:
        sys.path.insert(0, str(ROOT))
        print(json.dumps(interleaved_child(
            json.loads(sys.argv[sys.argv.index("--interleaved-child") + 1]))))
    else:
        main()
