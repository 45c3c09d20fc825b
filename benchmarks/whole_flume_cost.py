#!/usr/bin/env python
"""CPU cost of whole-flume SPH at a coupled scene's resolution, extrapolated from a
measured short run, against the coupled run's measured cost.

The coupled scene puts SPH on [sph.x0, sph.x1]; whole-flume SPH would fill the flume from
the wave model's left end (``--x0``, default boussinesq.x0: where a wave maker would stand)
to sph.x1 at the same dr, h/dr, c0, walls, obstacles and bed. Steps:

1. build that SPH domain as a still-water tank (walls at both ends, water to z = 0 above
   the bed, outside the obstacles) and time ``--steps`` steps on one numba thread in this
   thread's CPU time (``time.thread_time``, after warm-up steps);
2. its steps over the scene's duration: the coupled run's SPH steps per simulated second
   (same dr and c0, so the same CFL-limited dt) times the duration, from t = 0 (a wave
   maker at x0 runs from the start; the coupled SPH starts when the wave arrives);
3. whole-flume CPU = steps x CPU per step;
4. the coupled run's CPU the same way: its SPH steps x the CPU per step of its SPH domain
   as a coupled run sets it up (``profile_sph_step.scene_profile``: the open boundary
   driven by still water, the per-window calls), plus the wave model's compute time. The
   run's own compute times (summary.json) are recorded beside it; they are wall times
   inside the services and grow with the machine's load.

Still water costs per step what a wave train does within a few per cent (the neighbour
search and the pair loops do not depend on the motion). The result is an extrapolation,
and is labelled as one.

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/whole_flume_cost.py \\
        configs/coastal_protection.toml --run DIR [--x0 X] [--steps 60]

Results: benchmarks/results/whole_flume_cost_<scene>.json.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import sys
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

# keys of an open (wave-model-driven) left end that a walled tank does not take
OPEN_END_KEYS = ("buffer_layers", "buffer_motion", "buffer_drive_at", "inlet_mode")


def tank_scene(scene: dict, x0: float) -> dict:
    """The scene's SPH domain moved to start at x0, walled, filled with still water."""
    sph = {k: v for k, v in copy.deepcopy(scene["sph"]).items() if k not in OPEN_END_KEYS}
    zmin = min(z for _, z in scene["bathymetry"]["points"])
    sph.update({"x0": x0, "left": "wall", "fluid": [{"box": [x0, zmin, sph["x1"], 0.0]}]})
    return {"scene": scene.get("scene", {}), "bathymetry": scene["bathymetry"], "sph": sph,
            "obstacles": scene.get("obstacles", [])}


def cpu_per_step(scene: dict, steps: int, warm: int = 5) -> dict:
    import numba

    from components.sph.params import params_from_scene
    from components.sph.solver import Solver

    s = Solver(params_from_scene(scene))
    for _ in range(warm):
        s.step(s.dt)
    t0 = time.thread_time()
    for _ in range(steps):
        s.step(s.dt)
    cpu = time.thread_time() - t0
    st = s.store
    return {"particles": int(st.n), "fluid": int(st.count(0)), "steps": steps,
            "cpu_s_per_step": cpu / steps, "threads": numba.get_num_threads(),
            "threading_layer": numba.threading_layer()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", type=Path)
    ap.add_argument("--run", type=Path, required=True,
                    help="a completed run of the scene (its summary.json)")
    ap.add_argument("--x0", type=float, default=None,
                    help="left end of whole-flume SPH (default: boussinesq.x0)")
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--out", type=Path, default=None)
    a = ap.parse_args()
    scene = tomllib.loads(a.scene.read_text())
    summary = json.loads((a.run / "summary.json").read_text())
    if summary.get("status") != "completed":
        raise SystemExit(f"{a.run}: status {summary.get('status')!r}: needs a completed run")
    duration = float(summary["sim_time_s"])
    sph_span = duration - float(summary["sph_start_s"])
    steps_per_s = summary["sph_steps"] / sph_span
    x0 = float(a.x0 if a.x0 is not None else scene["boussinesq"]["x0"])
    from profile_sph_step import scene_profile

    full = cpu_per_step(tank_scene(scene, x0), a.steps)
    window = float(scene["boussinesq"]["dt"])
    coupled_dom = scene_profile(str(a.scene), max(3, int(round(0.06 / window))), window)
    c = summary["coupling"]
    coupled_cpu = (summary["sph_steps"] * coupled_dom["cpu_ms_per_step"] * 1e-3
                   + float(c["bsq_compute_s"]))
    full_steps = steps_per_s * duration
    full_cpu = full_steps * full["cpu_s_per_step"]
    res = {"bench": "whole_flume_cost", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
           "scene": str(a.scene), "run": str(a.run), "load_avg": os.getloadavg(),
           "duration_s": duration, "whole_flume_x0": x0, "x1": scene["sph"]["x1"],
           "dr": scene["sph"]["dr"], "whole_flume": full,
           "coupled_sph_domain": coupled_dom,
           "coupled_run": {"sph_steps": summary["sph_steps"], "sph_start_s":
                           summary["sph_start_s"], "sph_steps_per_sim_s": steps_per_s,
                           "sph_compute_s_measured": c["sph_compute_s"],
                           "bsq_compute_s": c["bsq_compute_s"],
                           "wall_s_measured": summary["wall_time_s"]},
           "coupled_cpu_s": coupled_cpu,
           "whole_flume_steps": full_steps,
           "whole_flume_cpu_s_extrapolated": full_cpu,
           "ratio_whole_flume_over_coupled": full_cpu / coupled_cpu}
    out = a.out or ROOT / "benchmarks" / "results" / f"whole_flume_cost_{a.scene.stem}.json"
    out.write_text(json.dumps(res, indent=1))
    print(json.dumps({"whole_flume_particles": full["particles"],
                      "whole_flume_cpu_s": round(full_cpu), "coupled_cpu_s": round(coupled_cpu),
                      "ratio": round(res["ratio_whole_flume_over_coupled"], 2)}))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
