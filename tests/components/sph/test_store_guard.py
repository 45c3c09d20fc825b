"""Particle store (create/delete without reallocation), allocation-free steps, stability guard."""

import math
import os
import subprocess
import sys
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from components.sph.guard import SPHInstabilityError
from components.sph.params import params_from_scene
from components.sph.solver import Solver
from components.sph.store import BUFFER, FLUID, WALL, ParticleStore
from validation.sph.scenes import dam_break_scene, tank_scene


def test_add_remove_keeps_order_and_capacity():
    st = ParticleStore(capacity=100, extra=(("k", 0.5),))
    st.add(FLUID, x=np.arange(10.0), z=np.zeros(10), u=np.arange(10.0) * 2)
    st.add(BUFFER, x=np.arange(10.0, 15.0), z=np.ones(5))
    v0, cap = st.version, st.capacity
    assert st.n == 15 and st.count(BUFFER) == 5 and np.all(st["k"][:15] == 0.5)
    mask = np.zeros(st.capacity, dtype=bool)
    mask[[0, 3, 12]] = True
    assert st.remove(mask) == 3
    assert st.n == 12 and st.version == v0 and st.capacity == cap
    assert st.active("x").tolist() == [1, 2, 4, 5, 6, 7, 8, 9, 10, 11, 13, 14]
    assert st.active("u").tolist()[:3] == [2.0, 4.0, 8.0]
    assert st.active("ids").tolist() == [1, 2, 4, 5, 6, 7, 8, 9, 10, 11, 13, 14]
    assert st.kind[:12].tolist() == [0] * 8 + [2] * 4
    assert st["x"][12] == 0.0 and st["k"][12] == 0.5  # freed rows reset to defaults
    # refill into the free tail, new ids never reuse old ones
    st.add(FLUID, x=np.array([99.0]), z=np.zeros(1))
    assert st.ids[12] == 15 and st.version == v0
    # growth doubles once
    st.add(WALL, x=np.zeros(200), z=np.zeros(200))
    assert st.capacity >= 213 and st.version == v0 + 1
    assert st.active("x")[:3].tolist() == [1, 2, 4]


def test_permute_and_state_roundtrip():
    st = ParticleStore(capacity=8)
    st.add(FLUID, x=np.array([3.0, 1.0, 2.0]), z=np.array([30.0, 10.0, 20.0]))
    st.kind[1] = WALL
    order = np.argsort(st.active("x")).astype(np.int64)
    st.permute(order)
    assert st.active("x").tolist() == [1.0, 2.0, 3.0]
    assert st.active("z").tolist() == [10.0, 20.0, 30.0]
    assert st.kind[:3].tolist() == [WALL, FLUID, FLUID] and st.ids[:3].tolist() == [1, 2, 0]
    s = st.state()
    other = ParticleStore(capacity=2)
    other.load(s)
    assert other.n == 3 and other.active("z").tolist() == [10.0, 20.0, 30.0]
    assert other.next_id == 3


def test_steps_do_not_reallocate_or_allocate():
    s = Solver(params_from_scene(tank_scene(n_depth=10)))
    s.advance(0.02)  # warm-up (JIT, first sort)
    versions = (s.store.version, s.search.version)
    tracemalloc.start()
    snap0 = tracemalloc.take_snapshot()
    for _ in range(8):
        s.step(s.dt)
    snap1 = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(st.size_diff for st in snap1.compare_to(snap0, "lineno") if st.size_diff > 0)
    assert (s.store.version, s.search.version) == versions
    assert grown < 64 * 1024, grown  # no per-step arrays (a few small Python objects only)


def test_guard_stops_on_nan_with_time_step_and_count():
    s = Solver(params_from_scene(tank_scene(n_depth=10)))
    s.advance(0.01)
    s.store["u"][5] = math.nan
    with pytest.raises(SPHInstabilityError) as e:
        s.advance(0.02)
    msg = str(e.value)
    assert e.value.cause == "nan"
    assert "t=" in msg and "step" in msg and f"{s.store.n_owned} particles" in msg
    assert "likely cause" in msg
    assert s.guard.state["ok"] is False


def test_guard_stops_on_density_when_c0_is_too_small():
    # a dam break with c0 = 3 sqrt(g H) compresses far beyond 1 % ... 10 % of rho0
    scene = dam_break_scene(1.0, 10, c0=3 * math.sqrt(9.81 * 2.0), density_tolerance=0.02)
    p = params_from_scene(scene, check=False)
    s = Solver(p)
    with pytest.raises(SPHInstabilityError) as e:
        s.advance(0.5)
    assert e.value.cause == "density"
    assert "sph.density_tolerance" in str(e.value) and "sph.c0" in str(e.value)


def test_guard_detects_wall_penetration():
    s = Solver(params_from_scene(tank_scene(n_depth=10)))
    i = int(np.nonzero(s.store.kind[: s.store.n] == FLUID)[0][0])
    s.store["z"][i] = -0.1  # pushed through the bed
    with pytest.raises(SPHInstabilityError) as e:
        s.guard.check_escape(s.store, s.t, 10)
    assert e.value.cause == "escape"
    x = s.store["x"][i]
    assert f"the first: id {s.store.ids[i]} at x = {x:.6g} m, z = -0.1 m" in str(e.value)


def test_guard_stops_on_dt_collapse():
    s = Solver(params_from_scene(tank_scene(n_depth=10)))
    with pytest.raises(SPHInstabilityError) as e:
        s.guard.check(s.store, 0.1, 7, 1e-12)
    assert e.value.cause == "dt" and "step 7" in str(e.value)


def test_threads_bit_identical():
    """Gather-form pair sums, deterministic counting sort: 1 and 2 threads agree exactly.
    Where numba was started on one thread, the comparison runs in a child with two."""
    import numba

    if numba.config.NUMBA_NUM_THREADS < 2:
        env = {**os.environ, "NUMBA_NUM_THREADS": "2"}
        r = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                            "-p", "no:xdist", f"{__file__}::test_threads_bit_identical"],
                           env=env, capture_output=True, text=True, timeout=600,
                           cwd=Path(__file__).resolve().parents[3])
        assert r.returncode == 0 and "1 passed" in r.stdout, r.stdout[-2000:] + r.stderr[-2000:]
        return
    out = []
    for th in (1, 2):
        numba.set_num_threads(th)
        s = Solver(params_from_scene(dam_break_scene(1.0, 10)))
        s.advance(0.05)
        st = s.store
        out.append([st[f][: st.n].copy() for f in ("x", "z", "u", "w", "rho")])
    numba.set_num_threads(1)
    for a, b in zip(*out, strict=True):
        assert np.array_equal(a, b)


def _slope_solver(layout: str = "lattice") -> Solver:
    """Still water on a 1:20 bed; with ``layout`` "lattice" the dummy particles below it
    are a lattice staircase."""
    scene = {"scene": {"g": 9.81}, "bathymetry": {"points": [[0.0, -0.2], [2.0, -0.1]]},
             "sph": {"x0": 0.0, "x1": 2.0, "dr": 0.01, "z1": 0.05, "c0": 10.0,
                     "bed_layout": layout, "fluid": [{"box": [0.0, -0.2, 2.0, 0.0]}]}}
    return Solver(params_from_scene(scene))


@pytest.mark.parametrize("layout", ["lattice", "columns"])
def test_the_bed_faces_are_where_the_dummy_particles_are(layout):
    """Each column's top dummy particle is where ``bed_wall_top`` says: 0-1 dr below the
    polyline on the lattice (a staircase), dr / 2 below it at the column's centre in the
    columns layout, whose columns are whole lattice columns of spacing dr."""
    from components.sph.geometry import bed_wall_top

    s = _slope_solver(layout)
    g, dr = s.geometry, s.p.dr
    n = s.store.n
    x, z, kind = s.store["x"][:n], s.store["z"][:n], s.store.kind[:n]
    below = (kind == WALL) & (z < np.interp(x, g.bed_x, g.bed_z)) & (x > 0) & (x < 2)
    offsets = []
    for xc in np.unique(np.round(x[below], 9)):
        col = np.sort(z[below & (np.abs(x - xc) < 1e-9)])
        top = col[-1]
        assert np.allclose(np.diff(col), dr)
        assert bed_wall_top(xc, g.bed_x, g.bed_z, g.x0, g.z_ref, dr,
                            layout == "columns") == pytest.approx(top)
        offsets.append((np.interp(xc, g.bed_x, g.bed_z) - top) / dr)
    if layout == "lattice":
        assert min(offsets) >= 0 and max(offsets) < 1 and max(offsets) > 0.9
    else:
        assert np.allclose(offsets, 0.5)


def test_a_particle_resting_on_a_sloping_bed_in_the_columns_layout():
    """In the columns layout a particle 0.45 dr above its column's top dummy particle
    (0.05 dr above the bed's face there) is not inside the wall, one 0.1 dr below that
    particle is, at every column of the slope."""
    from components.sph.geometry import bed_wall_top

    s = _slope_solver("columns")
    g, dr = s.geometry, s.p.dr
    i = int(np.nonzero(s.store.kind[: s.store.n] == FLUID)[0][0])
    for c in g.x0 + (np.arange(20, 180, 7) + 0.5) * dr:
        top = bed_wall_top(c, g.bed_x, g.bed_z, g.x0, g.z_ref, dr, True)
        s.store["x"][i] = c
        s.store["z"][i] = top + 0.45 * dr
        s.guard.check_escape(s.store, s.t, 10)
        assert s.guard.state["escaped"] == 0
        s.store["z"][i] = top - 0.1 * dr
        with pytest.raises(SPHInstabilityError) as e:
            s.guard.check_escape(s.store, s.t, 10)
        assert e.value.cause == "escape"
        s.guard.state.update(ok=True, escaped=0)


def test_a_particle_resting_on_a_bed_step_below_the_polyline_is_not_inside_the_wall():
    """With the lattice layout the top dummy particle of a column on a slope lies up to a
    dr below the bed polyline
    (the run-up scene stopped on particles resting there: docs/results/sph.md); the guard
    measures depth in the bed from the dummy particles' face, so a particle 0.45 dr above
    that column's top node, 0.5 dr below the polyline, is not flagged, and one below the
    top node is."""
    from components.sph.geometry import bed_wall_top

    s = _slope_solver()
    g, dr = s.geometry, s.p.dr
    cols = g.x0 + (np.arange(20, 180) + 0.5) * dr
    tops = np.array([bed_wall_top(c, g.bed_x, g.bed_z, g.x0, g.z_ref, dr, False)
                     for c in cols])
    k = int(np.argmax(np.interp(cols, g.bed_x, g.bed_z) - tops))    # the deepest step
    depth = (np.interp(cols[k], g.bed_x, g.bed_z) - tops[k]) / dr
    assert depth > 0.9
    i = int(np.nonzero(s.store.kind[: s.store.n] == FLUID)[0][0])
    s.store["x"][i] = cols[k]
    s.store["z"][i] = tops[k] + 0.45 * dr         # 0.45 dr above the node: resting on it
    assert (np.interp(cols[k], g.bed_x, g.bed_z) - s.store["z"][i]) / dr > 0.5
    s.guard.check_escape(s.store, s.t, 10)
    assert s.guard.state["escaped"] == 0
    s.store["z"][i] = tops[k] - 0.1 * dr          # below the top node: inside the wall
    with pytest.raises(SPHInstabilityError) as e:
        s.guard.check_escape(s.store, s.t, 10)
    assert e.value.cause == "escape"


def test_a_particle_against_a_bed_steps_riser_is_not_inside_the_wall():
    """Where the staircase rises by a dr from one column to the next, a particle in the
    step's corner just past the column boundary, 0.1 dr above the lower column's top node,
    lies 0.9 dr below the next column's top node but only 0.4 dr below the lower step's
    face, beside the riser (the n = 40 run-up stopped on one such: docs/results/sph.md):
    not flagged; moved 0.6 dr into the riser's column, it is."""
    from components.sph.geometry import bed_wall_top

    s = _slope_solver()
    g, dr = s.geometry, s.p.dr
    edges = g.x0 + np.arange(20, 180) * dr               # column boundaries
    step = np.array([bed_wall_top(e + 0.5 * dr, g.bed_x, g.bed_z, g.x0, g.z_ref, dr, False)
                     - bed_wall_top(e - 0.5 * dr, g.bed_x, g.bed_z, g.x0, g.z_ref, dr,
                                    False)
                     for e in edges])
    k = int(np.nonzero(np.isclose(step, dr))[0][0])      # a riser of one dr
    top_next = bed_wall_top(edges[k] + 0.5 * dr, g.bed_x, g.bed_z, g.x0, g.z_ref, dr,
                            False)
    i = int(np.nonzero(s.store.kind[: s.store.n] == FLUID)[0][0])
    s.store["x"][i] = edges[k] + 0.01 * dr
    s.store["z"][i] = top_next - 0.9 * dr
    assert s.store["z"][i] + 0.5 * dr < np.interp(edges[k] + np.array([-0.5, 0, 0.5]) * dr,
                                                  g.bed_x, g.bed_z).min()   # in the polyline
    s.guard.check_escape(s.store, s.t, 10)
    assert s.guard.state["escaped"] == 0
    s.store["x"][i] = edges[k] + 0.6 * dr
    with pytest.raises(SPHInstabilityError) as e:
        s.guard.check_escape(s.store, s.t, 10)
    assert e.value.cause == "escape"
