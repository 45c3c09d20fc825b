#!/usr/bin/env python
"""Gauge-by-gauge RMS difference between two run directories, in % of a wave height, over
a time window; plus each run's status, SPH steps, particle range and mass balance. For
checking that a changed default leaves a seed case's result where it was (and against a
wave-model-only reference, the oracle before a reflection returns).

    python benchmarks/compare_runs.py RUN RUN_REF --height 0.12 [--t0 3] [--t1 10]
        [--gauges g_05 g_15] [--json OUT.json]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from validate_coupling import rms

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from wavecouple.plots import read_gauges  # noqa: E402


def run_facts(out: Path) -> dict:
    s = json.loads((out / "summary.json").read_text())
    return {k: s.get(k) for k in ("status", "sim_time_s", "wall_time_s", "sph_steps",
                                  "sph_particles", "mass_error_rel")}


def window_diff(ta, ya, tb, yb, t0: float, t1: float) -> np.ndarray:
    """Run minus reference (interpolated to the run's times) over [t0, t1] (m)."""
    m = (ta >= t0) & (ta <= t1)
    return ya[m] - np.interp(ta[m], tb, yb)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("ref", type=Path)
    ap.add_argument("--height", type=float, required=True, help="wave height H (m)")
    ap.add_argument("--t0", type=float, default=0.0)
    ap.add_argument("--t1", type=float, default=None, help="default: the end of both runs")
    ap.add_argument("--gauges", nargs="*", default=None,
                    help="gauge names (default: every gauge both runs have)")
    ap.add_argument("--json", type=Path, default=None)
    ns = ap.parse_args(argv)
    ta, ga = read_gauges(ns.run / "gauges.csv")
    tb, gb = read_gauges(ns.ref / "gauges.csv")
    t1 = min(ta[-1], tb[-1]) if ns.t1 is None else ns.t1
    if t1 > min(ta[-1], tb[-1]) + 1e-9 or t1 <= ns.t0:
        raise SystemExit(f"window [{ns.t0}, {t1}] s: must lie inside both runs "
                         f"(they end at {ta[-1]:g} s and {tb[-1]:g} s)")
    names = ns.gauges or [g for g in ga if g in gb]
    missing = [g for g in names if g not in ga or g not in gb]
    if missing:
        raise SystemExit(f"gauges {missing}: not in both {ns.run}/gauges.csv and "
                         f"{ns.ref}/gauges.csv")
    diff = {g: window_diff(ta, ga[g], tb, gb[g], ns.t0, t1) for g in names}
    res = {"run": str(ns.run), "ref": str(ns.ref), "window_s": [ns.t0, t1],
           "H": ns.height,
           "rms_diff_percent_of_H": {g: round(100 * rms(diff[g]) / ns.height, 3)
                                     for g in names},
           "mean_diff_m": {g: round(float(np.mean(diff[g])), 6) for g in names},
           "facts": {"run": run_facts(ns.run), "ref": run_facts(ns.ref)}}
    text = json.dumps(res, indent=1)
    print(text)
    if ns.json is not None:
        ns.json.write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
