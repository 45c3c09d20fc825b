"""Each equation unit alone against an analytic oracle on a regular lattice."""

import math

import numpy as np
import pytest

from components.sph import dummy_walls, eos
from components.sph.continuity import CONTINUITY, DELTA_SPH
from components.sph.momentum import BODY_FORCE, PRESSURE
from components.sph.neighbours import NeighbourSearch
from components.sph.store import FLUID, WALL, ParticleStore
from components.sph.units import Unit, call_unit
from components.sph.viscosity import ART_VISC, LAMINAR

RHO0 = 1000.0


def test_tait_constant_and_pressure():
    d = eos.derive({"rho0": 1000.0, "c0": 20.0})
    assert d["B"] == pytest.approx(57142.857142857, rel=1e-12)
    assert d["B"] == pytest.approx(57142.9, abs=0.05)
    rho = np.array([1000.0, 1010.0, 990.0, 1000.0])
    kind = np.array([0, 0, 2, 1], dtype=np.int32)
    p = np.full(4, -7.0)
    call_unit(eos.TAIT, 4, {"kind": kind, "rho": rho, "p": p},
              {"rho0": 1000.0, "B": d["B"], "xi": 7.0})
    assert p[0] == 0.0
    assert p[1] == pytest.approx(d["B"] * (1.01 ** 7 - 1), rel=1e-13)
    assert p[2] == pytest.approx(d["B"] * (0.99 ** 7 - 1), rel=1e-13)
    assert p[3] == -7.0  # walls get their pressure from the wall model
    assert eos.density_of(p[1], 1000.0, d["B"], 7.0) == pytest.approx(1010.0, rel=1e-13)


def test_unit_declaration_rules():
    with pytest.raises(ValueError, match="phase"):
        Unit("x", lambda n: None, phase="loop")
    with pytest.raises(ValueError, match="both reads and writes"):
        Unit("x", lambda n: None, phase="particle", reads=("u",), writes=("u",))


def lattice(h_over_dr=1.5, nx=21, nz=21, dr=0.01):
    st = ParticleStore(capacity=nx * nz)
    g = np.arange(nx) * dr
    X, Z = np.meshgrid(g, np.arange(nz) * dr)
    st.add(FLUID, x=X.ravel(), z=Z.ravel(), rho=np.full(X.size, RHO0),
           m=np.full(X.size, RHO0 * dr * dr))
    ns = NeighbourSearch(h_over_dr * dr, capacity=st.n)
    ns.build(st.n, st["x"], st["z"])
    interior = (np.abs(st["x"] - g.mean()) < 4 * dr) & (np.abs(st["z"] - g.mean()) < 4 * dr)
    return st, ns, interior[: st.n], h_over_dr * dr


def params(h, **kw):
    d = {"rho0": RHO0, "c0": 20.0, "h": h, "g": 9.81, "gx": 0.0, "gz": -9.81, "alpha": 0.1,
         "nu": 1e-3, "delta": 0.1, "delta_hydro": 1.0, "noslip": 1.0}
    d.update(eos.derive(d))
    d.update(kw)
    return d


def test_continuity_divergence():
    # v = (a x, b z): d rho / dt = -rho (a + b); lattice first moment at h/dr = 1.5
    st, ns, inner, h = lattice()
    a, b = 0.3, -0.1
    st["u"][:] = a * st["x"]
    st["w"][:] = b * st["z"]
    call_unit(CONTINUITY, st.n, st.arrays(), params(h), ns.pairs())
    got = st["drho"][: st.n][inner]
    assert np.allclose(got, -RHO0 * (a + b), rtol=5e-3)


def test_delta_sph_keeps_hydrostatic_and_smooths_noise():
    st, ns, inner, h = lattice()
    pr = params(h)
    # hydrostatic density field: the corrected diffusion (Fourtakas) leaves it alone
    z = st["z"][: st.n]
    st["rho"][: st.n] = eos.inverse_tait(RHO0 * 9.81 * (0.3 - z), RHO0, pr["B"], eos.XI)
    call_unit(DELTA_SPH, st.n, st.arrays(), pr, ns.pairs())
    corrected = np.abs(st["drho"][: st.n][inner]).max()
    # without the correction it diffuses the hydrostatic gradient (on a lattice the
    # uncorrected term is the discrete Laplacian of rho, which is not zero)
    st["drho"][:] = 0
    call_unit(DELTA_SPH, st.n, st.arrays(), params(h, delta_hydro=0.0), ns.pairs())
    uncorrected = np.abs(st["drho"][: st.n][inner]).max()
    assert corrected < 0.02 * uncorrected  # 1 % here; rho0-linearised form: 6.5 %
    # a single overdense particle loses density, its neighbours gain: diffusion sign
    st["rho"][: st.n] = RHO0
    st["drho"][:] = 0
    c = int(np.argmin((st["x"][: st.n] - 0.1) ** 2 + (st["z"][: st.n] - 0.1) ** 2))
    st["rho"][c] = 1.01 * RHO0
    call_unit(DELTA_SPH, st.n, st.arrays(), params(h, delta_hydro=0.0), ns.pairs())
    assert st["drho"][c] < 0
    nb = ns.nbr_j[ns.nbr_start[c]:ns.nbr_start[c + 1]]
    assert np.all(st["drho"][nb] > 0)


def test_pressure_gradient_linear_field():
    # p = rho0 g (H - z): a_z = -(1/rho) dp/dz = +g (to the lattice first moment)
    st, ns, inner, h = lattice()
    st["p"][: st.n] = RHO0 * 9.81 * (1.0 - st["z"][: st.n])
    call_unit(PRESSURE, st.n, st.arrays(), params(h), ns.pairs())
    assert np.allclose(st["aw"][: st.n][inner], 9.81, rtol=5e-3)
    assert np.abs(st["au"][: st.n][inner]).max() < 1e-9


def test_laminar_laplacian():
    # u = z^2: nu lap u = 2 nu (second lattice moment 0.9974 at h/dr = 1.5)
    st, ns, inner, h = lattice()
    st["u"][: st.n] = st["z"][: st.n] ** 2
    nu = 1e-3
    call_unit(LAMINAR, st.n, st.arrays(), params(h, nu=nu), ns.pairs())
    assert np.allclose(st["au"][: st.n][inner], 2 * nu, rtol=5e-3)
    # uniform translation: no viscous force
    st["au"][:] = 0
    st["u"][: st.n] = 0.7
    call_unit(LAMINAR, st.n, st.arrays(), params(h, nu=nu), ns.pairs())
    assert np.abs(st["au"][: st.n]).max() < 1e-12


def test_artificial_viscosity_two_particles():
    # hand-evaluated Monaghan term for one approaching pair, zero when separating
    st = ParticleStore(capacity=2)
    dr, h = 0.01, 0.013
    st.add(FLUID, x=np.array([0.0, dr]), z=np.zeros(2), u=np.array([1.0, -1.0]),
           rho=np.full(2, RHO0), m=np.full(2, RHO0 * dr * dr))
    ns = NeighbourSearch(h, capacity=2)
    ns.build(2, st["x"], st["z"])
    pr = params(h, alpha=0.1)
    call_unit(ART_VISC, 2, st.arrays(), pr, ns.pairs())
    from components.sph.kernel import f_of_r

    vx = (1.0 - (-1.0)) * (0.0 - dr)
    mu = h * vx / (dr * dr + 0.01 * h * h)
    pij = -0.1 * 20.0 * mu / RHO0
    ref = -(RHO0 * dr * dr) * pij * f_of_r(dr, h) * (0.0 - dr)
    assert st["au"][0] == pytest.approx(ref, rel=1e-12)
    assert st["au"][0] < 0 and st["au"][1] == pytest.approx(-st["au"][0], rel=1e-12)
    st["au"][:] = 0
    st["u"][:2] = [-1.0, 1.0]
    call_unit(ART_VISC, 2, st.arrays(), pr, ns.pairs())
    assert st["au"][0] == 0.0


def test_body_force_skips_walls():
    kind = np.array([0, 1, 2], dtype=np.int32)
    au, aw = np.zeros(3), np.zeros(3)
    call_unit(BODY_FORCE, 3, {"kind": kind, "au": au, "aw": aw}, {"gx": 0.5, "gz": -9.81})
    assert list(aw) == [-9.81, 0.0, -9.81] and list(au) == [0.5, 0.0, 0.5]


def wall_setup(dr=0.01, h_over_dr=1.3):
    """Fluid above z = 0, three wall layers below, on one lattice."""
    h = h_over_dr * dr
    st = ParticleStore(capacity=4000)
    xs = (np.arange(-15, 16) + 0.5) * dr
    X, Z = np.meshgrid(xs, (np.arange(0, 15) + 0.5) * dr)
    st.add(FLUID, x=X.ravel(), z=Z.ravel(), rho=np.full(X.size, RHO0),
           m=np.full(X.size, RHO0 * dr * dr))
    X, Z = np.meshgrid(xs, -(np.arange(0, 3) + 0.5) * dr)
    st.add(WALL, x=X.ravel(), z=Z.ravel(), rho=np.full(X.size, RHO0),
           m=np.full(X.size, RHO0 * dr * dr))
    st.add_field("xm")
    st.add_field("zm")
    wall = st.kind[: st.n] == WALL
    st["xm"][: st.n][wall] = st["x"][: st.n][wall]
    st["zm"][: st.n][wall] = -st["z"][: st.n][wall]
    ns = NeighbourSearch(h, capacity=st.n)
    ns.build(st.n, st["x"], st["z"])
    return st, ns, wall, h


def test_adami_wall_pressure_hydrostatic_exact():
    # linear hydrostatic pressure with uniform density is extrapolated exactly
    st, ns, wall, h = wall_setup()
    Hs = 0.15
    fl = ~wall
    st["p"][: st.n][fl] = RHO0 * 9.81 * (Hs - st["z"][: st.n][fl])
    arrays = {**ns.arrays(), **st.arrays()}
    call_unit(dummy_walls.ADAMI, st.n, arrays, params(h), ns.pairs())
    pw = st["p"][: st.n][wall]
    zw = st["z"][: st.n][wall]
    central = (np.abs(st["x"][: st.n][wall]) < 0.1) & (zw > -2 * h + 0.5 * 0.01)
    assert np.allclose(pw[central], RHO0 * 9.81 * (Hs - zw[central]), rtol=1e-12)
    rho_w = st["rho"][: st.n][wall][central]
    B = params(h)["B"]
    assert np.allclose(rho_w, RHO0 * (1 + pw[central] / B) ** (1 / 7), rtol=1e-13)


def test_dummy_wall_noslip_mirrors_shear():
    # u = a z above a fixed wall at z = 0: the no-slip ghost velocity continues it linearly
    st, ns, wall, h = wall_setup()
    a = 2.0
    fl = ~wall
    st["u"][: st.n][fl] = a * st["z"][: st.n][fl]
    arrays = {**ns.arrays(), **st.arrays()}
    call_unit(dummy_walls.ADAMI, st.n, arrays, params(h), ns.pairs())
    zw = st["z"][: st.n][wall]
    central = (np.abs(st["x"][: st.n][wall]) < 0.1) & (zw > -2 * h + 0.5 * 0.01)
    ut = st["ut"][: st.n][wall][central]
    zw = zw[central]
    assert np.allclose(ut, a * zw, rtol=1e-9, atol=1e-12)
    # free slip: the wall shows the fluid's own smoothed velocity (positive, no reversal)
    arrays = {**ns.arrays(), **st.arrays()}
    call_unit(dummy_walls.ADAMI, st.n, arrays, params(h, noslip=0.0), ns.pairs())
    assert np.all(st["ut"][: st.n][wall][central] > 0)


def test_kernel_count_default_neighbours():
    from components.sph.kernel import neighbours_on_lattice

    assert 19 <= neighbours_on_lattice(1.3) <= 23
    st, ns, inner, h = lattice(h_over_dr=1.3)
    counts = np.diff(ns.nbr_start[: st.n + 1])[inner]
    assert counts.min() == counts.max() == 20  # 21 inside the support minus the particle
    assert math.isclose(h, 0.013)


@pytest.mark.parametrize("viscosity", ["artificial", "laminar"])
@pytest.mark.parametrize("delta", [0.1, 0.0])
def test_fused_forces_equal_the_separate_units(viscosity, delta):
    """The fused loop is an optimisation: it must reproduce the unfused units' sum."""
    from components.sph.params import params_from_scene
    from components.sph.solver import Solver
    from validation.sph.scenes import tank_scene

    scene = tank_scene(n_depth=10, viscosity=viscosity, nu=1e-3, delta=delta)
    s = Solver(params_from_scene(scene))
    s.advance(0.05)  # a disturbed, non-lattice state with walls
    st = s.store
    rng = np.random.default_rng(1)
    st["u"][: st.n] += 0.05 * rng.standard_normal(st.n)
    st["rho"][: st.n] *= 1 + 1e-3 * rng.standard_normal(st.n)
    assert [u.name for u in s.scheme.stages["forces"]] == ["wcsph_forces"]
    s.scheme.evaluate()
    fused = [st[f][: st.n].copy() for f in ("au", "aw", "drho")]
    from components.sph.scheme import Scheme

    ref = Scheme(s.p, st, s.search, fuse=False)
    ref.setup_models(s.geometry)
    assert "wcsph_forces" not in [u.name for u in ref.stages["forces"]]
    # the fused loop evaluates the pair symbols in place: its pairs were built without them
    assert not s.search.has_symbols
    with pytest.raises(RuntimeError, match="without the symbols"):
        ref.evaluate()
    s.search.build(st.n, st["x"], st["z"])      # the same positions, now with the symbols
    ref.evaluate()
    for a, f in zip(fused, ("au", "aw", "drho"), strict=True):
        b = st[f][: st.n]
        assert np.allclose(a, b, rtol=1e-11, atol=1e-11 * np.abs(b).max()), f
