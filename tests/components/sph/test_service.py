"""The SPH service through the generated ParticleModel interface (library transport)."""

import math

import meshio
import numpy as np
import pytest

from broker import wire
from components.sph.service import SPHService
from components.sph.vtk_io import PvdSeries, particle_point_data, write_points, write_segments
from interfaces.particle_model import ParticleModelClient
from validation.sph.scenes import tank_scene

H = 0.5


@pytest.fixture(scope="module")
def tank():
    svc = SPHService()
    client = ParticleModelClient.in_process(svc)
    scene = tank_scene(H=H, n_depth=10)
    scene["gauges"] = [{"name": "g1", "x": 0.5}]
    info = client.setup(scene)
    return client, svc, scene, info


def test_setup_and_advance(tank):
    client, svc, scene, info = tank
    dr = H / 10
    assert info.dr == dr and info.h == pytest.approx(1.5 * dr)
    assert info.n_particles == 20 * 10 and math.isnan(info.interface_x)
    assert info.boundary_x.size == 0
    assert info.dt_max == pytest.approx(0.25 * 1.5 * dr / scene["sph"]["c0"])
    r = client.advance(0.1)
    assert r.t == pytest.approx(0.1, abs=1e-12) and r.steps > 10
    assert 0 < r.dt_min <= r.dt_max <= info.dt_max * (1 + 1e-12)
    assert r.n_particles == info.n_particles


def test_queries(tank):
    client, svc, scene, info = tank
    client.advance(0.2)
    eta = client.sample_eta(np.array([0.2, 0.5, 0.8, 5.0]))
    # mass conservation: the free surface stays at H (within a quarter particle)
    assert np.all(np.abs(eta[:3] - H) < 0.25 * info.dr), eta
    assert math.isnan(eta[3])
    p = client.sample_pressure(np.array([0.5]), np.array([0.25]))
    assert p[0] == pytest.approx(1000 * 9.81 * 0.25, rel=0.03)
    parts = client.particles()
    assert parts.x.size == info.n_particles and set(parts.kind.tolist()) == {0}
    assert parts.density.min() > 990 and parts.pressure.max() > 0
    walls = client.walls()
    assert walls.segments.shape == (3, 2)  # bed + two side walls
    assert np.allclose(walls.vertices[walls.segments[0]], [[0.0, 0.0], [1.0, 0.0]])
    d = client.diagnostics()
    assert abs(d["mass_error_rel"]) < 1e-12 and d["guard"]["ok"]
    assert d["n_fluid"] == info.n_particles and d["steps"] > 0
    assert d["energy"]["kinetic"] >= 0
    u, w = svc.velocity_at(np.array([0.5]), np.array([0.25]))
    assert abs(u[0]) < 0.05 and abs(w[0]) < 0.05


def test_open_boundary_parts(tank):
    client, svc, scene, info = tank
    st = client.interface_state()
    assert math.isnan(st.eta) and math.isnan(st.u_alpha)
    with pytest.raises(Exception, match="no open boundary"):
        svc.impose_boundary(None)  # a wall-only scene (the open boundary: test_open_boundary*)


def test_checkpoint_restore_bit_identical():
    scene = tank_scene(H=H, n_depth=8, sort_every=7)
    a = SPHService()
    a.setup(scene)
    a.advance(0.05)
    ck = a.checkpoint()
    # through the wire encoding (msgpack + frames), as a remote coupler would store it
    ck = wire.decode(wire.encode({"ck": ck}))["ck"]
    a.advance(0.12)
    pa = a.particles()
    b = SPHService()
    b.setup(scene)
    b.advance(0.01)  # a different state first: restore must replace it completely
    b.restore(ck)
    b.advance(0.12)
    pb = b.particles()
    for f in ("x", "z", "u", "w", "pressure", "density"):
        assert np.array_equal(getattr(pa, f), getattr(pb, f)), f
    assert a.diagnostics()["steps"] == b.diagnostics()["steps"]


def test_vtu_and_pvd(tmp_path, tank):
    client, svc, scene, info = tank
    parts = client.particles()
    series = PvdSeries(tmp_path / "fluid.pvd")
    for k in range(2):
        f = tmp_path / f"fluid_{k:05d}.vtu"
        write_points(f, parts.x, parts.z, particle_point_data(
            parts.u, parts.w, parts.pressure, parts.density, parts.kind, parts.extra))
        series.add(0.1 * k, f)
    m = meshio.read(tmp_path / "fluid_00001.vtu")
    assert np.allclose(m.points[:, 0], parts.x) and np.allclose(m.points[:, 1], parts.z)
    assert np.all(m.points[:, 2] == 0)
    assert np.allclose(m.point_data["velocity"][:, 0], parts.u)
    assert np.allclose(m.point_data["pressure"], parts.pressure)
    assert set(m.point_data) >= {"velocity", "pressure", "density", "kind"}
    text = (tmp_path / "fluid.pvd").read_text()
    assert text.count("<DataSet") == 2 and 'file="fluid_00001.vtu"' in text
    walls = client.walls()
    write_segments(tmp_path / "walls.vtu", walls.vertices, walls.segments)
    assert meshio.read(tmp_path / "walls.vtu").cells[0].data.shape == (3, 2)


def test_particle_ids_mass_and_wall_particles(tank):
    client, svc, scene, info = tank
    parts, walls = client.particles(), client.wall_particles()
    dr = info.dr
    assert parts.id.dtype == np.int64 and np.unique(parts.id).size == parts.id.size
    assert parts.mass.dtype == np.float64
    # rho dr^2 with the hydrostatic start density (within 1 % of rho0 at c0 = 10 sqrt(g H))
    np.testing.assert_allclose(parts.mass, 1000 * dr ** 2, rtol=0.01)
    assert walls.x.size == svc.diagnostics()["n_wall"] > 0
    assert np.all(walls.kind == 1) and np.allclose(walls.mass, 1000 * dr ** 2)
    assert np.intersect1d(walls.id, parts.id).size == 0
    assert walls.t == parts.t and set(walls.extra) == set(parts.extra)
    client.advance(client.diagnostics()["t"] + 0.02)    # sorting moves rows, not ids
    again = client.particles()
    assert np.array_equal(np.sort(again.id), np.sort(parts.id))
