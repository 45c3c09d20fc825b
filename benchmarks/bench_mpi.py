#!/usr/bin/env python
"""SPH step time and parallel efficiency by ranks x threads: the MPI dam break.

Case: ``validation.sph.mpi_cases dam`` (column L = 0.2 m, ``--n-width`` particles across
it). Each configuration is a fresh process, or a fresh ``mpiexec -n R`` job (the mpich
wheel's launcher), run ``--repeats`` times; the figure is the mean wall time per step of
the timed advances (``step_s``; setup and JIT excluded). Configurations:

    serial solver, 1 thread and 2 threads;  MPI solver, 1 rank;  2 ranks x 1 thread;
    2 ranks x 2 threads (4 threads on a 2-core box: oversubscribed, for the record)

    efficiency = T(serial, 1 thread) / (cores used x T)

with T the best repeat of each. Also recorded: halo bytes per step and the share of the
step rank 0 spends inside the exchanges (setup included).

    .venv/bin/python benchmarks/bench_mpi.py                 # 25.8 k and 95.8 k particles
    .venv/bin/python benchmarks/bench_mpi.py --cases 105:0.01

Results: benchmarks/results/bench_mpi.json.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from components.sph.mpi import launch  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "bench_mpi.json"
CONFIGS = (("serial", 1, 1), ("serial", 1, 2), ("mpi", 1, 1), ("mpi", 2, 1), ("mpi", 2, 2))


def mpiexec() -> str:
    """The mpich wheel's launcher the SPH service is started with (components/sph/mpi)."""
    exe = launch.mpiexec()
    if not exe.exists():
        raise SystemExit(f"bench_mpi: no {exe} (pip install mpich)")
    return str(exe)


def run_one(kind: str, ranks: int, threads: int, n_width: int, t_end: float) -> dict:
    every = t_end / 4
    args = [sys.executable, "-m", "validation.sph.mpi_cases", "dam", "--n-width",
            str(n_width), "--t-end", str(t_end), "--every", str(every)]
    if kind == "serial":
        args.append("--plain")
    else:
        args = [mpiexec(), "-n", str(ranks)] + args
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    p = subprocess.run(args, capture_output=True, text=True, cwd=ROOT, env=env, timeout=3600)
    if p.returncode != 0:
        raise RuntimeError(f"{kind} {ranks}x{threads}: {p.stderr[-1500:]}")
    r = json.loads(p.stdout.strip().splitlines()[-1])
    steps = max(r["steps"], 1)
    return {"step_s": r["step_s"], "steps": r["steps"], "n_global": r["n_global"][-1],
            "halo_bytes_per_step": r["halo_bytes"] / steps,
            "exchange_share": r.get("exchange_s_by_rank", [0.0])[0] / (r["step_s"] * steps),
            "load_avg": os.getloadavg()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--cases", default="105:0.01,210:0.002", help="n_width:t_end,...")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args()
    res = {"bench": "bench_mpi", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
           "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                       "load_avg_start": os.getloadavg()},
           "metric": "wall s per step (best of the repeats); efficiency = T(serial, 1 "
                     "thread) / (ranks x threads x T), cores used = min(ranks x threads, "
                     "cpus)", "cases": []}
    for case in a.cases.split(","):
        n_width, t_end = int(case.split(":")[0]), float(case.split(":")[1])
        rows = []
        for kind, ranks, threads in CONFIGS:
            reps = [run_one(kind, ranks, threads, n_width, t_end) for _ in range(a.repeats)]
            best = min(reps, key=lambda r: r["step_s"])
            rows.append({"solver": kind, "ranks": ranks, "threads": threads,
                         "step_s_best": best["step_s"],
                         "step_s_all": sorted(r["step_s"] for r in reps),
                         "particles": best["n_global"], "steps": best["steps"],
                         "halo_bytes_per_step": best["halo_bytes_per_step"],
                         "exchange_share": best["exchange_share"],
                         "load_avg": best["load_avg"]})
            print(f"# n_width {n_width} {kind} {ranks}x{threads}: best "
                  f"{best['step_s'] * 1e3:.2f} ms/step ({best['n_global']} particles)",
                  file=sys.stderr, flush=True)
        t1 = rows[0]["step_s_best"]
        cpus = os.cpu_count() or 1
        for r in rows:
            r["efficiency"] = round(t1 / (min(r["ranks"] * r["threads"], cpus)
                                          * r["step_s_best"]), 3)
        res["cases"].append({"n_width": n_width, "t_end": t_end, "rows": rows})
    res["machine"]["load_avg_end"] = os.getloadavg()
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=1))
    for c in res["cases"]:
        for r in c["rows"]:
            print(json.dumps({"n_width": c["n_width"], **{k: r[k] for k in (
                "solver", "ranks", "threads", "particles", "step_s_best", "efficiency",
                "halo_bytes_per_step", "exchange_share")}}))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
