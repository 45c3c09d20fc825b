"""JONSWAP seas from the internal source, and the coupled end when nothing is imposed."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from components.boussinesq.config import read_settings
from components.boussinesq.simulation import build
from validation.boussinesq import cases
from validation.boussinesq.oracles import G


def _jonswap_scene(model: str, seed: int) -> dict:
    return {"scene": {"g": G, "duration": 90.0},
            "bathymetry": {"points": [[-10.0, -0.5], [2.5, -0.5]]},
            "waves": {"kind": "jonswap", "height": 0.03, "period": 1.2, "x": -7.0,
                      "seed": seed},
            "boussinesq": {"model": model, "x0": -10.0, "x1": 0.0, "nx": 250, "dt": 0.02,
                           "left": "sponge", "right": "sponge",
                           "sponge": {"left": 2.5, "right": 2.5}},
            "gauges": [{"name": "g", "x": -4.5}]}


def _record(model: str, seed: int):
    sim = build(read_settings(_jonswap_scene(model, seed)))
    sim.advance(90.0)
    d = sim.diagnostics()
    t, eta = np.array(d["gauges"]["t"]), np.array(d["gauges"]["eta"][0])
    keep = t > 10.0
    return t[keep], eta[keep]


@pytest.mark.parametrize("model", ["nwogu", "linear"])
def test_jonswap_significant_height_and_peak(model):
    """Hs = 4 std(eta) over 80 s (~65 peak periods) within 10 % of the target (the record's
    own sampling variability is ~5 %), spectral peak within 10 % of 1/Tp."""
    t, eta = _record(model, 1)
    hs = 4 * eta.std()
    assert hs == pytest.approx(0.03, rel=0.10)
    f = np.fft.rfftfreq(t.size, t[1] - t[0])
    S = np.abs(np.fft.rfft(eta - eta.mean())) ** 2
    # smooth over 9 bins before picking the peak
    Ss = np.convolve(S, np.ones(9) / 9, mode="same")
    assert f[np.argmax(Ss)] == pytest.approx(1 / 1.2, rel=0.10)


def test_jonswap_phases_follow_the_seed():
    a = _record("linear", 1)[1]
    b = _record("linear", 1)[1]
    c = _record("linear", 2)[1]
    np.testing.assert_array_equal(a, b)
    assert np.corrcoef(a, c)[0, 1] < 0.5


def test_radiating_coupled_end_absorbs_the_design_wave():
    """A coupled end with nothing imposed (one-way coupling) lets the design wave out:
    reflection coefficient below 2 % at 30 points per wavelength (two-gauge separation;
    1.0 % measured, 0.36 % at 60, see ends.py)."""
    scene, geom = cases.flume("nwogu", 0.5, 1.2, 0.005, 30)
    scene = copy.deepcopy(scene)
    scene["boussinesq"]["right"] = "coupled"
    r = cases.run_regular(scene, geom)
    x, Z = r["x"], r["Z"]
    i1 = 0
    i2 = int(np.argmin(np.abs(x - (x[0] + 0.25 * geom["L"]))))
    a_i, a_r = cases.separate(Z[i1], Z[i2], x[i1], x[i2], geom["k"])
    assert abs(a_r) / abs(a_i) < 0.02
