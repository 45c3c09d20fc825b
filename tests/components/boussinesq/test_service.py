"""The WaveModel service: four swappable models from a scene file, bad input, checkpoint,
the guard, the breaking indicator and the velocity profile."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path

import numpy as np
import pytest

from broker.launcher import Launcher
from components.boussinesq import BoussinesqService, SceneError, UnstableRun
from components.boussinesq.config import check_scene, read_settings
from components.boussinesq.diagnostics import Monitor
from components.boussinesq.profile import reconstruct
from components.boussinesq.simulation import build
from interfaces.wave_model import BoundaryState, WaveModelClient
from validation.boussinesq import oracles

SCENES = Path(__file__).parents[3] / "validation" / "boussinesq" / "scenes"
TARGET = "components.boussinesq:BoussinesqService"


def load(name: str) -> dict:
    return tomllib.loads((SCENES / name).read_text())


def _diff_keys(a: dict, b: dict, prefix: str = "") -> list[str]:
    out = []
    for k in sorted(set(a) | set(b)):
        va, vb = a.get(k), b.get(k)
        if isinstance(va, dict) and isinstance(vb, dict):
            out += _diff_keys(va, vb, f"{prefix}{k}.")
        elif va != vb:
            out.append(prefix + k)
    return out


@pytest.mark.parametrize("model", ["nwogu", "fnl", "nlsw", "linear"])
def test_four_models_swap_through_the_library_transport(model):
    base = load("flat_bottom_bsq.toml")
    scene = copy.deepcopy(base)
    scene["boussinesq"]["model"] = model
    assert _diff_keys(base, scene) == ([] if model == "nwogu" else ["boussinesq.model"])
    with Launcher() as launcher:
        wm = launcher.start(WaveModelClient, TARGET, name="wave", transport_name="library")
        info = wm.setup(scene)
        assert info.model == model and info.x.size == 250 and info.right == "coupled"
        rep = wm.advance(10.0)
        assert rep.t == pytest.approx(10.0) and rep.steps == 500
        f = wm.fields()
        assert np.all(np.isfinite(f.eta)) and np.all(np.isfinite(f.u))
        d = wm.diagnostics()
        g1 = np.array(d["gauges"]["eta"][0])
        assert g1.size == 501 and 0.08 < g1[-100:].max() - g1[-100:].min() < 0.16
        assert d["model"] == model and d["corrector"]["steps"] >= 500 or model == "linear"
        prof = wm.sample_profile(np.array([-3.0, -3.0]), np.array([-0.4, -0.1]))
        assert np.all(np.isfinite(prof.u)) and np.all(prof.depth == 0.5)


def test_nwogu_over_ipc_with_checkpoint_through_the_wire():
    """A real service process: the dict results (diagnostics, checkpoint) cross msgpack,
    and a restored state continues bit-identically."""
    scene = load("flat_bottom_bsq.toml")
    with Launcher() as launcher:
        a = launcher.start(WaveModelClient, TARGET, name="wave_a", transport_name="ipc")
        b = launcher.start(WaveModelClient, TARGET, name="wave_b", transport_name="ipc")
        a.setup(scene)
        b.setup(scene)
        a.advance(2.0)
        state = a.checkpoint()
        a.advance(4.0)
        b.restore(state)
        b.advance(4.0)
        np.testing.assert_array_equal(a.fields().eta, b.fields().eta)
        np.testing.assert_array_equal(a.fields().u, b.fields().u)
        assert a.diagnostics()["gauges"]["eta"] == b.diagnostics()["gauges"]["eta"]


def test_a_still_water_checkpoint_restores_into_a_model_that_has_seen_the_wave():
    """The implicit coupler rolls the wave model back to the window's start: a checkpoint
    taken before any wave (the breaking indicator's positions still none) restores into
    the same model after it stepped through a wave (positions set), and continues as the
    model that never left it."""
    scene = load("flat_bottom_bsq.toml")
    a, b = BoussinesqService(), BoussinesqService()
    a.setup(copy.deepcopy(scene))
    b.setup(copy.deepcopy(scene))
    state = a.checkpoint()                          # at t = 0: no step has seen a wave
    a.advance(1.0)
    assert a.diagnostics()["breaking"]["x_slope_max"] is not None
    a.restore(state)
    a.advance(1.0)
    b.advance(1.0)
    np.testing.assert_array_equal(a.fields().eta, b.fields().eta)
    assert a.diagnostics()["breaking"] == b.diagnostics()["breaking"]


def test_two_way_coupled_end_over_the_interface():
    scene = load("flat_bottom_bsq.toml")
    svc = BoussinesqService()
    svc.setup(scene)
    svc.advance(0.02)
    svc.impose_boundary(BoundaryState(side="right", kind="state", t=np.array([0.02, 0.04]),
                                      eta=np.array([0.001, 0.002]),
                                      u_alpha=np.array([0.0, 0.01])))
    svc.advance(0.04)
    f = svc.fields()
    assert f.eta[-1] == pytest.approx(0.002) and f.u[-1] == pytest.approx(0.01)
    with pytest.raises(ValueError, match="it is a sponge"):
        svc.impose_boundary(BoundaryState(side="left", kind="state", t=np.array([0.04]),
                                          eta=np.array([0.0]), u_alpha=np.array([0.0])))


def test_lifecycle_and_time_grid_errors():
    svc = BoussinesqService()
    with pytest.raises(RuntimeError, match="advance called before setup"):
        svc.advance(1.0)
    svc.setup(load("flat_bottom_bsq.toml"))
    with pytest.raises(ValueError, match="not ahead of the model on its time grid"):
        svc.advance(0.013)
    svc.finalize()
    with pytest.raises(RuntimeError, match="after finalize"):
        svc.fields()


def _bad(mutate) -> list[str]:
    scene = load("flat_bottom_bsq.toml")
    mutate(scene)
    with pytest.raises(SceneError) as e:
        build(read_settings(scene))
    assert isinstance(e.value, ValueError)
    return e.value.problems


def test_bad_input_gives_clear_errors():
    p = _bad(lambda s: s["bathymetry"].update(points=[[-10.0, -0.5], [0.0, 0.1]]))
    assert any("negative or zero still-water depth" in m and "x = 0" in m for m in p)
    p = _bad(lambda s: s["boussinesq"].update(dt=0.05))
    assert any("boussinesq.dt = 0.05" in m and "stability limit" in m and "use dt <=" in m
               for m in p)
    p = _bad(lambda s: s["boussinesq"].update(nx=40))
    assert any("grid too coarse" in m and "points per wavelength" in m for m in p)
    p = _bad(lambda s: s["boussinesq"].update(model="boussinesq9"))
    assert any("boussinesq.model = 'boussinesq9': Input should be" in m and "nwogu" in m
               for m in p)
    p = _bad(lambda s: s["boussinesq"].update(ncells=3, left="open", nx=15))
    assert any("unknown key 'boussinesq.ncells'" in m and "docs/scenes.md" in m for m in p)
    assert any("boussinesq.left = 'open': Input should be 'wall', 'sponge' or 'coupled'" in m
               for m in p)
    assert any("boussinesq.nx = 15: Input should be greater than or equal to 16" in m
               for m in p)
    p = _bad(lambda s: s["waves"].update(x=-9.0))
    assert any("inside the left sponge" in m for m in p)
    p = _bad(lambda s: (s["boussinesq"].update(model="linear", left="wall")))
    assert any("no reflecting walls" in m for m in p)


def test_printed_case_a_is_flagged():
    """kh = 5.59 and H/L = 0.214: check_scene warns of both; the run reports breaking or
    the guard stops it naming breaking."""
    scene = load("case_a_printed.toml")
    msgs = check_scene(scene)
    assert any("beyond Nwogu's range" in m for m in msgs)
    assert any("Miche limit" in m for m in msgs)
    svc = BoussinesqService()
    svc.setup(scene)
    try:
        svc.advance(20.0)
    except UnstableRun as e:
        assert "breaking" in str(e)
        assert svc.diagnostics()["guard"].startswith("stopped: wave model stopped at t =")
    assert svc.diagnostics()["breaking"]["detected"]


def test_breaking_indicator_on_a_slope():
    """A solitary wave (a/h = 0.3) shoaling on a 1:20 slope: the indicator fires on the
    slope, landward of the toe, before the guard (if ever) stops the run."""
    scene = {"scene": {"g": 9.81},
             "bathymetry": {"points": [[0.0, -1.0], [20.0, -1.0], [37.0, -0.15]]},
             "waves": {"kind": "solitary", "height": 0.3, "x": 10.0},
             "boussinesq": {"model": "nwogu", "x0": 0.0, "x1": 37.0, "nx": 741, "dt": 0.01,
                            "left": "sponge", "right": "wall", "sponge": {"left": 3.0}}}
    sim = build(read_settings(scene))
    try:
        sim.advance(8.0)
    except UnstableRun as e:
        assert "breaking" in e.cause
    b = sim.diagnostics()["breaking"]
    assert b["detected"] and b["first_x"] > 20.0 and b["first_t"] > 0.5


def test_guard_names_time_position_and_cause():
    settings = read_settings(load("flat_bottom_bsq.toml"))
    x, h = settings.grid.x, settings.grid.h
    mon = Monitor(settings, x, h, True, settings.dt)
    eta, u, E = np.zeros(x.size), np.zeros(x.size), np.zeros(x.size)
    eta[100] = np.nan
    with pytest.raises(UnstableRun, match=r"t = 3.5 s, x = -5.9\d* m: non-finite"):
        mon.after_step(3.5, eta, u, E, 1)
    eta[100] = 0.0
    eta[40] = 1.2                               # |eta| > 2 h
    with pytest.raises(UnstableRun, match="runaway amplitude"):
        mon.after_step(3.5, eta, u, E, 1)
    eta[40] = 0.0
    u[10] = 3.0                                 # Doppler-shifted spectral radius > limit
    with pytest.raises(UnstableRun, match="CFL violation.*reduce it"):
        mon.after_step(3.5, eta, u, E, 1)


def test_profile_formula_with_slope_terms():
    """reconstruct() against Algorithm 2 step 6 evaluated with exact derivatives of a
    smooth u_alpha over a sloping bed (h = 0.6 - 0.03 x)."""
    scene = {"scene": {"g": 9.81}, "bathymetry": {"points": [[0.0, -0.6], [10.0, -0.3]]},
             "boussinesq": {"x0": 0.0, "x1": 10.0, "nx": 401, "dt": 0.005,
                            "left": "coupled", "right": "coupled"}}
    s = read_settings(scene)
    x = s.grid.x
    k = 1.3
    ua = 0.1 * np.sin(k * x)
    xq = np.array([2.13, 5.0, 7.77, 7.77])
    zq = np.array([-0.3, -0.1, -0.2, 0.02])
    _, hq, uq, wq = reconstruct(s.grid, s.bathymetry, np.zeros_like(x), ua, xq, zq, True)
    h, hx = 0.6 - 0.03 * xq, -0.03
    za, zax = -0.531 * h, -0.531 * hx
    u0 = 0.1 * np.sin(k * xq)
    ux = 0.1 * k * np.cos(k * xq)
    uxx = -0.1 * k**2 * np.sin(k * xq)
    hux = hx * u0 + h * ux
    huxx = 2 * hx * ux + h * uxx
    u_ref = u0 + zax * hux + (za - zq) * huxx + za * zax * ux + 0.5 * (za**2 - zq**2) * uxx
    w_ref = -(h + zq) * ux - u0 * hx
    np.testing.assert_allclose(hq, h, rtol=1e-12)
    np.testing.assert_allclose(uq, u_ref, atol=2e-6)
    np.testing.assert_allclose(wq, w_ref, atol=2e-6)


def test_nwogu_profile_matches_airy_kinematics():
    """For a small regular wave (kh = 1.53) the reconstructed u(z) and w(z), as first-harmonic
    amplitudes relative to eta's, match Nwogu's linear theory (quadratic u, linear w) within
    2 %, and Airy's omega cosh k(z+h)/sinh kh within 7 % (the quadratic profile's own error:
    -5.8 % at the bed for kh = 1.53). (w of Algorithm 2 is linear in z where Airy's is a
    sinh: +19 % at z = -0.3 m, -12 % at the surface; it is checked against Nwogu only.)"""
    from validation.boussinesq.cases import harmonic

    scene = load("flat_bottom_bsq.toml")
    scene["waves"]["height"] = 0.004
    scene["boussinesq"].update(right="sponge", sponge={"left": 2.5, "right": 2.5})
    svc = BoussinesqService()
    svc.setup(scene)
    T, h = 1.2, 0.5
    om = 2 * np.pi / T
    zq = np.array([-0.45, -0.3, -0.15, 0.0])
    xq = np.full(zq.size, -4.0)
    svc.advance(12.0)
    ts, rows = [], []
    for i in range(1, 121):
        svc.advance(12.0 + i * 0.02)
        p = svc.sample_profile(xq, zq)
        ts.append(12.0 + i * 0.02)
        rows.append(np.concatenate([[p.eta[0]], p.u, p.w]))
    Z = harmonic(np.array(ts), np.array(rows), om)
    eta_a, u_a, w_a = Z[0], Z[1:1 + zq.size], Z[1 + zq.size:]
    nu, nw = oracles.nwogu_kinematics(om, h, zq)
    np.testing.assert_allclose(np.abs(u_a / eta_a), nu, rtol=0.02)
    np.testing.assert_allclose(np.abs(w_a / eta_a)[1:], nw[1:], rtol=0.02)
    k = oracles.airy_k(om, h)
    tu = om * np.cosh(k * (zq + h)) / np.sinh(k * h)
    np.testing.assert_allclose(np.abs(u_a / eta_a), tu, rtol=0.07)


def test_profile_outside_the_domain_is_refused():
    svc = BoussinesqService()
    svc.setup(load("flat_bottom_bsq.toml"))
    with pytest.raises(ValueError, match="outside the wave model's domain"):
        svc.sample_profile(np.array([0.5]), np.array([-0.2]))
    p = svc.sample_profile(np.array([0.0]), np.array([-0.2]))     # the end itself is fine
    assert np.isfinite(p.u[0])
