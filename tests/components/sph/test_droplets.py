"""Lone droplets (components/sph/droplets.py): a fluid particle with only wall particles in
its support is a drop in air, never in tension (rho >= rho0, p >= 0), and marked; one
with a fluid neighbour keeps its density. Drops let go just above the bed stay on it at rho0
and bounce no higher than they fell: no chatter that feeds on the drop's pressure."""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.sph import droplets
from components.sph.params import params_from_scene
from components.sph.solver import Solver
from components.sph.store import FLUID, WALL
from components.sph.units import call_unit


def test_only_lone_particles_in_tension_are_lifted_to_rho0_and_all_lone_are_marked():
    kind = np.array([FLUID, WALL, FLUID, FLUID, WALL, FLUID], dtype=np.int32)
    # 0 and 5 see a wall only, 2 and 3 see each other, 4 is a wall (never changed)
    nbrs = [[1], [0], [3, 1], [2], [0], [4]]
    nbr_start = np.concatenate([[0], np.cumsum([len(b) for b in nbrs])]).astype(np.int64)
    nbr_j = np.concatenate(nbrs).astype(np.int64)
    zeros = np.zeros(nbr_j.size)
    rho = np.array([800.0, 1200.0, 990.0, 1010.0, 700.0, 1100.0])
    p = np.array([-50.0, -50.0, -50.0, 50.0, -50.0, 70.0])
    arrays = {"kind": kind, "rho": rho.copy(), "rho_h": rho - 1.0, "p": p.copy(),
              "lone": np.full(6, 7.0)}
    call_unit(droplets.LONE, 6, arrays, {"rho0": 1000.0},
              pairs=(nbr_start, nbr_j, zeros, zeros))
    assert arrays["rho"].tolist() == [1000.0, 1200.0, 990.0, 1010.0, 700.0, 1100.0]
    assert arrays["rho_h"].tolist() == [1000.0, 1199.0, 989.0, 1009.0, 699.0, 1099.0]
    assert arrays["p"].tolist() == [0.0, -50.0, -50.0, 50.0, -50.0, 70.0]
    assert arrays["lone"].tolist() == [1.0, 0.0, 0.0, 0.0, 0.0, 1.0]


def _fluid(s: Solver) -> np.ndarray:
    return np.flatnonzero(s.store.kind[: s.store.n] == FLUID)


@pytest.mark.parametrize("slope", [0.0, 1 / 19.85])
def test_drops_on_the_bed_gain_no_energy(slope):
    """The particles of a small box set apart as drops 0.8 dr above the bed (free-slip, so
    nothing damps them) on a flat bed and on the run-up beach: over 0.5 s each stays on
    the bed (its centre -0.2-1 dr above the bed's face; the contact force stops it within
    0.014 dr below it) at rho0, and its energy 1/2 |v|^2 + g z never exceeds g z at its
    release by more than 2 % of the fall's g 0.8 dr (the contact force is conservative
    and the drop is never in tension); each is marked a lone drop."""
    dr, g, t = 0.005, 9.81, 0.5
    zb = 0.5 * slope
    scene = {"scene": {"g": g}, "bathymetry": {"points": [[0.0, 0.0], [1.0, slope]]},
             "sph": {"x0": 0.0, "x1": 1.0, "dr": dr, "c0": 10.0, "z1": 0.2,
                     "slip": "free-slip",
                     "fluid": [{"box": [0.5, zb, 0.5 + 2 * dr, zb + 3 * dr]}]}}
    s = Solver(params_from_scene(scene))
    drops = _fluid(s)
    assert drops.size >= 4
    s.store["x"][drops] = 0.15 + 0.1 * np.arange(drops.size)
    s.store["z"][drops] = s.store["x"][drops] * slope + 0.8 * dr
    e0 = dict(zip(s.store.ids[drops].tolist(), (g * s.store["z"][drops]).tolist(), strict=True))
    cos = 1 / math.hypot(1, slope)
    worst = -math.inf
    while s.t < t - 1e-9:
        s.advance(s.t + 0.01)
        d = _fluid(s)
        x, z, u, w = (s.store[f][d] for f in ("x", "z", "u", "w"))
        above = (z - x * slope) * cos / dr
        assert np.all((-0.2 < above) & (above < 1.0)), above
        e = 0.5 * (u * u + w * w) + g * z - [e0[i] for i in s.store.ids[d].tolist()]
        worst = max(worst, float(e.max()) / (g * 0.8 * dr))
        assert np.allclose(s.store["rho"][d], 1000.0, rtol=2e-3)
    assert worst < 0.02, worst
    assert s.guard.state["ok"] and s.guard.state["escaped"] == 0
    assert s.store["lone"][: s.store.n_owned].sum() == drops.size
