"""Error measures of a run against a reference run, from their gauges.csv files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from wavecouple.plots import read_gauges


def nrms(t: np.ndarray, y: np.ndarray, t_ref: np.ndarray, y_ref: np.ndarray,
         t_from: float = 0.0) -> float:
    """RMS of (y - y_ref) over the common times >= t_from, divided by the RMS of y_ref."""
    t_end = min(t[-1], t_ref[-1])
    mask = (t_ref >= t_from) & (t_ref <= t_end + 1e-12)
    if mask.sum() < 2:
        return math.nan
    yi = np.interp(t_ref[mask], t, y)
    ref = y_ref[mask]
    scale = float(np.sqrt(np.mean(ref ** 2)))
    if not np.all(np.isfinite(yi)) or scale == 0.0:
        return math.nan
    return float(np.sqrt(np.mean((yi - ref) ** 2)) / scale)


def gauge_error(run: Path, reference: Path, names: list[str], t_from: float = 0.0) -> float:
    """The mean normalised RMS error over the named gauges (NaN if a run lacks them)."""
    if not (run / "gauges.csv").exists() or not (reference / "gauges.csv").exists():
        return math.nan
    t, g = read_gauges(run / "gauges.csv")
    tr, gr = read_gauges(reference / "gauges.csv")
    errs = [nrms(t, g[n], tr, gr[n], t_from) for n in names if n in g and n in gr]
    return float(np.mean(errs)) if errs else math.nan


def probe_error(run: Path, reference: Path, probes: list[tuple[str, float]], rho0: float,
                g: float, t_from: float = 0.0) -> float:
    """The mean normalised RMS error of the dynamic pressure p - rho0 g max(0, -z) over the
    named (name, z) probes of probes.csv (NaN if a run lacks them). The hydrostatic part is
    taken out first: it is the same in every run and would hide the wave's pressure."""
    if not (run / "probes.csv").exists() or not (reference / "probes.csv").exists():
        return math.nan
    t, p = read_gauges(run / "probes.csv")
    tr, pr = read_gauges(reference / "probes.csv")
    errs = []
    for name, z in probes:
        if name in p and name in pr:
            hydro = rho0 * g * max(0.0, -z)
            errs.append(nrms(t, p[name] - hydro, tr, pr[name] - hydro, t_from))
    return float(np.mean(errs)) if errs else math.nan
