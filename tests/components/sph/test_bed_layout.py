"""The dummy particles under a sloping bed (``sph.bed_layout``): the columns layout puts the
bed on their faces, so a film slides on a free-slip slope as on a frictionless plane; the
lattice layout's staircase holds it back. On a flat bed at the lowest bed point both
layouts are the same particles."""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.sph.geometry import build_geometry, wall_particles
from components.sph.params import params_from_scene
from components.sph.solver import Solver
from validation.sph.scenes import dam_break_scene, tank_scene

G = 9.81


def _film(layout: str, cot: float = 10.0, layers: int = 4, dr: float = 0.005) -> Solver:
    """A film ``layers`` dr thick and 0.3 m long at rest on a 1:cot free-slip slope."""
    x0, x1 = 1.2, 1.5
    scene = {"scene": {"g": G}, "bathymetry": {"points": [[0.0, 0.0], [2.0, 2.0 / cot]]},
             "sph": {"x0": 0.0, "x1": 2.0, "dr": dr, "c0": 10.0, "z1": 2.0 / cot + 0.1,
                     "walls": "dummy", "slip": "free-slip", "bed_layout": layout,
                     "fluid": [{"box": [x0, x0 / cot, x1, x1 / cot + layers * dr]}]}}
    return Solver(params_from_scene(scene))


def _slid(s: Solver, t: float, cot: float) -> float:
    """The film's centre of mass moved down the slope by t, over 1/2 g sin(beta) t^2 (1 on
    a frictionless plane: the wall's push is normal to it)."""
    beta = math.atan(1.0 / cot)

    def along() -> float:
        f = s.store.kind[: s.store.n] == 0
        return float(np.mean(s.store["x"][: s.store.n][f]) * math.cos(beta)
                     + np.mean(s.store["z"][: s.store.n][f]) * math.sin(beta))

    a0 = along()
    s.advance(t)
    assert s.guard.state["ok"] and s.guard.state["escaped"] == 0
    return (a0 - along()) / (0.5 * G * math.sin(beta) * t * t)


def test_a_film_slides_down_a_free_slip_slope_at_g_sin_beta():
    """A film 4 dr thick on a 1:10 slope, 0.3 s (it slides 0.044 m, 9 dr): with the
    columns layout its centre of mass moves 0.991 of the frictionless distance, with the
    lattice's staircase 0.927 (the same bits at 1 and 2 threads; at dr = 4.5-5.2 mm
    0.994-1.003 and 0.93-0.94, or a stop at 0.28 s on the staircase); bounds 0.97-1.02
    and 0.96."""
    cols = _slid(_film("columns"), 0.3, 10.0)
    lat = _slid(_film("lattice"), 0.3, 10.0)
    assert 0.97 < cols < 1.02, cols
    assert lat < 0.96, lat


@pytest.mark.parametrize("scene", [dam_break_scene(1.0, 10), tank_scene(0.5, 10)])
def test_the_layouts_are_the_same_particles_on_a_flat_bed(scene):
    """A flat bed at the lowest bed point lies on the lattice: the columns layout moves no
    column, and the dummy particles are the lattice's, in the same order."""
    out = []
    for layout in ("columns", "lattice"):
        p = params_from_scene({**scene, "sph": {**scene["sph"], "bed_layout": layout}})
        out.append(wall_particles(build_geometry(p), p, math.ceil(2 * p.h_over_dr)))
    assert np.array_equal(out[0][0], out[1][0]) and np.array_equal(out[0][1], out[1][1])


def test_the_columns_layout_keeps_the_obstacles_lattice():
    """Blocks on a sloping bed: the blocks' dummy particles stay on the lattice (their
    faces where the lattice puts the fluid's), the bed's move with their columns, and no
    two dummy particles come closer than 0.6 dr (where a block's foot meets the bed:
    0.67 dr measured); water at rest stays out of the solid."""
    from scipy.spatial import cKDTree

    scene = tank_scene(H=0.5, n_depth=12)
    scene["bathymetry"]["points"] = [[-1.0, 0.0], [0.3, 0.0], [1.0, 0.1], [2.0, 0.1]]
    scene["obstacles"] = [
        {"polygon": [[0.15, 0.0], [0.3, 0.0], [0.3, 0.2], [0.15, 0.2]]},
        {"polygon": [[0.5, 0.04], [0.7, 0.04], [0.7, 0.3], [0.5, 0.3]]}]
    s = Solver(params_from_scene(scene))
    g, dr, n = s.geometry, s.p.dr, s.store.n
    wall = s.store.kind[:n] == 1
    x, z = s.store["x"][:n][wall], s.store["z"][:n][wall]
    block = (x > 0.5) & (x < 0.7) & (z > 0.06) & (z < 0.3)
    assert block.sum() > 0
    rows = (z[block] - g.z_ref) / dr - 0.5
    assert np.allclose(rows, np.round(rows), atol=1e-9)
    slope = (x > 0.35) & (x < 0.45) & (z < np.interp(x, g.bed_x, g.bed_z))
    top = [z[slope & np.isclose(x, c)].max() for c in np.unique(np.round(x[slope], 9))]
    tops = np.interp(np.unique(np.round(x[slope], 9)), g.bed_x, g.bed_z) - np.array(top)
    assert np.allclose(tops, 0.5 * dr)
    d, _ = cKDTree(np.c_[x, z]).query(np.c_[x, z], k=2)
    assert d[:, 1].min() > 0.6 * dr
    s.advance(0.2)
    assert s.guard.state["ok"] and s.guard.state["escaped"] == 0


@pytest.mark.parametrize("bottom", [-0.1, 0.0135, 0.0175, 0.02, 0.0225])
def test_a_block_crossing_a_sloping_bed_leaves_no_hole_and_no_pair(bottom):
    """A block [0.3, 0.5] x [bottom, 0.3] on a 1:20 bed, drawn from below the bed or with
    its bottom just above or below it at its foot: every dummy particle the lattice layout
    puts within the kernel's reach of the fluid has one of the columns layout within
    0.75 dr (no hole at the block's feet), and no two come closer than 0.6 dr."""
    from scipy.spatial import cKDTree

    scene = {"scene": {"g": G}, "bathymetry": {"points": [[-1.0, -0.05], [2.0, 0.1]]},
             "sph": {"x0": 0.0, "x1": 1.0, "dr": 0.01, "c0": 10.0, "z1": 0.4,
                     "fluid": [{"box": [0.0, -0.05, 1.0, 0.2]}]},
             "obstacles": [{"polygon": [[0.3, bottom], [0.5, bottom], [0.5, 0.3],
                                        [0.3, 0.3]]}]}
    walls = {}
    for layout in ("columns", "lattice"):
        s = Solver(params_from_scene({**scene, "sph": {**scene["sph"], "bed_layout": layout}}))
        n = s.store.n
        w = s.store.kind[:n] == 1
        walls[layout] = np.c_[s.store["x"][:n][w], s.store["z"][:n][w]]
        fluid = np.c_[s.store["x"][:n][~w], s.store["z"][:n][~w]]
    dr = 0.01
    near = cKDTree(fluid).query(walls["lattice"])[0] < 4 * dr
    gap = cKDTree(walls["columns"]).query(walls["lattice"][near])[0]
    assert gap.max() < 0.75 * dr, gap.max() / dr
    d, _ = cKDTree(walls["columns"]).query(walls["columns"], k=2)
    assert d[:, 1].min() > 0.6 * dr, d[:, 1].min() / dr
