"""The dummy walls' friction (components/sph/wall_friction.py, ``sph.wall_friction``).

Oracles: the wall law itself (a lattice at rest on a wall, moving with the log-law profile
of a given u*, receives the stress rho u*^2 per unit of wall, on a flat and on a sloping
wall, smooth and rough), and the momentum balance of a film driven along a flat bed
(steady when the wall's stress carries the driving force, rho g_x H).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.sph import wall_friction
from components.sph.params import check_scene, params_from_scene
from components.sph.solver import Solver
from components.sph.store import FLUID
from components.sph.turbulence.wall_function import B_ROUGH, B_SMOOTH, KAPPA, YPLUS_C
from components.sph.units import call_unit

DR, H_OVER_DR, NU, RHO0 = 0.004, 2.0, 1e-6, 1000.0


def _log_law(d: np.ndarray, ustar: float, ks: float) -> np.ndarray:
    """The wall law's speed at distance d: rough, or smooth with the viscous sublayer."""
    if ks > 0.0:
        return ustar * (np.log(d / ks) / KAPPA + B_ROUGH)
    dplus = d * ustar / NU
    return ustar * np.where(dplus <= YPLUS_C, dplus, np.log(dplus) / KAPPA + B_SMOOTH)


def _column_stress(ustar: float, ks: float, beta: float) -> float:
    """The force per unit wall length on the fluid of one column of a lattice on a wall at
    angle beta, moving along the wall with the log law of u*, over rho u*^2 (1 is the law)."""
    reach = math.ceil(2 * H_OVER_DR) + 2
    cols = np.arange(-3 * reach, 3 * reach + 1)
    rows = np.arange(reach + 2)
    # wall-frame coordinates: s along the wall, d off it (fluid above, walls below)
    fs, fd = np.meshgrid(cols * DR, (rows + 0.5) * DR)
    ws, wd = np.meshgrid(cols * DR, -(rows + 0.5) * DR)
    s = np.concatenate([fs.ravel(), ws.ravel()])
    d = np.concatenate([fd.ravel(), wd.ravel()])
    kind = np.concatenate([np.full(fs.size, FLUID), np.ones(ws.size)]).astype(np.int32)
    vs = np.where(kind == FLUID, _log_law(np.abs(d), ustar, ks), 0.0)
    ts, td = math.cos(beta), math.sin(beta)          # the wall's tangent and normal

    def rot(a, b):
        return a * ts - b * td, a * td + b * ts

    x, z = rot(s, d)
    xm, zm = rot(s, -d)                               # mirror images across d = 0
    u, w = rot(vs, 0.0 * vs)
    n = x.size
    h = H_OVER_DR * DR
    tree = [np.flatnonzero((np.hypot(x - x[i], z - z[i]) < 2 * h)
                           & (np.arange(n) != i)) for i in range(n)]
    nbr_start = np.concatenate([[0], np.cumsum([t.size for t in tree])]).astype(np.int64)
    nbr_j = np.concatenate(tree).astype(np.int64)
    zeros = np.zeros(nbr_j.size)
    arrays = {"kind": kind, "x": x, "z": z, "u": u, "w": w, "m": np.full(n, RHO0 * DR * DR),
              "xm": xm, "zm": zm, "au": np.zeros(n), "aw": np.zeros(n)}
    q = {"h": h, "dr": DR, "nu": NU, "rho0": RHO0, "friction": 1.0, "friction_ks": ks}
    q.update(wall_friction.derive(q))
    call_unit(wall_friction.FRICTION, n, arrays, q, pairs=(nbr_start, nbr_j, zeros, zeros))
    mine = (kind == FLUID) & np.isclose(s, 0.0)
    along = arrays["au"][mine] * ts + arrays["aw"][mine] * td
    normal = -arrays["au"][mine] * td + arrays["aw"][mine] * ts
    assert np.all(along <= 0.0) and np.abs(normal).max() < 1e-12 * np.abs(along).max()
    assert np.all(arrays["au"][kind == 1] == 0.0)       # walls are never pushed
    return -float(np.sum(RHO0 * DR * DR * along)) / DR / (RHO0 * ustar ** 2)


@pytest.mark.parametrize("beta", [0.0, math.atan(1 / 19.85), math.pi / 2])
@pytest.mark.parametrize("ustar, ks", [(0.05, 0.0), (0.005, 0.0), (0.05, 2e-4)])
def test_a_column_on_the_wall_law_profile_carries_the_wall_law_stress(ustar, ks, beta):
    """u* 0.05 m/s puts the first row (d = 2 mm) in the log region (d+ = 100), 0.005 m/s
    in the viscous sublayer (d+ = 10); the rough wall of k_s = 0.2 mm in the fully rough
    law. The column receives rho u*^2 (to 1e-9: L_w is this column's sum), along the wall
    and against the flow, on the bed, on the 1:19.85 beach and on a vertical wall."""
    if ustar == 0.005:                  # the sublayer's linear profile, d u* / nu <= 11.06
        assert 0.5 * DR * ustar / NU < YPLUS_C
    assert _column_stress(ustar, ks, beta) == pytest.approx(1.0, rel=1e-9)


def _driven_film(friction: bool, speed: float, depth: float, fx: float) -> Solver:
    """A film ``depth`` deep on a flat bed, periodic over 16 dr, driven along it by fx
    (m/s2), moving with the wall law's profile of u* = speed sqrt(fx depth)."""
    lx = 16 * DR
    sph = {"x0": 0.0, "x1": lx, "dr": DR, "c0": C0, "z1": 0.1, "left": "periodic",
           "right": "periodic", "walls": "dummy", "slip": "free-slip",
           "body_force": [fx, 0.0], "fluid": [{"box": [0.0, 0.0, lx, depth]}]}
    if friction:
        sph["wall_friction"] = True
    s = Solver(params_from_scene({"scene": {"g": 9.81},
                                  "bathymetry": {"points": [[-1.0, 0.0], [1.0, 0.0]]},
                                  "sph": sph}))
    n = s.store.n - s.store.n_halo
    f = s.store.kind[:n] == FLUID
    s.store["u"][:n][f] = _log_law(s.store["z"][:n][f], speed * math.sqrt(fx * depth), 0.0)
    return s


def _mean_u(s: Solver) -> float:
    n = s.store.n - s.store.n_halo
    return float(np.mean(s.store["u"][:n][s.store.kind[:n] == FLUID]))


C0 = 12.0


@pytest.mark.parametrize("speed", [1.0, 0.5])
def test_a_driven_film_holds_the_speed_where_the_wall_carries_the_drive(speed):
    """A film H = 16 mm deep driven by fx = 0.5 m/s2 (a 1:20 slope's g sin beta) starts
    with the wall law's profile of u* = speed sqrt(fx H) (mean 1.85 m/s at speed 1). At
    speed 1 the wall's stress rho u*^2 carries the whole drive rho fx H: over 0.4 s the
    film gains -0.010 of fx t (bound 0.05); at 0.5 it carries a quarter and the film gains
    0.70 (0.75 at the start, less as it speeds up; bounds 0.62-0.80). Without friction it
    gains 1.011-1.024 of fx t (the free-slip wall shows the smoothed, faster velocity to
    the bottom row; bound 6 %)."""
    fx, depth, t = 0.5, 4 * DR, 0.4
    free = _driven_film(False, speed, depth, fx)
    u0 = _mean_u(free)
    free.advance(t)
    assert _mean_u(free) - u0 == pytest.approx(fx * t, rel=0.06)
    s = _driven_film(True, speed, depth, fx)
    s.advance(t)
    assert s.guard.state["ok"] and s.guard.state["escaped"] == 0
    gain = (_mean_u(s) - u0) / (fx * t)
    if speed == 1.0:
        assert abs(gain) < 0.05, gain
    else:
        assert 0.62 < gain < 0.8, gain


def test_friction_needs_free_slip_walls_and_a_viscosity():
    base = {"scene": {"g": 9.81}, "bathymetry": {"points": [[-1.0, 0.0], [1.0, 0.0]]},
            "sph": {"x0": 0.0, "x1": 0.4, "dr": 0.01, "c0": 10.0, "wall_friction": True,
                    "slip": "free-slip", "fluid": [{"box": [0.0, 0.0, 0.4, 0.1]}]}}
    assert check_scene(base) == []
    for key, value, says in (("slip", "no-slip", "needs sph.slip = 'free-slip'"),
                             ("nu", 0.0, "needs sph.nu > 0")):
        problems = check_scene({**base, "sph": {**base["sph"], key: value}})
        assert len(problems) == 1 and says in problems[0], problems
    usaw = check_scene({**base, "sph": {**base["sph"], "walls": "usaw"}})
    assert any("sph.wall_friction is read by sph.walls='dummy' only" in e for e in usaw), usaw
