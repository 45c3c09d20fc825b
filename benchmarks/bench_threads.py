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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--policies", default="tbb,passive,spin:10000,active")
    ap.add_argument("--cases", default="0.02:600,0.01:200", help="dr:steps,...")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--load", type=int, default=0, help="busy processes beside the runs")
    ap.add_argument("--load-s", type=float, default=1800.0)
    ap.add_argument("--paired", type=int, default=0, metavar="K",
                    help="K adjacent 1/2-thread process pairs per case and policy instead")
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args()
    cases = [(float(c.split(":")[0]), int(c.split(":")[1])) for c in a.cases.split(",")]
    res = {"bench": "bench_threads", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
           "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                       "load_avg_start": os.getloadavg()},
           "background_busy_processes": a.load,
           "metric": "wall s per step of the dam break (bench_sph), best of the repeats; "
                     "efficiency = T1 / (2 T2) per policy"}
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
    main()
