"""Open boundary: steady inflow, returned state, bad input.

Oracles are the imposed states themselves (uniform inflow U, depth H, still level) and
particle bookkeeping; never the code's earlier output. numba runs single-threaded here:
on the shared 2-core machine that is ~20x faster than oversubscribed threads.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from components.sph.diagnostics import Probe
from components.sph.open_boundary import OpenSolver
from validation.sph.open_boundary import cases as C

H, U = 0.2, 0.1
T_END, T_LATE = 8.0, 4.5  # s: run length and start of the "steady" part


@pytest.fixture(scope="module", autouse=True)
def one_thread():
    n = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(n)


def fluid_mass(s) -> float:
    st = s.store
    n = st.n_owned
    return float(st["m"][:n][st.kind[:n] == 0].sum())


HYDRO_SLOW = dict(
    strict=True, reason="buffer_density='hydrostatic': the buffer pressure of the imposed eta "
    "does not match the fluid next to it, which slows the flow next to the interface: "
    "u_alpha 3.3 % low (recorded in docs/results/sph_open_boundary.md)")


@pytest.fixture(scope="module", params=["extrapolated",
                                        pytest.param("hydrostatic", marks=pytest.mark.slow)])
def channel(request):
    """Uniform inflow U into a 1 m channel with an absorbing passive outlet, to T_END."""
    p = C.channel_params(H=H, n_depth=10, length=1.0, right="outlet")
    s = C.make(p, outlet_absorb_time=3.0, buffer_density=request.param)
    probe = Probe(s)
    rec = {"t": [], "nf": [], "mf": [], "in": [], "out": [], "u": [], "eta": [], "ua": [],
           "eta_s": [], "ledger": []}
    zq = np.linspace(-H + 0.02, -0.03, 6)

    def sample(sv):
        d = sv.boundary.diagnostics()
        st = sv.boundary.interface_state()
        rec["t"].append(sv.t)
        rec["nf"].append(sv.store.count(0))
        rec["mf"].append(fluid_mass(sv))
        rec["in"].append(d["inlet"]["total"]["mass_flux_in"])
        rec["out"].append(d["outlet"]["total"]["mass_flux_in"])
        rec["u"].append(probe.values(np.full(zq.size, 0.5), zq, "u"))
        rec["eta"].append(st["eta"])
        rec["eta_s"].append(st["eta_surface"])
        rec["ua"].append(st["u_alpha"])
        rec["ledger"].append(d["inlet"]["ledger"])

    rec["m0"] = fluid_mass(s)
    rec["mp"] = float(np.median(s.store["m"][: s.store.n][s.store.kind[: s.store.n] == 0]))
    C.run(s, C.ramped(C.uniform(U), 1.5), T_END, every=sample, every_dt=0.1)
    rec["mode"] = request.param
    return s, {k: np.array(v) if isinstance(v, list) else v for k, v in rec.items()}


def test_steady_inflow_count_is_steady(channel):
    _, r = channel
    late = r["t"] >= T_LATE
    nf = r["nf"][late]
    mean = nf.mean()
    assert np.all(np.abs(nf - mean) <= 0.02 * mean), (nf.min(), nf.max(), mean)


def test_steady_inflow_mass_balance_closes(channel):
    """in - out - change = 0 within one particle mass, at every sample."""
    _, r = channel
    change = r["mf"] - r["m0"]
    net_in = r["in"] + r["out"]  # outlet 'in' is negative (mass leaving)
    assert np.max(np.abs(net_in - change)) <= r["mp"], np.max(np.abs(net_in - change))


def test_steady_inflow_flux_matches_imposed(channel):
    """Mass entering over [2 s, T_END] = rho0 U H dt (imposed state) within one column of
    particles (rho0 H dr: particles cross x0 a column at a time)."""
    s, r = channel
    i0, i1 = np.searchsorted(r["t"], 2.0 - 1e-9), len(r["t"]) - 1
    got = r["in"][i1] - r["in"][i0]
    want = 1000.0 * U * H * (r["t"][i1] - r["t"][i0])
    assert abs(got - want) <= 1000.0 * H * s.p.dr * 1.01, (got, want)


def test_ledger_follows_the_imposed_flux(channel):
    """The buffer's ledger (imposed mass flux into the fluid minus the mass that crossed
    x0, from t = 0) never owes more than one column of particles (they cross a column at
    a time): the flux control keeps the transfer on the imposed flux at every sample."""
    s, r = channel
    column = 1000.0 * H * s.p.dr
    print("ledger / column", r["ledger"].min() / column, r["ledger"].max() / column)
    assert np.max(np.abs(r["ledger"])) <= column + r["mp"], r["ledger"]


def test_steady_inflow_velocity_profile(channel):
    """Time-mean u at six depths mid-channel within 3 % of the imposed U."""
    _, r = channel
    late = r["t"] >= T_LATE
    prof = r["u"][late].mean(axis=0)
    print("profile", prof)
    assert np.all(np.abs(prof - U) <= 0.03 * U), prof


def test_returned_u_alpha_for_uniform_flow(channel, request):
    _, r = channel
    if r["mode"] == "hydrostatic":
        request.applymarker(pytest.mark.xfail(**HYDRO_SLOW))
    late = r["t"] >= T_LATE
    ua = r["ua"][late].mean()
    print("u_alpha", ua, "eta", r["eta"][late].mean(), r["eta_s"][late].mean())
    assert abs(ua - U) <= 0.03 * U, ua


def test_returned_eta_at_rest_raised_level():
    """Tank at rest, still level raised to eta = 0.04 m: returned eta within 3 %."""
    eta = 0.04
    p = C.channel_params(H=H, n_depth=10, length=0.6, right="wall", eta0=eta)
    s = C.make(p)
    vals = []
    for k in range(25):
        C.window(s, C.uniform(0.0, eta), 0.02 * (k + 1))
        vals.append(s.boundary.interface_state())
    e = np.mean([v["eta"] for v in vals[5:]])
    es = np.mean([v["eta_surface"] for v in vals[5:]])
    ua = np.mean([v["u_alpha"] for v in vals[5:]])
    assert abs(e - eta) <= 0.03 * eta, e
    assert abs(es - eta) <= 0.5 * p.dr, es  # cross-check: fluid fraction 1/2 surface
    assert abs(ua) <= 0.03 * math.sqrt(9.81 * H) * 0.05, ua  # at rest: tiny vs sqrt(gH)


def test_returned_state_sheared_profile():
    """Steady shear flow u(z) linear (exact Euler solution): u(z_alpha) within 3 %."""
    u0, u1 = 0.05, 0.15
    p = C.channel_params(H=H, n_depth=10, length=0.8, right="outlet")
    s = C.make(p, outlet_absorb_time=2.0, buffer_density="extrapolated")
    st = C.ramped(C.sheared(u0, u1, H), 0.5)
    vals = []
    for k in range(75):
        C.window(s, st, 0.02 * (k + 1))
        if k >= 35:
            vals.append(s.boundary.interface_state())
    ua = np.mean([v["u_alpha"] for v in vals])
    z_alpha = -0.531 * H
    want = u0 + (u1 - u0) * (z_alpha + H) / H
    assert abs(ua - want) <= 0.03 * want, (ua, want)
    flux = np.sum([v["mass_flux"] for v in vals])
    want_flux = 1000 * 0.5 * (u0 + u1) * H * 0.02 * len(vals)
    assert abs(flux - want_flux) <= 0.05 * want_flux, (flux, want_flux)


# -- bad input -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small():
    p = C.channel_params(H=H, n_depth=8, length=0.5, right="wall")
    s = C.make(p)
    C.window(s, C.uniform(0.0), 0.02)
    return s


def _snapshot(s):
    d = s.boundary.drive
    return (d.t.copy(), d.eta.copy(), d.u.copy(), d.w.copy(), d.windows, s.t, s.store.n)


def _same(a, b):
    return all(np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y
               for x, y in zip(a, b, strict=True))


def _data(s, t=None, eta=None, u=None, w=None, z_alpha_over_h=C.Z_ALPHA_OVER_H):
    npt = s.boundary.drive.z.size
    t = np.array([s.t, s.t + 0.02]) if t is None else np.asarray(t)
    m = len(t)
    return (t, np.zeros(m) if eta is None else eta, np.zeros((m, npt)) if u is None else u,
            np.zeros((m, npt)) if w is None else w, z_alpha_over_h)


@pytest.mark.parametrize("case,field", [
    ("u_shape", "BoundaryData.u"), ("w_shape", "BoundaryData.w"),
    ("eta_shape", "BoundaryData.eta"), ("below_bed", "below the bed"),
    ("backwards", "must not go back"), ("not_increasing", "increase strictly"),
    ("gap", "cover the model time"), ("nan", "NaN"), ("one_time", "at least 2"),
    ("u_1d", "dimension"), ("too_high", "top profile point"),
    ("level_below_bed", "z_alpha_over_h"), ("level_nan", "z_alpha_over_h"),
])
def test_bad_input_is_rejected_and_state_unchanged(small, case, field):
    s = small
    npt = s.boundary.drive.z.size
    t0 = s.t
    kw = {
        "u_shape": dict(u=np.zeros((2, npt - 1))),
        "w_shape": dict(w=np.zeros((3, npt))),
        "eta_shape": dict(eta=np.zeros(3)),
        "below_bed": dict(eta=np.array([0.0, -H - 0.01])),
        "backwards": dict(t=[t0 - 0.04, t0 - 0.02]),
        "not_increasing": dict(t=[t0, t0 + 0.02, t0 + 0.01], eta=np.zeros(3),
                               u=np.zeros((3, npt)), w=np.zeros((3, npt))),
        "gap": dict(t=[t0 + 0.01, t0 + 0.03]),
        "nan": dict(eta=np.array([0.0, np.nan])),
        "one_time": dict(t=[t0], eta=np.zeros(1), u=np.zeros((1, npt)), w=np.zeros((1, npt))),
        "u_1d": dict(u=np.zeros(npt)),
        "too_high": dict(eta=np.array([0.0, 10.0])),
        "level_below_bed": dict(z_alpha_over_h=-1.2),
        "level_nan": dict(z_alpha_over_h=np.nan),
    }[case]
    before = _snapshot(s)
    with pytest.raises(ValueError, match=field):
        s.boundary.impose(*_data(s, **kw))
    assert _same(before, _snapshot(s))


def test_advance_beyond_window_is_an_error(small):
    s = small
    before = _snapshot(s)
    with pytest.raises(ValueError, match="outside the driving window"):
        s.advance(s.t + 1.0)
    assert s.t <= before[0][-1] + 1e-9


def test_thin_buffer_rejected():
    p = C.channel_params(H=H, n_depth=8, length=0.5, right="wall", buffer_layers=2)
    with pytest.raises(ValueError, match="buffer_layers=2"):
        OpenSolver(p)


def test_no_data_before_advance_is_an_error():
    p = C.channel_params(H=H, n_depth=8, length=0.5, right="wall")
    s = C.make(p)
    with pytest.raises(ValueError, match="no driving data"):
        s.advance(0.01)


def _open_tank_scene(dr: float) -> dict:
    """Still water H deep over [0, 0.6] m, the driven buffer on the left, a wall right."""
    return {"scene": {"g": 9.81}, "bathymetry": {"points": [[-1.0, -H], [2.0, -H]]},
            "sph": {"x0": 0.0, "x1": 0.6, "dr": dr, "c0": 14.0, "z1": 0.12, "left": "open",
                    "right": "wall", "buffer_layers": 6, "slip": "free-slip",
                    "fluid": [{"box": [0.0, -H, 0.6, 0.0]}]}}


def test_service_drives_the_open_boundary():
    """ParticleModel path: setup -> DomainInfo points, impose_boundary -> advance -> state."""
    from components.sph.service import SPHService
    from interfaces.particle_model import BoundaryData

    dr = H / 8
    svc = SPHService()
    info = svc.setup(_open_tank_scene(dr))
    assert info.interface_x == 0.0
    assert info.boundary_x.shape == info.boundary_z.shape and info.boundary_x.size > 4
    assert np.allclose(info.boundary_x, 0.0)  # the buffer's inner face x0 (its piston face)
    assert info.boundary_z[0] == pytest.approx(-H) and info.boundary_z[-1] >= 0.12
    npt = info.boundary_x.size
    for k in range(3):
        t0, t1 = 0.02 * k, 0.02 * (k + 1)
        svc.impose_boundary(BoundaryData(t=np.array([t0, t1]), eta=np.zeros(2),
                                         u=np.zeros((2, npt)), w=np.zeros((2, npt)),
                                         z_alpha_over_h=C.Z_ALPHA_OVER_H))
        rep = svc.advance(t1)
    assert rep.t == pytest.approx(0.06)
    st = svc.interface_state()
    assert abs(st.eta) < 0.25 * dr and abs(st.u_alpha) < 0.02 and st.mass_flux == 0.0
    d = svc.diagnostics()
    assert d["open_boundary"]["inlet"]["n_buffer"] > 0
    with pytest.raises(ValueError, match="BoundaryData.u"):
        svc.impose_boundary(BoundaryData(t=np.array([0.06, 0.08]), eta=np.zeros(2),
                                         u=np.zeros((2, npt + 1)), w=np.zeros((2, npt)),
                                         z_alpha_over_h=C.Z_ALPHA_OVER_H))


def test_checkpoint_restores_the_open_boundary():
    """A restart continues bit-identically through an open boundary, without a new
    impose_boundary: the driving window, the absorbing outlet's level and running mean,
    the returned state's window sums and the mass counters are in the checkpoint."""
    from broker import wire
    from components.sph.service import SPHService
    from interfaces.particle_model import BoundaryData

    dr = H / 8
    scene = {"scene": {"g": 9.81}, "bathymetry": {"points": [[-1.0, -H], [2.0, -H]]},
             "sph": {"x0": 0.0, "x1": 0.5, "dr": dr, "c0": 14.0, "z1": 0.12, "left": "open",
                     "right": "outlet", "outlet_absorb_time": 0.5, "slip": "free-slip",
                     "fluid": [{"box": [0.0, -H, 0.5, 0.0]}]}}

    def window(svc, k, npt, t_end=None):
        t0, t1 = 0.02 * k, 0.02 * (k + 1)
        tt = np.array([t0, t1])
        u = 0.15 * np.sin(2 * np.pi * tt / 0.3)
        svc.impose_boundary(BoundaryData(t=tt, eta=0.01 * np.sin(2 * np.pi * tt / 0.3),
                                         u=np.repeat(u[:, None], npt, 1), w=np.zeros((2, npt)),
                                         z_alpha_over_h=C.Z_ALPHA_OVER_H))
        svc.advance(t1 if t_end is None else t_end)

    a = SPHService()
    npt = a.setup(scene).boundary_x.size
    for k in range(8):
        window(a, k, npt)
    window(a, 8, npt, t_end=0.17)                   # mid-window
    ck = wire.decode(wire.encode({"ck": a.checkpoint()}))["ck"]
    a.advance(0.18)
    window(a, 9, npt)
    b = SPHService()
    b.setup(scene)
    b.restore(ck)
    b.advance(0.18)                                 # the restored window's data drive it
    window(b, 9, npt)
    pa, pb = a.particles(), b.particles()
    for f in ("x", "z", "u", "w", "pressure", "density"):
        assert np.array_equal(getattr(pa, f), getattr(pb, f)), f
    sa, sb = a.interface_state(), b.interface_state()
    assert [getattr(sa, f) for f in ("t", "eta", "eta_surface", "u_alpha", "mass_flux")] == \
        [getattr(sb, f) for f in ("t", "eta", "eta_surface", "u_alpha", "mass_flux")]
    da, db = a.diagnostics()["open_boundary"], b.diagnostics()["open_boundary"]
    for zone in ("inlet", "outlet"):
        assert da[zone]["total"] == db[zone]["total"] and da[zone]["level"] == db[zone]["level"]
        assert da[zone]["ledger"] == db[zone]["ledger"]
    assert da["inlet"]["total"]["to_fluid"] > 0 and da["inlet"]["total"]["to_buffer"] > 0

    taller = {**scene, "sph": {**scene["sph"], "z1": 0.2}}    # more profile points
    d = SPHService()
    d.setup(taller)
    before = d.particles().x.copy()
    with pytest.raises(ValueError, match="driving profile u has shape"):
        d.restore(ck)
    assert np.array_equal(d.particles().x, before)          # refused before any change

    wall_only = {**scene, "sph": {**scene["sph"], "left": "wall", "right": "wall"}}
    c = SPHService()
    c.setup(wall_only)
    with pytest.raises(ValueError, match="with an open boundary, this scene has none"):
        c.restore(ck)


def test_returned_u_alpha_is_the_fluids_not_the_driven_buffers():
    """The returned u_alpha is sampled 2 dr from the buffer face, within the kernel's reach
    of the driven buffer: only fluid particles count, so the velocity the wave model
    imposed on the buffer is not fed back to it as SPH's."""
    from components.sph.service import SPHService
    from components.sph.store import BUFFER
    from interfaces.particle_model import BoundaryData

    svc = SPHService()
    info = svc.setup(_open_tank_scene(H / 8))
    npt = info.boundary_x.size
    svc.impose_boundary(BoundaryData(t=np.array([0.0, 0.02]), eta=np.zeros(2),
                                     u=np.zeros((2, npt)), w=np.zeros((2, npt)),
                                     z_alpha_over_h=C.Z_ALPHA_OVER_H))
    svc.advance(0.02)
    st = svc.solver.store
    n = st.n_owned
    buffer = st.kind[:n] == BUFFER
    assert buffer.any()
    st["u"][:n][buffer] = 1.0                       # a buffer driven at 1 m/s, still fluid
    st["u"][:n][st.kind[:n] == 0] = 0.0
    _, _, ua = svc.solver.boundary.measure()
    assert ua == 0.0
