#!/usr/bin/env python
"""CPU cost of whole-flume SPH at a coupled scene's resolution, extrapolated from a
measured short run, against the coupled run's measured cost.

The coupled scene puts SPH on [sph.x0, sph.x1]; whole-flume SPH would fill the flume from
the wave model's left end (``--x0``, default boussinesq.x0: where a wave maker would stand)
to sph.x1 at the same dr, h/dr, c0, walls, obstacles and bed. Steps:

1. build that SPH domain as a still-water tank (walls at both ends, water to z = 0 above
   the bed, outside the obstacles) and the coupled run's SPH domain as a coupled run sets
   it up (``profile_sph_step.StillWaterDrive``: the open boundary driven by still water,
   the per-window calls); time them in ``--rounds`` alternating rounds (ABBA order) of at
   least ``--steps`` steps each, on one numba thread in this thread's CPU time
   (``time.thread_time``, after warm-up steps). On a shared virtual machine the CPU time
   of the same step drifts by tens of per cent within minutes; a round measures both
   domains within seconds of each other, so each round gives one ratio, and the result is
   the median and range of those;
2. its steps over the scene's duration: the coupled run's SPH steps per simulated second
   (same dr and c0, so the same CFL-limited dt) times the duration, from t = 0 (a wave
   maker at x0 runs from the start; the coupled SPH starts when the wave arrives);
3. whole-flume CPU = steps x CPU per step;
4. the coupled run's CPU the same way: its SPH steps x the CPU per step of its SPH domain,
   plus the wave model's compute time. The run's own compute times (summary.json) are
   recorded beside it; they are wall times inside the services and grow with the
   machine's load.

Still water costs per step what a wave train does within a few per cent (the neighbour
search and the pair loops do not depend on the motion). The result is an extrapolation,
and is labelled as one.

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/whole_flume_cost.py \\
        configs/coastal_protection.toml --run DIR [--x0 X] [--steps 30] [--rounds 7]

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

import numpy as np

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


def tank_solver(scene: dict):
    from components.sph.params import params_from_scene
    from components.sph.solver import Solver

    return Solver(params_from_scene(scene))


def tank_steps(s, steps: int) -> float:
    """CPU s of this thread for ``steps`` steps of the solver s."""
    t0 = time.thread_time()
    for _ in range(steps):
        s.step(s.dt)
    return time.thread_time() - t0


def interleaved(full, drive, steps: int, rounds: int) -> list[tuple[float, float]]:
    """(whole-flume, coupled) CPU s per step of each round, the two in ABBA order."""
    def whole() -> float:
        return tank_steps(full, steps) / steps

    def coupled() -> float:
        n, cpu = drive.windows(steps)
        return cpu / n

    out = []
    for r in range(rounds):
        if r % 2 == 0:
            f, c = whole(), coupled()
        else:
            c, f = coupled(), whole()
        out.append((f, c))
    return out


def _spread(v) -> dict:
    v = np.asarray(v, dtype=float)
    return {"median": float(np.median(v)), "min": float(v.min()), "max": float(v.max())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene", type=Path)
    ap.add_argument("--run", type=Path, required=True,
                    help="a completed run of the scene (its summary.json)")
    ap.add_argument("--x0", type=float, default=None,
                    help="left end of whole-flume SPH (default: boussinesq.x0)")
    ap.add_argument("--steps", type=int, default=30, help="steps per domain and round")
    ap.add_argument("--rounds", type=int, default=7)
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
    import numba
    from profile_sph_step import StillWaterDrive

    full = tank_solver(tank_scene(scene, x0))
    tank_steps(full, 5)                                   # warm-up
    drive = StillWaterDrive(str(a.scene), float(scene["boussinesq"]["dt"]))
    per_step = interleaved(full, drive, a.steps, a.rounds)
    c = summary["coupling"]
    full_steps = steps_per_s * duration
    bsq = float(c["bsq_compute_s"])
    ratios = [full_steps * f / (summary["sph_steps"] * cs + bsq) for f, cs in per_step]
    f_med = float(np.median([f for f, _ in per_step]))
    c_med = float(np.median([cs for _, cs in per_step]))
    kind = drive.s.store.kind[:drive.s.store.n_owned]
    n_fluid = int(np.count_nonzero(kind != 1))
    res = {"bench": "whole_flume_cost", "date": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
           "scene": str(a.scene), "run": str(a.run), "load_avg": os.getloadavg(),
           "threads": numba.get_num_threads(), "threading_layer": numba.threading_layer(),
           "rounds": a.rounds, "steps_per_round": a.steps,
           "duration_s": duration, "whole_flume_x0": x0, "x1": scene["sph"]["x1"],
           "dr": scene["sph"]["dr"],
           "whole_flume": {"particles": int(full.store.n), "fluid": int(full.store.count(0)),
                           "cpu_s_per_step": _spread([f for f, _ in per_step])},
           "coupled_sph_domain": {"rows": int(drive.s.store.n_owned),
                                  "fluid_and_buffer": n_fluid,
                                  "walls": int(drive.s.store.n_owned) - n_fluid,
                                  "cpu_s_per_step": _spread([cs for _, cs in per_step])},
           "per_round_cpu_s_per_step": per_step,
           "coupled_run": {"sph_steps": summary["sph_steps"], "sph_start_s":
                           summary["sph_start_s"], "sph_steps_per_sim_s": steps_per_s,
                           "sph_compute_s_measured": c["sph_compute_s"],
                           "bsq_compute_s": bsq,
                           "wall_s_measured": summary["wall_time_s"]},
           "coupled_cpu_s": summary["sph_steps"] * c_med + bsq,
           "whole_flume_steps": full_steps,
           "whole_flume_cpu_s_extrapolated": full_steps * f_med,
           "ratio_whole_flume_over_coupled": _spread(ratios)}
    ratios_spread = res["ratio_whole_flume_over_coupled"]
    out = a.out or ROOT / "benchmarks" / "results" / f"whole_flume_cost_{a.scene.stem}.json"
    out.write_text(json.dumps(res, indent=1))
    print(json.dumps({"whole_flume_particles": res["whole_flume"]["particles"],
                      "whole_flume_cpu_s": round(res["whole_flume_cpu_s_extrapolated"]),
                      "coupled_cpu_s": round(res["coupled_cpu_s"]),
                      "ratio": {k: round(v, 2) for k, v in ratios_spread.items()}}))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
