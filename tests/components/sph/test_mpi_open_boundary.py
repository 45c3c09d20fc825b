"""The open boundary on 2 MPI ranks: the inlet on the first rank, the absorbing outlet on
the last, the damping zone on both (the slab bounds stay inside
``open_boundary.config.rank_limits``).

Oracle: the serial service in this process, driven by the same windows. The ranks do the
serial arithmetic on their rows, so every count (created, deleted, each zone's counters)
is equal and positions, levels and the returned interface state agree to rounding.
A checkpoint taken mid-window restores on 2 ranks and continues bit-identically.
"""

from __future__ import annotations

import numpy as np
import pytest

from broker import wire
from broker.launcher import Launcher
from components.sph.mpi.support import unsupported
from components.sph.open_boundary.config import rank_limits
from components.sph.params import params_from_scene
from components.sph.service import SPHService
from interfaces.particle_model import BoundaryData

H = 0.2
DR = H / 8
Z_ALPHA_OVER_H = -0.531


def _scene(ranks: int, length: float = 1.0) -> dict:
    return {"scene": {"g": 9.81}, "bathymetry": {"points": [[-1.0, -H], [2.0, -H]]},
            "sph": {"x0": 0.0, "x1": length, "dr": DR, "c0": 14.0, "z1": 0.12,
                    "left": "open", "right": "outlet", "outlet_absorb_time": 0.5,
                    "damping_length": 0.2, "slip": "free-slip", "ranks": ranks,
                    "fluid": [{"box": [0.0, -H, length, 0.0]}]}}


def _window(svc, k: int, npt: int, t_end: float | None = None) -> None:
    """A wave entering through the inlet: 0.3 s period, 1 cm, 0.15 m/s."""
    t0, t1 = 0.02 * k, 0.02 * (k + 1)
    tt = np.array([t0, t1])
    u = 0.15 * np.sin(2 * np.pi * tt / 0.3)
    svc.impose_boundary(BoundaryData(t=tt, eta=0.01 * np.sin(2 * np.pi * tt / 0.3),
                                     u=np.repeat(u[:, None], npt, 1), w=np.zeros((2, npt)),
                                     z_alpha_over_h=Z_ALPHA_OVER_H))
    svc.advance(t1 if t_end is None else t_end)


def _by_id(p) -> dict[str, np.ndarray]:
    o = np.argsort(p.id)
    return {f: getattr(p, f)[o] for f in ("id", "x", "z", "u", "w", "pressure", "kind")}


def _state(svc) -> list[float]:
    s = svc.interface_state()
    return [float(getattr(s, f)) for f in ("t", "eta", "eta_surface", "u_alpha", "mass_flux")]


def test_open_boundary_on_two_ranks_as_on_one(start_two_ranks):
    serial = SPHService()
    npt = serial.setup(_scene(1)).boundary_x.size
    for k in range(12):
        _window(serial, k, npt)
    with Launcher() as launcher:
        sph = start_two_ranks(launcher)
        info = sph.setup(_scene(2))
        assert info.boundary_x.size == npt and info.interface_x == 0.0
        for k in range(12):
            _window(sph, k, npt)
        d, ds = sph.diagnostics(), serial.diagnostics()
        a, b = _by_id(serial.particles()), _by_id(sph.particles())
        got, want = _state(sph), _state(serial)
        sph.finalize()
    # the cut is where the limits allow, and both ranks hold a share of the flume
    lo, hi = rank_limits(params_from_scene(_scene(2)))
    assert lo < d["mpi"]["bounds"][0] < hi
    assert all(f > 100 for f, _ in d["mpi"]["owned_by_rank"])
    assert ds["created"] > 0 and ds["deleted"] > 0          # the boundary did act
    for key in ("created", "deleted", "n_fluid", "n_buffer", "n_wall"):
        assert d[key] == ds[key], key
    for zone in ("inlet", "outlet"):
        assert d["open_boundary"][zone]["total"] == ds["open_boundary"][zone]["total"], zone
        assert d["open_boundary"][zone]["level"] == pytest.approx(
            ds["open_boundary"][zone]["level"], abs=1e-12)
    assert d["mass"] == pytest.approx(ds["mass"], rel=1e-12)
    assert a["id"].size == b["id"].size
    # the particles made on each rank have their own ids; those of the set-up are shared
    n0 = int(min(a["id"][a["kind"] == 2].min(), b["id"][b["kind"] == 2].min()))
    ka, kb = a["id"] < n0, b["id"] < n0
    np.testing.assert_array_equal(a["id"][ka], b["id"][kb])
    for f in ("x", "z", "u", "w"):
        np.testing.assert_allclose(b[f][kb], a[f][ka], rtol=0, atol=1e-9, err_msg=f)
    assert np.unique(b["id"]).size == b["id"].size
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_checkpoint_through_the_open_boundary_restores_on_two_ranks(start_two_ranks):
    with Launcher() as launcher:
        sph = start_two_ranks(launcher)
        npt = sph.setup(_scene(2)).boundary_x.size
        for k in range(6):
            _window(sph, k, npt)
        _window(sph, 6, npt, t_end=0.13)                # mid-window
        ck = wire.decode(wire.encode({"ck": sph.checkpoint()}))["ck"]
        assert [z["name"] for z in ck["open_boundary"]["zones"]] == ["inlet", "outlet"]
        sph.advance(0.14)
        _window(sph, 7, npt)
        a, da, sa = sph.particles(), sph.diagnostics(), _state(sph)
        sph.finalize()
    with Launcher() as launcher:
        sph = start_two_ranks(launcher)
        sph.setup(_scene(2))
        nid = ck["mpi"]["next_ids"]
        for bad in ([nid[0], nid[0] + 2], [nid[0] - 2, nid[1]]):   # a class twice; an id reused
            with pytest.raises(Exception, match="mpi.next_ids"):
                sph.restore({**ck, "mpi": {**ck["mpi"], "next_ids": bad}})
        sph.restore(ck)
        sph.advance(0.14)                               # the restored window's data drive it
        _window(sph, 7, npt)
        b, db, sb = sph.particles(), sph.diagnostics(), _state(sph)
    for f in ("id", "x", "z", "u", "w", "pressure", "density", "kind"):
        np.testing.assert_array_equal(getattr(b, f), getattr(a, f), err_msg=f)
    assert sb == sa
    assert (db["created"], db["deleted"]) == (da["created"], da["deleted"])
    for zone in ("inlet", "outlet"):
        assert db["open_boundary"][zone]["total"] == da["open_boundary"][zone]["total"]
        assert db["open_boundary"][zone]["ledger"] == da["open_boundary"][zone]["ledger"]


def test_a_flume_too_short_to_cut_is_named():
    p = params_from_scene(_scene(2, length=0.4))
    lo, hi = rank_limits(p)
    assert lo >= hi
    bad = unsupported(p)
    assert len(bad) == 1 and "too short to cut" in bad[0] and "sph.x0..x1" in bad[0]
    assert unsupported(params_from_scene(_scene(2))) == []
