"""USAW dam break (Martin & Moyce 1952, n^2 = 2) through the core solver.

Oracle: the measured surge front Z = x/L against T = t sqrt(2g/L) (data/dam_break), with
one fitted gate-opening delay 0 <= dT <= 0.3 (the experiment's front lags free-slip
solutions by 10-20 %: data/dam_break/SOURCE.md); mean relative error over
T <= 2.3 below 5 %, and unshifted the front must not lag the data. Free-slip USAW walls
(no wall shear), default energy-balanced continuity wall term.

``test_usaw_dam_break_coarse`` and ``..._issue_resolution`` do not run at the defaults
(h/dr = 1.3, free-slip); the ``*_defaults`` tests do (h/dr = 2.0, no-slip, artificial
viscosity alpha = 0.02, delta-SPH 0.1, cfl 0.25, which USAW caps at 0.2 for its wall
mode: every [sph] key not set by the scene).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest

from components.data import data_file
from components.sph.guard import SPHInstabilityError
from components.sph.params import params_from_scene
from components.sph.solver import Solver
from validation.sph.cases import fit_shift, surge_front
from validation.sph.scenes import dam_break_scene

# measured surge front, data/dam_break/SOURCE.md; read by each test, so a missing file fails it
MM = ("dam_break", "martin_moyce_1952.csv")


def scene(n_width: int) -> dict:
    """The core's dam break (validation/sph/scenes.py: L = 1, a 6 L tank, h/dr = 1.3,
    free-slip) with USAW walls."""
    return dam_break_scene(1.0, n_width, walls="usaw")


def front(n_width: int, T_end: float = 2.6) -> tuple[np.ndarray, np.ndarray, Solver]:
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        s = Solver(params_from_scene(scene(n_width)))
        Ts, Zs = surge_front(s, T_end)
    finally:
        numba.set_num_threads(threads)
    return Ts, Zs, s


def compare(Ts: np.ndarray, Zs: np.ndarray) -> tuple[float, float, float]:
    """(dT, mean relative error after the shift dT, unshifted lead): validation's fit."""
    fit = fit_shift(Ts, Zs)
    return fit["dT"], fit["err_shifted"], fit["lead_unshifted"]


def check_usaw_front(n_width: int) -> Solver:
    """Front within 5 % of Martin & Moyce (one fitted delay), not lagging it, no particle
    through a wall; returns the solver at the end."""
    Ts, Zs, s = front(n_width)
    dT, err, lead = compare(Ts, Zs)
    print(f"\n[usaw dam break] dr=L/{n_width} dT={dT:.3f} mean|err|={err:.4f} "
          f"lead={lead:+.4f}")
    assert err < 0.05, (dT, err)
    assert lead >= 0.0, lead
    assert s.guard.state["escaped"] == 0
    return s


def test_usaw_dam_break_coarse() -> None:
    st = check_usaw_front(20).store
    n = st.n_owned
    assert st["z"][:n][st.kind[:n] == 0].min() > 0.0


@pytest.mark.slow
def test_usaw_dam_break_issue_resolution() -> None:
    check_usaw_front(50)


def defaults_scene(walls: str, n_width: int) -> dict:
    """The dam break with every [sph] option at its default except the case itself
    (domain, resolution, c0, wall model, initial water)."""
    sc = scene(n_width)
    sph = sc["sph"]
    for key in ("h_over_dr", "slip", "viscosity", "alpha"):
        del sph[key]
    sph["walls"] = walls
    return sc


def run_defaults(walls: str, n_width: int, T_end: float):
    """(T, front, rho range, solver) sampled every 0.05 in T up to T_end."""
    s = Solver(params_from_scene(defaults_scene(walls, n_width)))
    assert s.p.h_over_dr == 2.0 and s.p.alpha == 0.02  # the defaults under test
    rho = [1.0, 1.0]                                     # the range of rho / rho0

    def density_range(T: float, st, fl: np.ndarray) -> None:
        r = st["rho"][:st.n_owned][fl] / s.p.rho0
        rho[:] = min(rho[0], float(r.min())), max(rho[1], float(r.max()))

    Ts, Zs = surge_front(s, T_end, each=density_range)
    return Ts, Zs, tuple(rho), s


def check_surge_defaults(walls: str, n_width: int) -> None:
    """Front within 5 % of Martin & Moyce to T = 3.0 (one fitted delay), not lagging it,
    density inside 1 +- 0.05 (the guard stops at 0.1), no particle through a wall."""
    Ts, Zs, (lo, hi), s = run_defaults(walls, n_width, 3.0)
    dT, err, lead = compare(Ts, Zs)
    print(f"\n[{walls} dam break, defaults] L/{n_width} dT={dT:.3f} mean|err|={err:.4f} "
          f"lead={lead:+.4f} rho {lo:.4f}..{hi:.4f}")
    assert err < 0.05, (dT, err)
    assert lead >= 0.0, lead
    assert 0.95 < lo and hi < 1.05, (lo, hi)
    assert s.guard.state["escaped"] == 0


@pytest.mark.parametrize("walls", ["dummy", "usaw"])
def test_dam_break_surge_defaults(walls: str) -> None:
    """Runs at the defaults (h/dr = 2.0, no-slip, alpha = 0.02): L/20, collapse and surge
    to T = 3.0 (front at ~3.8 L of the 6 L tank)."""
    check_surge_defaults(walls, 20)


@pytest.mark.slow
@pytest.mark.parametrize("walls", ["dummy", "usaw"])
def test_dam_break_surge_defaults_fine(walls: str) -> None:
    """Runs at the defaults (h/dr = 2.0): the surge test at L/50."""
    check_surge_defaults(walls, 50)


# Impact on the far wall. c0 = 20 sqrt(g H) (H = 2 L): Mach <= 0.1 at the surge speed
# 2 sqrt(g H), the rule of the density guard. At the surge tests' 10 sqrt(g H) the front
# hits the wall at Mach ~0.17, and the water-hammer compression rho0 c0 v of the impact
# (|d rho| / rho0 = v / c0) leaves the guard's 1 +- 0.1 band: dummy walls stop there at
# T = 4.48 (docs/results/sph_usaw.md section 6e).
IMPACT_C0 = 20 * math.sqrt(9.81 * 2.0)


def run_impact(walls: str, n_width: int, T_end: float):
    """(T, front, rho range, highest fluid at the far wall, solver) every 0.05 in T."""
    sc = defaults_scene(walls, n_width)
    sc["sph"]["c0"] = IMPACT_C0
    s = Solver(params_from_scene(sc))
    assert s.p.h_over_dr == 2.0 and s.p.alpha == 0.02 and s.p.slip == "no-slip"
    assert s.p.density_tolerance == 0.1
    m = {"lo": 1.0, "hi": 1.0, "runup": 0.0, "pen": -1.0}

    def measure(T: float, st, fl: np.ndarray) -> None:
        n = st.n_owned
        x, z = st["x"][:n][fl], st["z"][:n][fl]
        r = st["rho"][:n][fl] / s.p.rho0
        m["lo"], m["hi"] = min(m["lo"], float(r.min())), max(m["hi"], float(r.max()))
        # a centre behind a wall line
        m["pen"] = max(m["pen"], -x.min(), x.max() - 6.0, -z.min())
        near = x > 5.5
        m["runup"] = max(m["runup"], float(z[near].max()) if near.any() else 0.0)

    Ts, Zs = surge_front(s, T_end, each=measure)
    return Ts, Zs, (m["lo"], m["hi"]), m["runup"], m["pen"] / s.p.dr, s


def check_impact(walls: str, n_width: int, T_end: float, runup_min: float) -> None:
    Ts, Zs, (lo, hi), runup, pen, s = run_impact(walls, n_width, T_end)
    dT, err, lead = compare(Ts, Zs)
    mm = np.loadtxt(data_file(*MM), delimiter=",", skiprows=1)
    pre = mm[mm[:, 1] <= 5.0]  # the measured front up to 5 L (the wall is at 6 L)
    err_pre = float(np.mean(np.abs(np.interp(pre[:, 0] - dT, Ts, Zs) - pre[:, 1])
                            / pre[:, 1]))
    T_hit = float(Ts[np.argmax(Zs >= 6.0 - 0.5 * s.p.dr)])
    mass = s.fluid_mass() / s.mass0 - 1.0
    print(f"\n[{walls} dam break impact, defaults] L/{n_width} dT={dT:.3f} "
          f"err(T<=2.3)={err:.4f} err(Z<=5)={err_pre:.4f} lead={lead:+.4f} "
          f"T_hit={T_hit:.2f} run-up={runup:.3f} L penetration={pen:+.3f} dr "
          f"rho {lo:.4f}..{hi:.4f} mass {mass:+.1e}")
    assert err < 0.05, (dT, err)
    assert lead >= 0.0, lead
    assert err_pre < 0.08, err_pre
    assert 4.0 <= T_hit <= 4.9, T_hit  # the front reaches the far wall
    assert runup > runup_min, runup  # and runs up it
    assert 0.93 < lo and hi < 1.08, (lo, hi)  # the guard stops at 1 +- 0.1
    assert s.guard.state["escaped"] == 0
    # the guard's penetration criterion, sampled every 0.05 in T (USAW centres reach
    # ~0.2 dr behind a wall line in the impact, dummy ones stay in front of it)
    assert pen < 0.5, pen
    assert abs(mass) < 1e-12, mass


# (wall model, T_end, least run-up at the far wall in L): the surge arrives < 0.25 L deep;
# USAW runs ahead (the far wall at T ~ 4.15 against ~4.7 for no-slip dummy walls) and its
# run-up sheet stops the run at T = 4.43 at L/16 (5.24 at L/20, test below), so its test
# ends at T = 4.35, the sheet ~0.35 L up the wall.
IMPACT_CASES = [("dummy", 5.0, 0.4), ("usaw", 4.35, 0.3)]


@pytest.mark.parametrize(("walls", "T_end", "runup_min"), IMPACT_CASES)
def test_dam_break_impact_defaults(walls: str, T_end: float, runup_min: float) -> None:
    """Runs at the defaults (h/dr = 2.0, no-slip, alpha = 0.02, delta 0.1, cfl 0.25, the
    density guard at 0.1): L/16, through the impact on the far wall to the water running
    up it. Front within 5 % of Martin & Moyce over T <= 2.3 and 8 % up to Z = 5 (one
    fitted delay), density inside 0.93..1.08, no centre dr/2 behind a wall, mass exact."""
    check_impact(walls, 16, T_end, runup_min)


IMPACT_FINE = [IMPACT_CASES[0], pytest.param(
    *IMPACT_CASES[1], marks=pytest.mark.xfail(
        raises=SPHInstabilityError, strict=True,
        reason="USAW at L/32 leaves the density band at T = 4.00, before the impact, at a "
               "front-tip particle (docs/results/sph_usaw.md section 6e)"))]


@pytest.mark.slow
@pytest.mark.parametrize(("walls", "T_end", "runup_min"), IMPACT_FINE)
def test_dam_break_impact_defaults_fine(walls: str, T_end: float, runup_min: float) -> None:
    """Runs at the defaults: the impact test at L/32."""
    check_impact(walls, 32, T_end, runup_min)


@pytest.mark.slow
@pytest.mark.xfail(raises=SPHInstabilityError, strict=True,
                   reason="USAW thin run-up sheet on the far wall leaves the density band "
                          "(T = 4.43 at L/16): the wall terms assume the whole wall inside "
                          "the kernel is wet (docs/results/sph_usaw.md section 6e)")
def test_dam_break_impact_runup_usaw() -> None:
    """Runs at the defaults: USAW through the run-up to T = 5.0 at L/16 (dummy walls do)."""
    check_impact("usaw", 16, 5.0, 0.4)
