"""Long validation runs (pytest -m slow); their numbers are in docs/results/boussinesq.md."""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np
import pytest

from components.boussinesq.config import read_settings
from components.boussinesq.simulation import build
from validation.boussinesq import cases
from validation.boussinesq.oracles import c_nwogu

pytestmark = pytest.mark.slow


def test_seed_case_runs_200_s_stable():
    """10 000 steps of the flat-bottom scene (iterated AM4 is weakly unstable on the
    imaginary axis, see dispersion.py): no guard stop, the wave height at x = -5 m over the
    last 20 s within 5 % of H = 0.12 m, the grid-scale content still small."""
    scene = tomllib.loads((Path(__file__).parents[3] / "validation" / "boussinesq" / "scenes"
                           / "flat_bottom_bsq.toml").read_text())
    scene["boussinesq"]["right"] = "sponge"
    scene["boussinesq"]["sponge"] = {"left": 2.5, "right": 2.5}
    sim = build(read_settings(scene))
    sim.advance(200.0)
    d = sim.diagnostics()
    t, g1 = np.array(d["gauges"]["t"]), np.array(d["gauges"]["eta"][0])
    late = t > 180
    assert g1[late].max() - g1[late].min() == pytest.approx(0.12, rel=0.05)
    assert np.abs(np.diff(sim.eta, 2)).max() < 0.01


@pytest.mark.parametrize("kh", [1.0, 2.0, 3.0])
def test_phase_speed_at_40_points_per_wavelength(kh):
    """Fourth order in space: at 40 points per wavelength within 0.02 % of Nwogu."""
    r = cases.phase_speed("nwogu", kh, ppw=40)
    assert r["c_measured"] / c_nwogu(kh, 1.0) - 1 == pytest.approx(0.0, abs=2e-4)
