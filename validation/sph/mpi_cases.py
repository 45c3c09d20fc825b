"""The dam break and the hydrostatic tank on any number of ranks, for the 1-vs-N oracles
and the scaling figures (docs/results.md, "MPI SPH").

    mpiexec -n 2 .venv/bin/python -m validation.sph.mpi_cases dam --n-width 20 --t-end 0.4
    mpiexec -n 2 .venv/bin/python -m validation.sph.mpi_cases tank --n-depth 20 --t-end 0.5

Rank 0 prints one JSON line: the surge front x over time (dam) or the bed pressure (tank),
particle counts, whether the ids are the initial ones exactly once, the step time and the
halo/migration exchange totals.
"""

from __future__ import annotations

import argparse
import json
import math
import time

import numpy as np
from mpi4py import MPI

from components.sph.mpi.probe import MPIProbe
from components.sph.mpi.solver import MPISolver
from components.sph.params import params_from_scene
from components.sph.solver import Solver
from validation.sph.scenes import dam_break_scene, tank_scene


def _front(s: MPISolver) -> float:
    st = s.store
    n = st.n_owned
    fl = st.kind[:n] == 0
    xmax = float(st["x"][:n][fl].max()) if fl.any() else -math.inf
    return s.comm.allreduce(xmax, MPI.MAX)


def _ids_check(s: MPISolver) -> dict:
    st = s.store
    ids = s.comm.gather(st.ids[:st.n_owned].copy(), root=0)
    if s.rank != 0:
        return {}
    a = np.concatenate(ids)
    return {"n_ids": int(a.size), "ids_unique": bool(np.unique(a).size == a.size),
            "ids_initial": bool(np.array_equal(np.sort(a), np.arange(s.n_global0)))}


class _Plain(Solver):
    """The serial solver with the queries this driver asks of an MPISolver."""

    comm = MPI.COMM_SELF
    rank, size = 0, 1

    def __init__(self, p) -> None:
        super().__init__(p)
        self.n_global0 = self.store.n

    def n_global(self) -> int:
        return self.store.n_owned

    def exchange_stats(self) -> dict:
        return {"halo_bytes": 0, "halo_s": 0.0, "migration_bytes": 0, "migration_s": 0.0,
                "migrated": 0, "rebalances": 0, "imbalance": 1.0, "ranks": 1, "bounds": []}


def run(case: str, n: int, t_end: float, every: float, plain: bool = False) -> dict | None:
    scene = dam_break_scene(0.2, n) if case == "dam" else tank_scene(0.2, n, width=0.4)
    scene["sph"]["ranks"] = MPI.COMM_WORLD.Get_size()
    if plain and (case != "dam" or MPI.COMM_WORLD.Get_size() != 1):
        raise SystemExit("--plain: the dam break on one rank only")
    s = (_Plain if plain else MPISolver)(params_from_scene(scene))
    times, fronts, counts = [], [], []
    t_steps = 0.0
    for t in np.arange(every, t_end + 1e-9, every):
        s.comm.Barrier()
        t0 = time.perf_counter()
        s.advance(float(t))
        t_steps += time.perf_counter() - t0
        times.append(float(t))
        fronts.append(_front(s))
        counts.append(s.n_global())
    out = {"case": case, "n": n, "ranks": s.size, "steps": s.step_count, "t": times,
           "front": fronts, "n_global": counts, "n_global0": s.n_global0,
           "mass_error_rel": s.fluid_mass() / s.mass0 - 1.0,
           "step_s": t_steps / max(s.step_count, 1), **_ids_check(s), **s.exchange_stats()}
    if case == "tank":
        xb = np.array([0.1, 0.2, 0.3])
        out["p_bed"] = MPIProbe(s).pressure(xb, np.zeros(3)).tolist()
        out["eta"] = MPIProbe(s).eta(np.array([0.05, 0.2, 0.35])).tolist()
    return out if s.rank == 0 else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("case", choices=("dam", "tank"))
    ap.add_argument("--n-width", type=int, default=20, help="dam: particles across L")
    ap.add_argument("--n-depth", type=int, default=20, help="tank: particles over the depth")
    ap.add_argument("--t-end", type=float, default=0.4)
    ap.add_argument("--every", type=float, default=0.05, help="sampling interval (s)")
    ap.add_argument("--plain", action="store_true",
                    help="the serial solver (components.sph.solver.Solver), one rank")
    a = ap.parse_args()
    out = run(a.case, a.n_width if a.case == "dam" else a.n_depth, a.t_end, a.every, a.plain)
    if out is not None:
        print(json.dumps(out), flush=True)


if __name__ == "__main__":
    main()
