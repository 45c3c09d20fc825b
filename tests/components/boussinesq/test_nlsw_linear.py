"""The NLSW model on a dam break (Stoker's analytic solution) and the analytic linear model."""

from __future__ import annotations

import numpy as np
import pytest

from components.boussinesq.config import read_settings
from components.boussinesq.simulation import build
from validation.boussinesq.oracles import G, airy_k, stoker


def test_nlsw_dam_break_matches_stoker():
    """h_left = 1 m, h_right = 0.5 m (wet bed). At t = 1.5 s the depth is within 3 % of
    Stoker's solution (mean absolute error over the flume, relative to h_left) and the
    bore stands within 2 cells of the analytic shock."""
    L, h0 = 20.0, 0.5
    scene = {"scene": {"g": G},
             "bathymetry": {"points": [[0.0, -h0], [L, -h0]]},
             "waves": {"kind": "dam_break", "height": 0.5, "x": L / 2},
             "boussinesq": {"model": "nlsw", "x0": 0.0, "x1": L, "nx": 401, "dt": 0.025,
                            "left": "wall", "right": "wall"}}
    sim = build(read_settings(scene))
    sim.advance(1.5)
    x = sim.settings.grid.x
    H = sim.eta + h0
    He = stoker(x, sim.t, 1.0, 0.5, L / 2)
    assert np.mean(np.abs(H - He)) / 1.0 < 0.03
    assert np.max(np.abs(H - He)) < 0.3           # the bore is captured, not oscillating
    # bore position: where the depth crosses the mid-level between h_m and h_right
    hm = He[(x > L / 2) & (He < 0.99) & (He > 0.51)].max()
    level = 0.5 * (hm + 0.5)
    x_num = x[np.nonzero(H > level)[0].max()]
    x_ex = x[np.nonzero(He > level)[0].max()]
    assert abs(x_num - x_ex) <= 2 * sim.settings.grid.dx + 1e-12
    assert sim.substeps > 1           # dt of the scene is sub-stepped to Courant <= 0.5


def test_linear_model_regular_wave_is_airy():
    """Flat bed, after the ramp: gauge heights equal the target and the phase advances
    with the Airy wavenumber between two gauges."""
    h, T, H = 0.5, 1.2, 0.02
    scene = {"scene": {"g": G, "duration": 20.0},
             "bathymetry": {"points": [[-10.0, -h], [0.0, -h]]},
             "waves": {"kind": "regular", "height": H, "period": T, "x": -8.0},
             "boussinesq": {"model": "linear", "x0": -10.0, "x1": 0.0, "nx": 201, "dt": 0.02,
                            "left": "sponge", "right": "coupled", "sponge": {"left": 1.5}},
             "gauges": [{"name": "a", "x": -5.0}, {"name": "b", "x": -4.5}]}
    sim = build(read_settings(scene))
    sim.advance(20.0)
    d = sim.diagnostics()
    t = np.array(d["gauges"]["t"])
    a, b = (np.array(e) for e in d["gauges"]["eta"])
    late = t > 14.0
    assert a[late].max() - a[late].min() == pytest.approx(H, rel=0.01)
    om = 2 * np.pi / T
    Za = np.sum(a[late] * np.exp(-1j * om * t[late]))
    Zb = np.sum(b[late] * np.exp(-1j * om * t[late]))
    dphi = np.angle(Za / Zb) % (2 * np.pi)
    k_airy = airy_k(om, h)
    assert dphi == pytest.approx((k_airy * 0.5) % (2 * np.pi), abs=0.03)
    with pytest.raises(ValueError, match="cannot take an imposed state"):
        sim.impose("right", [20.0], [0.0], [0.0])


def test_linear_solitary_eta_t_is_minus_c_eta_x():
    """The analytic model's eta_t (used by the breaking indicator) for a right-going
    solitary wave of small amplitude: eta_t ~ -c eta_x with c within 5 % of sqrt(g h)
    (Airy dispersion slows and spreads it: measured -2.5 % after 1 s)."""
    h = 1.0
    scene = {"scene": {"g": G, "duration": 2.0},
             "bathymetry": {"points": [[0.0, -h], [60.0, -h]]},
             "waves": {"kind": "solitary", "height": 0.02, "x": 20.0},
             "boussinesq": {"model": "linear", "x0": 0.0, "x1": 60.0, "nx": 601, "dt": 0.02,
                            "left": "sponge", "right": "sponge"}}
    sim = build(read_settings(scene))
    sim.advance(1.0)
    eta_x = np.gradient(sim.eta, sim.settings.grid.x)
    et = sim.model.eta_t(sim.t)
    c = -np.dot(et, eta_x) / np.dot(eta_x, eta_x)
    assert c == pytest.approx(np.sqrt(G * h), rel=0.05)
