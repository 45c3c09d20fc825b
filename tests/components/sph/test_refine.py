"""[[sph.refine]]: a zone of finer particles nested in the coarse solution.

Oracles: a still tank stays still and keeps its mass across the zone's boundary; a bore
(a wet dam break) carries water into the zone, whose mass must follow the coarse water
beyond x0 (the zone is held to the coarse particles' own crossings); the zone's surface
follows the coarse one at the boundary; a restart continues bit-identically; every
scene error names its key.
"""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from components.options import OptionsError
from components.sph.diagnostics import Probe
from components.sph.params import params_from_scene
from components.sph.refine.drive import fill_upwards, mass_past
from components.sph.refine.nested import ZONE_ID_OFFSET
from components.sph.service import SPHService
from validation.sph.scenes import dam_break_scene, tank_scene

ROOT = Path(__file__).resolve().parents[3]
H = 0.16                 # still water depth (m)
N_DEPTH = 8              # coarse particles over it (dr = 0.02 m; the zone's 0.01 m)
WIDTH = 1.2
X_ZONE = 0.8             # on a coarse lattice face (x0 + 40 dr)


def _scene(bore: bool, **sph) -> dict:
    sc = tank_scene(H=H, n_depth=N_DEPTH, width=WIDTH, h_over_dr=2.0, slip="free-slip",
                    z1=3 * H, c0=10 * math.sqrt(9.81 * 2 * H), **sph)
    sc["sph"].setdefault("refine", [{"x0": X_ZONE, "ratio": 2}])
    if bore:   # a column twice the depth over the left 0.3 m: a bore runs to the zone
        sc["sph"]["fluid"] = [{"box": [0.0, 0.0, WIDTH, H]}, {"box": [0.0, 0.0, 0.3, 2 * H]}]
    return sc


def _masses(svc) -> dict:
    return svc.diagnostics()["refine"]


@pytest.fixture(scope="module")
def bore():
    """The bore through the zone's boundary: its mass diagnostics every 0.05 s to 0.6 s
    (the front crosses x0 at ~0.3 s, hits the wall at ~0.45 s and comes back)."""
    svc = SPHService()
    svc.setup(_scene(bore=True))
    rows = []
    for t in np.arange(0.05, 0.6 + 1e-9, 0.05):
        svc.advance(float(t))
        d = _masses(svc)
        x = np.array([X_ZONE + 0.05])
        coarse_eta = float(Probe(svc.solver.coarse).eta(x)[0])
        rows.append({"t": float(t), **{k: d[k] for k in ("mass_zone", "mass_coarse",
                                                          "mass_coarse_smooth")},
                     "eta_zone": float(svc.sample_eta(x)[0]), "eta_coarse": coarse_eta})
    return svc, rows


def test_a_still_tank_stays_still_across_the_zone():
    svc = SPHService()
    info = svc.setup(_scene(bore=False))
    d0 = _masses(svc)
    assert d0["n_fluid"] == 40 * 16       # (1.2 - 0.8) m x 0.16 m at dr 0.01
    assert d0["mass_zone"] == pytest.approx(d0["mass_coarse"], rel=1e-6)
    svc.advance(0.25)
    d = _masses(svc)
    parts = svc.particles()
    zone = parts.id >= ZONE_ID_OFFSET
    assert np.all(parts.x[zone] >= X_ZONE) and np.all(parts.x[~zone] < X_ZONE)
    assert np.unique(parts.id).size == parts.id.size
    speed = np.hypot(parts.u, parts.w)
    # still water: the zone no faster than the coarse particles settle (measured 0.016
    # and 0.019 m/s at 0.25 s at 1 and 2 threads, against sqrt(g H) = 1.25 m/s)
    assert speed[zone].max() < 0.04 and speed[~zone].max() < 0.04
    eta = svc.sample_eta(np.array([0.4, X_ZONE + 0.1, 1.0, 1.15]))
    assert np.all(np.abs(eta - H) < 0.25 * 0.01), eta      # a quarter of the zone's dr
    assert abs(d["mass_zone"] / d["mass_coarse"] - 1) < 1e-4, d      # measured 7e-8
    assert d["created"] - d["deleted"] == 0 and info.n_particles == 60 * 8


def test_the_bore_carries_its_mass_into_the_zone(bore):
    _, rows = bore
    mz = np.array([r["mass_zone"] for r in rows])
    ms = np.array([r["mass_coarse_smooth"] for r in rows])
    mc = np.array([r["mass_coarse"] for r in rows])
    gained = mz.max() - mz[0]
    assert gained > 0.3 * mz[0], "the bore must bring a third of the zone's water or more"
    # held to the coarse crossings: measured within 0.61 % of the zone's water at every
    # sample, bit-identical at 1 and 2 threads;
    # what is left is the buffer's shortfall against a full lattice, which the ledger
    # counts as owed to the fluid. The sharp count within one coarse column of water
    # (0.16 m x 0.02 m x 1000 = 3.2 kg/m) besides (measured 1.2 kg/m)
    assert np.max(np.abs(mz / ms - 1)) < 0.015, np.round(mz / ms - 1, 4)
    assert np.max(np.abs(mz - mc)) < 0.015 * mz.max() + 3.2


def test_a_dry_zone_fills_with_the_surge_of_a_dam_break():
    """Martin & Moyce's column (0.2 m x 0.4 m, dr 0.02 m) in a tank 0.6 m long, the zone
    (dr 0.01 m) over its last 0.16 m: dry at the start, it takes the surge's water as the
    coarse particles cross into it (a thin fast layer the buffer's rows cannot carry at
    first: the zone's debt is driven in by ``nested.RELAX_WINDOWS``)."""
    sc = dam_break_scene(L=0.2, n_width=10, length=3.0, h_over_dr=2.0, c0=30.0, z1=1.2,
                         density_tolerance=0.25)       # the splash at the wall, both dr
    sc["sph"]["refine"] = [{"x0": 0.44}]
    svc = SPHService()
    svc.setup(sc)
    assert _masses(svc)["n_fluid"] == 0
    diffs = []
    for t in (0.2, 0.3, 0.4, 0.5, 0.6):
        svc.advance(t)
        d = _masses(svc)
        diffs.append(d["mass_zone"] - d["mass_coarse_smooth"])
    assert d["mass_zone"] > 40.0             # measured 48.6 kg/m of the column's 80 kg/m
    # within two coarse particles (0.8 kg/m); measured within 0.33 kg/m, the same bits
    # at 1 and 2 threads
    assert np.max(np.abs(diffs)) < 0.8, np.round(diffs, 3)
    assert d["mass_start_offset"] == 0.0 and d["mass_transfer_error"] == pytest.approx(
        diffs[-1], abs=1e-12)


def test_the_zone_surface_follows_the_coarse_one_at_its_boundary(bore):
    _, rows = bore
    ez = np.array([r["eta_zone"] for r in rows])
    ec = np.array([r["eta_coarse"] for r in rows])
    assert np.all(np.isfinite(ez)) and np.all(np.isfinite(ec))
    assert ez.max() > H + 0.3 * H                      # the bore passed
    # two coarse dr (measured 0.020 m at the bore's front)
    assert np.max(np.abs(ez - ec)) < 2 * 0.02, np.round(ez - ec, 4)


def test_a_restart_continues_bit_identically():
    a = SPHService()
    a.setup(_scene(bore=True))
    a.advance(0.3)
    state = a.checkpoint()
    a.advance(0.35)
    b = SPHService()
    b.setup(_scene(bore=True))
    b.restore(state)
    b.advance(0.35)
    pa, pb = a.particles(), b.particles()
    assert np.array_equal(pa.id, pb.id)
    assert np.array_equal(pa.x, pb.x) and np.array_equal(pa.u, pb.u)
    assert _masses(a)["mass_zone"] == _masses(b)["mass_zone"]


def test_a_checkpoint_must_match_the_zone():
    plain = SPHService()
    plain.setup(tank_scene(H=H, n_depth=N_DEPTH, width=WIDTH, h_over_dr=2.0,
                           slip="free-slip", z1=3 * H, c0=10 * math.sqrt(9.81 * 2 * H)))
    refined = SPHService()
    refined.setup(_scene(bore=False))
    with pytest.raises(ValueError, match=r"with a \[\[sph.refine\]\] zone, this scene has none"):
        plain.restore(refined.checkpoint())
    with pytest.raises(ValueError, match=r"without a \[\[sph.refine\]\] zone"):
        refined.restore(plain.checkpoint())
    bad = refined.checkpoint()
    bad["refine"]["zone"]["store"]["x"] = bad["refine"]["zone"]["store"]["x"][:-1]
    with pytest.raises(ValueError, match=r"refine.zone: store.x: shape"):
        refined.restore(bad)


@pytest.mark.parametrize(("sph", "message"), [
    ({"refine": [{"x0": 0.8}, {"x0": 1.0}]}, r"sph.refine: 2 zones; one zone"),
    ({"refine": [{"x0": 0.8}], "right": "outlet"}, r"sph.refine\[0\]: the zone ends at sph.x1"),
    ({"refine": [{"x0": 1.15}]}, r"sph.refine\[0\].x0 = 1.15: expected within"),
    ({"refine": [{"x0": 0.05}]}, r"sph.refine\[0\].x0 = 0.05: expected within"),
    ({"refine": [{"x0": 0.8, "ratio": 1}]}, r"sph.refine\[0\].ratio"),
    ({"refine": [{"x0": 0.8, "window": -1.0}]}, r"sph.refine\[0\].window"),
    ({"refine": [{"x1": 0.8}]}, r"sph.refine\[0\].x0: required"),
    ({"refine": [{"x0": 0.8}], "ranks": 2}, r"sph.refine with sph.ranks = 2"),
])
def test_each_bad_zone_is_an_error_naming_its_key(sph, message):
    sc = _scene(bore=False)
    sc["sph"].update(sph)
    with pytest.raises(OptionsError, match=message):
        params_from_scene(sc)


def test_the_zone_parameters_are_checked_as_its_own():
    sc = _scene(bore=False)
    sc["sph"]["refine"] = [{"x0": X_ZONE, "ratio": 2}]
    sc["sph"]["buffer_layers"] = 3      # 3 dr of the zone < its 2h = 4 zone dr
    with pytest.raises(OptionsError, match=r"sph.refine\[0\] \(its dr = 0.01 m\): "):
        params_from_scene(sc)


def test_fill_upwards_and_the_smooth_mass_count():
    v = np.array([np.nan, 1.0, np.nan, 2.0, np.nan, np.nan])
    assert fill_upwards(v).tolist() == [1.0, 1.0, 1.0, 2.0, 2.0, 2.0]
    assert fill_upwards(np.full(3, np.nan)).tolist() == [0.0, 0.0, 0.0]
    svc = SPHService()
    svc.setup(_scene(bore=False))
    coarse = svc.solver.coarse
    # the still lattice: particles at x0 +- dr/2 count 1 together, so the smooth count
    # is the sharp one
    sharp = _masses(svc)["mass_coarse"]
    assert mass_past(coarse, X_ZONE) == pytest.approx(sharp, rel=1e-12)
    assert mass_past(coarse, -1.0) == pytest.approx(coarse.fluid_mass(), rel=1e-12)


def test_a_refined_scene_runs_from_the_cli(tmp_path):
    out = tmp_path / "run"
    r = subprocess.run(
        [sys.executable, "-m", "wavecouple", "run", str(ROOT / "configs" / "hydrostatic_tank.toml"),
         "--out", str(out), "--set", "scene.duration=0.1", "--set", "sph.dr=0.05",
         "--set", "sph.refine=[{x0=0.5}]"],
        capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    import json

    d = json.loads((out / "summary.json").read_text())
    assert d["status"] == "completed"
    assert d["diagnostics"]["sph"]["refine"]["steps"] > 0
    import meshio

    m = meshio.read(sorted((out / "sph").glob("fluid_*.vtu"))[-1])
    x, h, ids = m.points[:, 0], m.point_data["h"], m.point_data["id"]
    zone = ids >= ZONE_ID_OFFSET
    assert zone.any() and (~zone).any() and np.all(x[zone] >= 0.5) and np.all(x[~zone] < 0.5)
    # each particle's smoothing length: h/dr 2.0 (the scene's default) x 0.05 m, the zone's
    # dr half of it
    assert np.allclose(h[~zone], 0.1) and np.allclose(h[zone], 0.05)


def test_a_zone_that_fails_says_so():
    from components.sph.guard import SPHInstabilityError

    svc = SPHService()
    svc.setup(_scene(bore=False))

    def unstable(t_end):
        raise SPHInstabilityError("SPH stopped at t=0.001 s: fluid density ...", "density")

    svc.solver.fine.advance = unstable
    with pytest.raises(SPHInstabilityError, match=r"^in the \[\[sph.refine\]\] zone \(x >= 0.8 m, "
                       r"dr = 0.01 m\): SPH stopped") as err:
        svc.advance(0.01)
    assert err.value.cause == "density"
