#!/usr/bin/env python
"""The pair symbols W, grad W evaluated in place against stored, in one process.

The fused force loop (components/sph/fused.py) evaluates fij from each pair's separation,
and the pair fill writes only the neighbour index. Its stored-symbol variant is built here
from the same source with the one line that evaluates fij replaced by a read of the
stored array, and run on pairs filled with the symbols. Both pair fill +
force loop variants alternate on the same pairs, ``--rounds`` rounds of 5 calls each at 1
and 2 threads (the order alternating), so host drift reaches both alike; printed: the
new / stored time ratio per thread count (median and quartiles) and whether the forces
are the same bits.

    NUMBA_NUM_THREADS=2 .venv/bin/python benchmarks/bench_pair_symbols.py 0.01 1.3
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import types
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numba  # noqa: E402
import numpy as np  # noqa: E402
from bench_sph import ROOT, dam_break_scene  # noqa: E402

import components.sph  # noqa: E402, F401  (the threading layer, before numba runs)

IN_PLACE = "            f = f_of_t(pair_t(dx, dz, inv_h), cf)     # the symbol fij, in place\n"
STORED = "            f = pairs.fij[k]\n"


def stored_force_loop():
    """components/sph/fused.wcsph_forces reading the stored fij (compiled here)."""
    src = (ROOT / "components" / "sph" / "fused.py").read_text()
    if src.count(IN_PLACE) != 1:
        raise SystemExit("fused.py no longer has the one line this benchmark replaces")
    mod = types.ModuleType("stored_fused")
    mod.__package__ = "components.sph"
    src = src.replace(IN_PLACE, STORED).replace("cache=True", "cache=False")
    exec(compile(src, "stored_fused", "exec"), mod.__dict__)
    return mod.wcsph_forces


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dr", type=float)
    ap.add_argument("h_over_dr", type=float)
    ap.add_argument("--rounds", type=int, default=60)
    a = ap.parse_args()
    from components.sph.bundles import CellLists
    from components.sph.params import params_from_scene
    from components.sph.solver import Solver
    from components.sph.units import invoke

    sc = dam_break_scene(a.dr, h_over_dr=a.h_over_dr)
    s = Solver(params_from_scene(sc))
    for threads in (1, 2):
        numba.set_num_threads(threads)
        for _ in range(10):
            s.step(s.dt)
    s.scheme._bind()
    n, se, st = s.store.n, s.search, s.store
    x, z = st["x"], st["z"]
    unit, args, fn = s.scheme._bound["forces"][0]
    if unit.name != "wcsph_forces":
        raise SystemExit(f"the forces stage is {unit.name}, not the fused loop")
    old_loop = stored_force_loop()
    cells = CellLists(se.ncx, se.ncz, se.cell, se.cell_start, se.order, se.xs, se.zs)
    pairs = se.pairs()

    def fill(symbols: bool) -> None:
        se._fill((x, z), (n, x, z, se.h, se.rc2, cells, se.mask, pairs, symbols))

    def new() -> None:
        fill(False)
        invoke(unit, n, pairs, args, fn)

    def stored() -> None:
        fill(True)
        old_loop(n, pairs, *args)

    forces = {}
    for name, f in (("new", new), ("stored", stored)):
        for k in ("drho", "au", "aw"):
            st[k][:n] = 0.0
        f()
        forces[name] = [st[k][:n].copy() for k in ("drho", "au", "aw")]
    same = all(np.array_equal(p, q) for p, q in zip(forces["new"], forces["stored"],
                                                   strict=True))
    t = {}
    for r in range(a.rounds):
        for threads in ((1, 2) if r % 2 else (2, 1)):
            numba.set_num_threads(threads)
            pair = (("new", new), ("stored", stored))
            for name, f in (pair if r % 4 < 2 else pair[::-1]):
                t0 = time.perf_counter()
                for _ in range(5):
                    f()
                t.setdefault((name, threads), []).append((time.perf_counter() - t0) / 5)
    out = {"dr": a.dr, "h_over_dr": a.h_over_dr, "particles": int(n), "pairs": int(se.nnz),
           "rounds": a.rounds, "same_bits": same, "date": time.strftime("%Y-%m-%d %H:%M")}
    for threads in (1, 2):
        ratio = np.array(t[("new", threads)]) / np.array(t[("stored", threads)])
        out[f"threads_{threads}"] = {
            "new_over_stored_median": round(float(np.median(ratio)), 3),
            "quartiles": [round(float(q), 3) for q in np.percentile(ratio, [25, 75])],
            "stored_ms": round(float(np.median(t[("stored", threads)])) * 1e3, 3),
            "new_ms": round(float(np.median(t[("new", threads)])) * 1e3, 3)}
    out["threading_layer"] = numba.threading_layer()
    print(json.dumps(out))


if __name__ == "__main__":
    main()
