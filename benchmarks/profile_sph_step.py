"""CPU time per SPH step by stage, on one thread: a coupled scene's SPH part against the
standalone dam break at the same h/dr.

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/profile_sph_step.py scene configs/demo.toml
    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/profile_sph_step.py dam 0.028 2.0

``scene``: the scene's SPH service is set up as a coupled run sets it up and driven through
its open boundary by still water, window after window (``--windows`` of ``--window`` s);
each stage of the step (boundary hooks, neighbour search, every equation unit, kicks, dt,
guard) and the per-window calls (returned state, three gauges) are timed. ``dam``: the
bench's dam break (``bench_sph.dam_break_scene``) at spacing DR and the given h/dr.

Times are the process's own CPU time (``time.thread_time``, one numba thread), so a shared
box slows the run but not the figures. Prints one JSON line.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numba
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


class Timer:
    """Milliseconds per stage name, summed over calls, by ``clock`` (default: this
    thread's CPU time)."""

    def __init__(self, clock=time.thread_time) -> None:
        self.clock = clock
        self.ms: dict[str, float] = {}

    def __call__(self, name: str, f, *args):
        t = self.clock()
        out = f(*args)
        self.ms[name] = self.ms.get(name, 0.0) + (self.clock() - t) * 1e3
        return out


def timed_step(s, dt: float, tm: Timer) -> None:
    """Solver.step with every stage timed (the same calls in the same order; "dt" is the
    next step's dt and the stability guard)."""
    import components.sph.scheme as sch
    from components.sph.units import invoke

    b = s.boundary
    if b is not None:
        tm("boundary_before", b.before_step, s.t, dt)
    tm("kicks", s.integ.kicks_predict, dt)
    tm("drift", s.integ.drift, dt)
    if b is not None:
        tm("boundary_after_drift", b.after_drift)
    s.t += dt
    s.step_count += 1
    tm("neighbours", s._neighbours)
    sc = s.scheme
    sc._bind()
    n = s.store.n
    pairs = s.search.pairs()
    for stage in ("state", "walls", "forces", "post"):
        if stage == "forces":
            tm("zero", sch.zero_rows, n, tuple(s.store[r] for r in sc.accumulators))
        for u, args, fn in sc._bound[stage]:
            tm(u.name, invoke, u, n, pairs, args, fn)
    tm("kicks", s.integ.kicks_correct, dt)
    tm("dt", s._next_dt)
    if b is not None:
        tm("boundary_after", b.after_step, s.t, dt)


class StillWaterDrive:
    """A scene's SPH service set up as a coupled run sets it up, driven through its open
    boundary by still water one exchange window at a time (with the per-window calls: the
    returned state and three gauges)."""

    def __init__(self, path: str, window: float) -> None:
        from components.sph.service import SPHService
        from wavecouple.scene import load

        self.svc = SPHService()
        self.npt = self.svc.setup(load(path).resolved()).boundary_x.size
        self.s = self.svc.solver
        self.window = window
        self.k = 0
        p = self.s.p
        self.gauges = np.array([p.x0 + 0.25 * (p.x1 - p.x0), 0.5 * (p.x0 + p.x1),
                                p.x1 - 0.05 * (p.x1 - p.x0)])
        self.impose()
        self.svc.advance(window)             # warm-up window (compiled kernels loaded)

    def impose(self) -> None:
        from interfaces.particle_model import BoundaryData

        t0 = self.k * self.window
        self.svc.impose_boundary(BoundaryData(
            t=np.array([t0, t0 + self.window]), eta=np.zeros(2), u=np.zeros((2, self.npt)),
            w=np.zeros((2, self.npt)), z_alpha_over_h=-0.531))
        self.k += 1

    def window_calls(self) -> None:
        self.svc.interface_state()
        self.svc.sample_eta(self.gauges)

    def windows(self, min_steps: int) -> tuple[int, float]:
        """Whole windows through the service until at least min_steps SPH steps: (steps,
        this thread's CPU s)."""
        n0, t_cpu = self.s.step_count, time.thread_time()
        while self.s.step_count - n0 < min_steps:
            self.impose()
            self.svc.advance(self.k * self.window)      # the imposed window's end
            self.window_calls()
        return self.s.step_count - n0, time.thread_time() - t_cpu


def scene_profile(path: str, windows: int, window: float) -> dict:
    d = StillWaterDrive(path, window)
    s = d.s
    tm = Timer()
    steps = 0
    t_cpu = time.thread_time()
    for _ in range(windows):
        d.impose()
        t_end = d.k * window
        while s.t < t_end - 1e-12:
            dt = min(s.dt, t_end - s.t)
            timed_step(s, dt, tm)
            steps += 1
        tm("window_calls", d.window_calls)
    return _report(s, steps, time.thread_time() - t_cpu, tm, path)


def dam_profile(dr: float, h_over_dr: float, nsteps: int) -> dict:
    from bench_sph import dam_break_scene

    from components.sph.params import params_from_scene
    from components.sph.solver import Solver

    sc = dam_break_scene(dr)
    sc["sph"]["h_over_dr"] = h_over_dr
    s = Solver(params_from_scene(sc))
    for _ in range(10):
        s.step(s.dt)
    tm = Timer()
    t_cpu = time.thread_time()
    for _ in range(nsteps):
        timed_step(s, s.dt, tm)
    return _report(s, nsteps, time.thread_time() - t_cpu, tm, f"dam break dr={dr}")


def _report(s, steps: int, cpu_s: float, tm: Timer, case: str) -> dict:
    st = s.store
    kind = st.kind[:st.n_owned]
    n_fluid = int(np.count_nonzero(kind != 1))
    total = sum(tm.ms.values())
    return {"case": case, "h_over_dr": s.p.h_over_dr, "rows": int(st.n_owned),
            "fluid_and_buffer": n_fluid, "walls": int(st.n_owned - n_fluid), "steps": steps,
            "cpu_ms_per_step": cpu_s / steps * 1e3,
            "fluid_steps_per_cpu_s": n_fluid * steps / cpu_s,
            "share": {k: round(v / total, 4) for k, v in
                      sorted(tm.ms.items(), key=lambda kv: -kv[1])},
            "threads": numba.get_num_threads()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="what", required=True)
    a_s = sub.add_parser("scene")
    a_s.add_argument("path")
    a_s.add_argument("--windows", type=int, default=5)
    a_s.add_argument("--window", type=float, default=0.02, help="s")
    a_d = sub.add_parser("dam")
    a_d.add_argument("dr", type=float)
    a_d.add_argument("h_over_dr", type=float)
    a_d.add_argument("--steps", type=int, default=200)
    a = ap.parse_args()
    out = (scene_profile(a.path, a.windows, a.window) if a.what == "scene"
           else dam_profile(a.dr, a.h_over_dr, a.steps))
    print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
