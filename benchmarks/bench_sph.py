#!/usr/bin/env python
"""SPH benchmark: particle-steps/s, JIT time, memory per particle, cost per step vs N.

Case: the 2-D dam break of PySPH's ``dam_break_2d`` (water column 1 m wide x 2 m high at
the left of a 4 m x 4 m tank; Martin & Moyce n^2 = 2), dr = 0.01 m (~20 k fluid particles)
and dr = 0.005 m (~80 k), artificial viscosity, free-slip walls. Every case runs in a fresh
subprocess (clean RSS; numba.set_num_threads). Measured:

* particle-steps/s = (fluid + wall particles) * steps / wall time of the timed steps, after
  an untimed warm-up advance (JIT compile or cache load excluded);
* JIT: a cold compile (empty NUMBA_CACHE_DIR) and a warm start (cache load), each as the
  wall time of solver construction + the first steps;
* memory: peak RSS / N, peak RSS above the process baseline (after imports and a tiny
  warm-up run) / N, and the bytes of the particle store + neighbour arrays / N;
* cost per step vs N from 10 k to 160 k (2 threads) with a log-log slope.

The PySPH peer (``benchmarks/peers/pysph_dambreak.py``) runs in the same invocation when
its venv exists (``--peers-python`` or $PEERS_PYTHON; made by ``benchmarks/peers/setup.sh``,
see benchmarks/peers/README.md).
Results: benchmarks/results/bench_sph.json.

    .venv/bin/python benchmarks/bench_sph.py [--quick] [--no-peer]
    .venv/bin/python benchmarks/bench_sph.py --profile 0.0167 1   # per-stage ms of a step
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PEERS = ROOT / "benchmarks" / "peers"
PEER = PEERS / "pysph_dambreak.py"
OUT = ROOT / "benchmarks" / "results" / "bench_sph.json"


def dam_break_scene(dr: float, walls: str = "dummy", h_over_dr: float = 1.3) -> dict:
    L = 1.0
    return {"scene": {"g": 9.81},
            "bathymetry": {"points": [[-1.0, 0.0], [5.0, 0.0]]},
            "sph": {"x0": 0.0, "x1": 4.0, "dr": dr, "c0": 10 * math.sqrt(9.81 * 2 * L),
                    "z1": 4.0, "left": "wall", "right": "wall", "walls": walls,
                    "viscosity": "artificial", "alpha": 0.02, "slip": "free-slip",
                    "h_over_dr": h_over_dr, "fluid": [{"box": [0.0, 0.0, L, 2 * L]}]}}


def rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def apply_wait_policy(name: str | None) -> None:
    """Set numba's threading layer and libgomp's wait policy before the first parallel region.

    ``None``: the package default (components/sph/threading_layer.py: TBB where it loads);
    ``"tbb"``: TBB; the others run on OpenMP: ``"passive"`` / ``"active"``
    (OMP_WAIT_POLICY), ``"libgomp-default"`` (neither variable: libgomp spins ~300 000
    iterations, then sleeps), ``"spin:N"`` (GOMP_SPINCOUNT=N and no policy).
    """
    if name is None:
        return
    if name == "tbb":
        from components.sph.threading_layer import preload_tbb

        os.environ["NUMBA_THREADING_LAYER"] = "tbb"
        preload_tbb()  # the package skipped it if NUMBA_NUM_THREADS is 1
        return
    os.environ["NUMBA_THREADING_LAYER"] = "omp"
    for k in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT"):
        os.environ.pop(k, None)
    if name in ("passive", "active"):
        os.environ["OMP_WAIT_POLICY"] = name
    elif name.startswith("spin:"):
        os.environ["GOMP_SPINCOUNT"] = str(int(name[5:]))
    elif name != "libgomp-default":
        raise ValueError(f"wait policy {name!r}: expected tbb, passive, active, "
                         "libgomp-default or spin:N")


def child(spec: dict) -> dict:
    """One measurement in this (fresh) process."""
    os.environ["NUMBA_NUM_THREADS"] = str(int(spec["threads"]))  # as `--threads` sets it
    import components.sph  # noqa: F401  (chooses the threading layer unless one is set)

    apply_wait_policy(spec.get("omp"))  # before libgomp loads (first parallel kernel)
    import numba

    numba.set_num_threads(int(spec["threads"]))
    from components.sph.params import params_from_scene
    from components.sph.solver import Solver

    t0 = time.perf_counter()
    if spec.get("baseline", True):
        tiny = Solver(params_from_scene(dam_break_scene(0.1, spec["walls"])))
        tiny.advance(0.002)
    t_jit = time.perf_counter() - t0
    base = rss_mb()
    t1 = time.perf_counter()
    s = Solver(params_from_scene(dam_break_scene(spec["dr"], spec["walls"],
                                                 spec.get("h_over_dr", 1.3))))
    t_setup = time.perf_counter() - t1
    if "t_end" in spec:  # time to solution: every step from t = 0
        n = s.store.n
        t2 = time.perf_counter()
        s.advance(float(spec["t_end"]))
        wall = time.perf_counter() - t2
        steps = s.step_count
    else:
        for _ in range(spec.get("warm", 5)):
            s.step(s.dt)
        n = s.store.n
        steps = int(spec["steps"])
        t2 = time.perf_counter()
        for _ in range(steps):
            s.step(s.dt)
        wall = time.perf_counter() - t2
    arrays = sum(a.nbytes for a in s.store.f.values()) + s.store.kind.nbytes + \
        s.store.ids.nbytes + s.search.nbytes()
    peak = rss_mb()
    return {"dr": spec["dr"], "walls": spec["walls"], "threads": numba.get_num_threads(),
            "threading_layer": numba.threading_layer(), "policy": spec.get("omp"),
            "omp_wait_policy": os.environ.get("OMP_WAIT_POLICY", "libgomp default"),
            "gomp_spincount": os.environ.get("GOMP_SPINCOUNT"),
            "h_over_dr": spec.get("h_over_dr", 1.3),
            "particles": n, "fluid": s.store.count(0), "steps": steps,
            "wall_s": round(wall, 4), "s_per_step": wall / steps,
            "pstep_per_s": n * steps / wall, "jit_or_cache_s": round(t_jit, 3),
            "setup_s": round(t_setup, 3), "sim_time_s": s.t,
            "pairs_per_particle": round(s.search.nnz / n, 2),
            "peak_rss_mb": round(peak, 1), "baseline_rss_mb": round(base, 1),
            "bytes_per_particle_rss": round(peak * 2**20 / n, 1),
            "bytes_per_particle_above_baseline": round((peak - base) * 2**20 / n, 1),
            "bytes_per_particle_arrays": round(arrays / n, 1)}


def run_once(spec: dict, env: dict | None = None) -> dict:
    cmd = [sys.executable, os.path.abspath(__file__), "--child", json.dumps(spec)]
    e = dict(os.environ)
    e.update(env or {})
    p = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=e, timeout=3600)
    if p.returncode != 0:
        return {"spec": spec, "error": p.stderr[-1500:]}
    return json.loads(p.stdout.strip().splitlines()[-1])


def run_child(spec: dict, env: dict | None = None, repeats: int = 1) -> dict:
    """``repeats`` fresh processes; the reported rate is the median, with the best and all.

    The machine is shared (other agents' processes): the best of several runs is the
    closest to the code's own speed, the median what a user would see under that load.
    """
    reps = [run_once(spec, env) for _ in range(repeats)]
    ok = [r for r in reps if "error" not in r]
    if not ok:
        return reps[0]
    ok.sort(key=lambda r: r["pstep_per_s"])
    r = dict(ok[len(ok) // 2])
    r["repeats"] = len(ok)
    r["pstep_per_s_all"] = [round(q["pstep_per_s"]) for q in ok]
    r["pstep_per_s_best"] = ok[-1]["pstep_per_s"]
    r["s_per_step_best"] = ok[-1]["s_per_step"]
    r["env"] = env or {}
    r["load_avg"] = os.getloadavg()
    print(f"# {r['walls']} dr={r['dr']} N={r['particles']} threads={r['threads']} "
          f"{r['threading_layer']} (OMP_WAIT_POLICY {r['omp_wait_policy']}): median "
          f"{r['pstep_per_s'] / 1e6:.3f} M p-steps/s, best "
          f"{r['pstep_per_s_best'] / 1e6:.3f} M ({r['s_per_step_best'] * 1e3:.2f} ms/step)",
          file=sys.stderr, flush=True)
    return r


def jit_times() -> dict:
    spec = {"dr": 0.05, "walls": "dummy", "threads": 2, "steps": 2, "warm": 1}
    with tempfile.TemporaryDirectory(prefix="numba_cold_") as td:
        cold = run_child(spec, {"NUMBA_CACHE_DIR": td})
        cold_again = run_child(spec, {"NUMBA_CACHE_DIR": td})
    return {"cold_compile_s": cold.get("jit_or_cache_s"),
            "warm_cache_load_s": cold_again.get("jit_or_cache_s"),
            "note": "tiny warm-up solver (dr=0.1) built and advanced; cold = empty cache dir"}


def peer(peers_python: str | None, quick: bool, cases: str) -> dict:
    if not PEER.exists():
        return {"ran": False, "reason": f"{PEER} not found"}
    py = peers_python or os.environ.get("PEERS_PYTHON")
    cands = [py] if py else [str(ROOT / ".venv-peers" / "bin" / "python"),
                             str(PEERS / ".venv-peers" / "bin" / "python"),
                             "/tmp/venv-peers/bin/python"]
    py = next((os.path.abspath(c) for c in cands if c and Path(c).exists()), None)
    if py is None:
        return {"ran": False, "reason": "no peers venv (run bash benchmarks/peers/setup.sh "
                "DIR and pass --peers-python DIR/bin/python)", "tried": cands}
    chk = subprocess.run([py, "-c", "import pysph"], capture_output=True, text=True)
    if chk.returncode != 0:
        return {"ran": False, "reason": f"pysph not importable in {py}: {chk.stderr[-300:]}"}
    env = dict(os.environ)
    env.setdefault("PEERS_REPEATS", "1" if quick else "2")
    env.setdefault("PEERS_PYSPH_TANK", "0")
    env.setdefault("PEERS_PYSPH_CASES", "0.02:0.02" if quick else cases)
    t0 = time.perf_counter()
    p = subprocess.run([py, str(PEER)], capture_output=True, text=True, env=env,
                       timeout=3600, cwd=tempfile.gettempdir())
    if p.returncode != 0:
        return {"ran": False, "reason": f"peer failed rc={p.returncode}: {p.stderr[-800:]}"}
    out = json.loads(p.stdout.strip().splitlines()[-1])
    out["ran"] = True
    out["wall_s"] = round(time.perf_counter() - t0, 1)
    out["python"] = py
    return out


def profile(dr: float, threads: int, nsteps: int = 50) -> dict:
    """Per-stage time of a step (ms) and the fused vs separate force units, one process."""
    import numba
    import numpy as np
    from profile_sph_step import Timer, timed_step

    import components.sph.scheme as sch
    from components.sph.params import params_from_scene
    from components.sph.solver import Solver

    numba.set_num_threads(threads)
    s = Solver(params_from_scene(dam_break_scene(dr)))
    for _ in range(10):
        s.step(s.dt)
    tm = Timer(clock=time.perf_counter)
    sc = s.scheme
    t0 = time.perf_counter()
    for _ in range(nsteps):
        timed_step(s, s.dt, tm)
    total = time.perf_counter() - t0
    unfused = sch.Scheme(s.p, s.store, s.search, fuse=False)
    unfused.setup_models(s.geometry)
    s.search.build(s.store.n, s.store["x"], s.store["z"])   # with the symbols it reads
    tf, tu = [], []
    for _ in range(20):
        t = time.perf_counter()
        sc.evaluate()
        tf.append(time.perf_counter() - t)
        t = time.perf_counter()
        unfused.evaluate()
        tu.append(time.perf_counter() - t)
    return {"particles": s.store.n, "threads": threads, "ms_per_step": total / nsteps * 1e3,
            "pstep_per_s": s.store.n * nsteps / total,
            "ms": {k: round(v / nsteps, 3) for k, v in sorted(tm.ms.items(),
                                                                key=lambda kv: -kv[1])},
            "evaluate_ms_fused_median": float(np.median(tf)) * 1e3,
            "evaluate_ms_unfused_median": float(np.median(tu)) * 1e3,
            "load_avg": os.getloadavg()}


def time_to_solution(t_end: float, peers_python: str | None, repeats: int) -> dict:
    """Ours and PySPH's dam break at dx 0.02 to ``t_end``, 1 and 2 threads, one invocation.

    Ours at h/dr 1.3 (PySPH's hdx) and at our default 2.0, each code with its own time
    step; the wall time of the whole advance from t = 0 (setup and JIT excluded, as the
    peer excludes PySPH's setup and compilation).
    """
    ours = []
    for hdr in (1.3, 2.0):
        for th in (1, 2):
            r = run_child({"dr": 0.02, "walls": "dummy", "threads": th, "t_end": t_end,
                           "h_over_dr": hdr}, None, repeats)
            ours.append({k: r.get(k) for k in ("h_over_dr", "threads", "threading_layer",
                                               "particles", "steps", "wall_s",
                                               "pstep_per_s_all", "load_avg")})
    env_cases = f"0.02:{t_end}"
    os.environ["PEERS_PYSPH_CASES"] = env_cases
    os.environ.setdefault("PEERS_REPEATS", str(repeats))
    pysph = peer(peers_python, False, env_cases)
    out = {"t_end": t_end, "ours": ours, "pysph": pysph}
    if pysph.get("ran"):
        ratios = []
        for pr in pysph["results"]:
            if pr.get("example") != "dam_break_2d":
                continue
            th = 1 if pr["mode"] == "serial" else os.cpu_count()
            for o in ours:
                if o["threads"] == th:
                    ratios.append({"threads": th, "ours_h_over_dr": o["h_over_dr"],
                                   "ours_wall_s": o["wall_s"], "ours_steps": o["steps"],
                                   "pysph_wall_s": pr["solve_wall_s_median"],
                                   "pysph_steps": pr["steps"],
                                   "speedup": round(pr["solve_wall_s_median"]
                                                    / o["wall_s"], 2)})
        out["ratios"] = ratios
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="fewer steps and cases")
    ap.add_argument("--no-peer", action="store_true")
    ap.add_argument("--peers-python", default=None)
    ap.add_argument("--out", default=str(OUT))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--profile", nargs=2, metavar=("DR", "THREADS"), default=None,
                    help="only print the per-stage profile of one case (JSON)")
    ap.add_argument("--peer-cases", default="0.02:0.05,0.01:0.02",
                    help="PEERS_PYSPH_CASES for the peer (dx:tf,...); each PySPH run must "
                         "finish within the peer's own 400 s limit")
    ap.add_argument("--tts", type=float, default=None, metavar="T_END",
                    help="only the time to solution against PySPH at dx 0.02 (JSON to --out)")
    a = ap.parse_args()
    if a.tts is not None:
        res = {"bench": "bench_sph --tts", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
               "load_avg_start": os.getloadavg(),
               **time_to_solution(a.tts, a.peers_python, a.repeats),
               "load_avg_end": os.getloadavg()}
        Path(a.out).parent.mkdir(parents=True, exist_ok=True)
        Path(a.out).write_text(json.dumps(res, indent=1))
        print(json.dumps(res.get("ratios", res["pysph"]), indent=1))
        return
    if a.profile:
        sys.path.insert(0, str(ROOT))
        print(json.dumps(profile(float(a.profile[0]), int(a.profile[1]))))
        return
    import numba
    import numpy

    steps20, steps80 = (20, 10) if a.quick else (200, 60)
    res: dict = {"bench": "bench_sph", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
                 "machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                             "python": platform.python_version(), "numba": numba.__version__,
                             "numpy": numpy.__version__,
                             "load_avg_start": os.getloadavg()},
                 "case": "dam break 1 m x 2 m column in a 4 m x 4 m tank (PySPH dam_break_2d "
                         "geometry), h/dr = 1.3, artificial viscosity alpha 0.02, free-slip "
                         "dummy walls, c0 = 10 sqrt(2 g L)",
                 "metric": "particle-steps/s = (fluid + wall) * steps / wall time "
                           "(JIT/cache load and setup excluded)"}
    res["jit"] = jit_times()
    runs = []
    reps = 1 if a.quick else a.repeats
    for dr, steps in ((0.02, 4 * steps20), (0.01, steps20), (0.005, steps80)):
        for th, omp in ((1, None), (2, None), (2, "passive")):
            runs.append(run_child({"dr": dr, "walls": "dummy", "threads": th,
                                   "steps": steps, "omp": omp}, None, reps))
    for th in (1, 2):
        runs.append(run_child({"dr": 0.01, "walls": "usaw", "threads": th,
                               "steps": steps20}, None, reps))
    res["runs"] = runs
    scaling = []
    fluid_area = 2.0
    for n_target in (10_000, 20_000, 40_000, 80_000, 160_000):
        dr = math.sqrt(fluid_area / n_target)
        steps = max(8, int((20 if a.quick else 200) * 20_000 / n_target))
        scaling.append(run_child({"dr": round(dr, 6), "walls": "dummy", "threads": 1,
                                  "steps": steps}, None, reps))
    ok = [r for r in scaling if "error" not in r]
    if len(ok) >= 2:
        import numpy as np

        lx = np.log([r["particles"] for r in ok])
        ly = np.log([r["s_per_step_best"] for r in ok])
        slope = float(np.polyfit(lx, ly, 1)[0])
        per = [r["s_per_step_best"] / r["particles"] * 1e9 for r in ok]
        res["scaling"] = {"threads": 1, "runs": ok, "loglog_slope_best": round(slope, 3),
                          "ns_per_particle_step_best": [round(v, 1) for v in per]}
    res["peer"] = {"ran": False, "reason": "--no-peer"} if a.no_peer else peer(
        a.peers_python, a.quick, a.peer_cases)
    if res["peer"].get("ran"):
        ours = {(r["threads"], r["dr"]): r for r in runs
                if "error" not in r and r["walls"] == "dummy"
                and r.get("policy") is None}
        ratios = []
        for pr in res["peer"]["results"]:
            if pr.get("example") != "dam_break_2d":
                continue
            th = 1 if pr["mode"] == "serial" else int(os.environ.get("OMP_NUM_THREADS",
                                                                     os.cpu_count()))
            dx = float(pr["args"].split("--dx")[1].split()[0])
            mine = ours.get((th, dx))  # the same dr as PySPH's dx (same geometry)
            if mine:
                ps = pr["pstep_per_s_median"]
                ratios.append({"pysph_dx": dx, "pysph_particles": pr["particles_total"],
                               "threads": th, "pysph_pstep_per_s_median": ps,
                               "pysph_pstep_per_s_best": pr["pstep_per_s_min_max"][1],
                               "ours_dr": mine["dr"], "ours_N": mine["particles"],
                               "ours_pstep_per_s_median": round(mine["pstep_per_s"]),
                               "ours_pstep_per_s_best": round(mine["pstep_per_s_best"]),
                               "ratio_median": round(mine["pstep_per_s"] / ps, 2),
                               "ratio_best": round(mine["pstep_per_s_best"] /
                                                   pr["pstep_per_s_min_max"][1], 2)})
        res["ratio_vs_pysph"] = ratios
    res["machine"]["load_avg_end"] = os.getloadavg()
    Path(a.out).parent.mkdir(parents=True, exist_ok=True)
    Path(a.out).write_text(json.dumps(res, indent=1))
    print(json.dumps(res.get("ratio_vs_pysph", res["peer"]), indent=1))
    print(f"wrote {a.out}")


if __name__ == "__main__":
    if "--child" in sys.argv:
        sys.path.insert(0, str(ROOT))
        print(json.dumps(child(json.loads(sys.argv[sys.argv.index("--child") + 1]))))
    else:
        main()
