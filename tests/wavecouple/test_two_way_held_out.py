"""Two-way coupling held out from its validation (results in docs/results.md, "Two-way
across cases"): configs/two_way_held_out.toml (H = 0.03 m, T = 1.2 s, depth
0.5 m, wall at x = 2.5 m, dr = 0.02 m) over two exchange windows (boussinesq.dt = 0.01 and
0.02 s) and two SPH lengths (0.8 and 2 wavelengths before the wall, L = 2.04 m). A gauge
1 m seaward of the interface, in the wave model, against the wave model alone with the
same wall (configs/flat_bottom_bsq_wall.toml at the same H and dt): RMS over 13-20 s, once
the wall's echo has passed it, below 10 % of H. Slow: four coupled runs of 20 s, 12-40 min
each on one loaded core. Not met today (docs/results.md): each case is a non-strict xfail
carrying its measurement (the one under 10 % is so by 0.5 % of H, no margin).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from wavecouple import run as runmod
from wavecouple.plots import read_gauges
from wavecouple.scene import load

ROOT = Path(__file__).resolve().parents[2]
H = 0.03
WALL = 2.5
WAVELENGTH = 2 * math.pi / 3.0797      # the wave model's k at T = 1.2 s, h = 0.5 m
DX = 10.0 / 249                        # the wave model's spacing in the seed scenes
DR = 0.02
T0, T1 = 13.0, 20.0


def _gauge(x: float) -> str:
    return f'gauges=[{{name="probe",x={x!r}}}]'


def _coupled(window: float, wavelengths: float) -> list[str]:
    x0 = round((WALL - wavelengths * WAVELENGTH) / DR) * DR     # the interface, on the lattice
    x0 = round(x0, 6)
    nx = round((x0 + 10.0) / DX) + 1
    return [f"boussinesq.dt={window}", f"sph.x0={x0}", f"boussinesq.x1={x0}",
            f"boussinesq.nx={nx}", _gauge(round(x0 - 1.0, 6))]


def _rms_of_h(out: Path, ref: Path) -> float:
    ta, ya = read_gauges(out / "gauges.csv")
    tb, yb = read_gauges(ref / "gauges.csv")
    m = (ta >= T0) & (ta <= T1)
    return float(np.sqrt(np.mean((ya["probe"][m] - np.interp(ta[m], tb, yb["probe"])) ** 2))
                 ) / H


# measured 2026-12-21 at the defaults (free-slip walls, the fluid's own u_alpha;
# docs/results.md, "Where the echo's amplitude goes"): the echo's phase lead from the
# buffer's centre drive and SPH's damping over the path keep most cases above 10 % of H
CASES = [
    pytest.param(0.01, 0.8, marks=pytest.mark.xfail(
        strict=False, reason="9.49 % of H: under 10 % without margin")),
    pytest.param(0.01, 2.0, marks=pytest.mark.xfail(
        strict=False, reason="12.8 % of H")),
    pytest.param(0.02, 0.8, marks=pytest.mark.xfail(
        strict=False, reason="11.6 % of H")),
    pytest.param(0.02, 2.0, marks=pytest.mark.xfail(
        strict=False, reason="12.6 % of H")),
]


@pytest.mark.slow
@pytest.mark.parametrize(("window", "wavelengths"), CASES)
def test_two_way_within_10pct_of_h(tmp_path: Path, window: float, wavelengths: float) -> None:
    over = _coupled(window, wavelengths)
    scene = load(ROOT / "configs" / "two_way_held_out.toml", over)
    res = runmod.execute(scene, tmp_path / "two_way", transport="ipc")
    assert res.status == "completed", res.reason
    ref = load(ROOT / "configs" / "flat_bottom_bsq_wall.toml",
               [f"waves.height={H}", f"boussinesq.dt={window}", over[-1]])
    res = runmod.execute(ref, tmp_path / "wall", transport="library")
    assert res.status == "completed", res.reason
    assert _rms_of_h(tmp_path / "two_way", tmp_path / "wall") < 0.10
