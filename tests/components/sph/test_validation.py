"""Validation cases against analytic solutions and measurements (oracles, not old output).

Default runs use coarse resolutions; the issue's resolutions are behind ``-m slow`` and
their measured values are recorded in docs/results/sph.md.
"""

import math

import numpy as np
import pytest

from components.sph.diagnostics import Probe
from components.sph.params import params_from_scene
from components.sph.solver import Solver
from validation.sph.cases import fit_shift, poiseuille_analytic, surge_front
from validation.sph.scenes import dam_break_scene, poiseuille_scene, tank_scene


def run_tank(n_depth: int, t_end: float = 2.0, H: float = 0.5):
    s = Solver(params_from_scene(tank_scene(H=H, n_depth=n_depth)))
    s.advance(t_end)
    st = s.store
    n = st.n_owned
    fl = st.kind[:n] == 0
    speed = np.hypot(st["u"][:n][fl], st["w"][:n][fl]) / math.sqrt(9.81 * H)
    xs = np.array([0.25, 0.5, 0.75])
    p_bed = Probe(s).pressure(xs, np.zeros(3)) / (1000.0 * 9.81 * H)
    return s, speed, p_bed, st["x"][:n][fl], st["z"][:n][fl]


def check_tank(s, speed, p_bed, x, z):
    print(f"\n[tank] dr=H/{round(0.5 / s.p.dr)} p_bed/(rho g H)={p_bed.round(5).tolist()} "
          f"p99={np.percentile(speed, 99):.5f} max={speed.max():.5f} sqrt(gH) "
          f"z_min={z.min():.5f} steps={s.step_count}")
    assert np.all(np.abs(p_bed - 1.0) < 0.02), p_bed
    assert np.percentile(speed, 99) < 0.01, np.percentile(speed, 99)
    assert speed.max() < 0.02, speed.max()
    # no penetration: every fluid centre stays inside the tank (bed z = 0, walls x = 0, 1)
    assert z.min() > 0.0 and x.min() > 0.0 and x.max() < 1.0
    assert s.guard.state["escaped"] == 0
    assert abs(s.fluid_mass() / s.mass0 - 1.0) < 1e-12


def test_hydrostatic_tank_coarse():
    """H = 0.5 m, dr = H/25, dummy walls, 2 s: the issue's criteria at half resolution."""
    check_tank(*run_tank(25))


@pytest.mark.slow
def test_hydrostatic_tank_issue_resolution():
    """H = 0.5 m, dr = H/50, dummy walls, 2 s."""
    check_tank(*run_tank(50))


def check_dam_break(n_width):
    Ts, Zs = surge_front(Solver(params_from_scene(dam_break_scene(1.0, n_width))), 2.6)
    fit = fit_shift(Ts, Zs)
    dT, err, lead = fit["dT"], fit["err_shifted"], fit["lead_unshifted"]
    print(f"\n[dam break] dr=L/{n_width} dT={dT:.3f} mean|err|={err:.4f} "
          f"unshifted lead={lead:+.4f}")
    print("[dam break curve] " + " ".join(f"{t:.2f}:{z:.4f}" for t, z in zip(Ts, Zs,
                                                                          strict=True)))
    assert err < 0.05, (dT, err)
    assert lead >= 0.0, lead  # unshifted, the front must not lag the measurements
    return dT, err, lead


def test_dam_break_coarse():
    """Martin & Moyce n^2 = 2 at dr = L/20: surge front within 5 % after a fitted shift.
    Not at the defaults (h/dr = 1.3, free-slip); the dam break at the defaults, through the
    impact, is test_usaw_dambreak.py::test_dam_break_impact_defaults."""
    check_dam_break(20)


@pytest.mark.slow
def test_dam_break_issue_resolution():
    """dr = L/50. Not at the defaults (h/dr = 1.3, free-slip)."""
    check_dam_break(50)


def run_poiseuille(n_across: int, h_over_dr: float, t_end: float):
    s = Solver(params_from_scene(poiseuille_scene(n_across, h_over_dr)))
    s.advance(t_end)
    st = s.store
    n = st.n_owned
    fl = st.kind[:n] == 0
    z, u = st["z"][:n][fl], st["u"][:n][fl]
    umax = 1e-4 * 1e-6 / (8 * 1e-6)
    err = np.abs(u - poiseuille_analytic(z, t_end)).max() / umax
    print(f"\n[poiseuille] n={n_across} h/dr={h_over_dr} t={t_end} max|u-u_a|/u_max={err:.5f}")
    return err


def test_poiseuille_steady_profile():
    """Laminar body-force flow, 20 particles across, h/dr = 1.5, t = 1 s (~10 decay times):
    velocity within 2 % of u_max of the analytic profile everywhere."""
    err = run_poiseuille(20, 1.5, 1.0)
    assert err < 0.02, err


def test_poiseuille_startup_transient():
    """The start-up (Morris et al. 1997 series) at t = 0.05 s, before steady state."""
    err = run_poiseuille(20, 1.5, 0.05)
    assert err < 0.02, err


def test_obstacle_and_sloped_bed_at_rest():
    """A block on a sloping bed: dummy particles fill the block's skin, the water at rest
    stays out of the solid, the free surface stays level (mass conservation)."""
    scene = tank_scene(H=0.5, n_depth=12)
    scene["bathymetry"]["points"] = [[-1.0, 0.0], [0.3, 0.0], [1.0, 0.1], [2.0, 0.1]]
    scene["obstacles"] = [{"polygon": [[0.15, 0.0], [0.3, 0.0], [0.3, 0.2], [0.15, 0.2]]}]
    s = Solver(params_from_scene(scene))
    st = s.store
    n = st.n
    wall = st.kind[:n] == 1
    inside = wall & (st["x"][:n] > 0.15) & (st["x"][:n] < 0.3) & (st["z"][:n] < 0.2) & (
        st["z"][:n] > 0.0)
    assert inside.sum() > 0 and not np.any((st.kind[:n] == 0) & (st["x"][:n] > 0.15) & (
        st["x"][:n] < 0.3) & (st["z"][:n] < 0.2))
    s.advance(0.3)
    assert s.guard.state["escaped"] == 0 and s.guard.state["ok"]
    eta = Probe(s).eta(np.array([0.1, 0.5, 0.9]))
    assert np.all(np.abs(eta - 0.5) < 0.5 * s.p.dr), eta


def test_dam_break_energy_budget():
    """Free-slip walls, alpha = 0.02: the total (kinetic + potential + Tait elastic) energy
    never grows and loses less than 3 % while the column converts 50 % of its potential
    energy into motion (measured: 1.8 % at t = 0.5 s, dr = L/15)."""
    from components.sph.diagnostics import energy

    s = Solver(params_from_scene(dam_break_scene(1.0, 15)))
    e0 = energy(s)
    prev = e0["total"]
    for t in np.arange(0.05, 0.501, 0.05):
        s.advance(float(t))
        e = energy(s)
        assert e["total"] <= prev * (1 + 1e-4), (t, e)
        prev = e["total"]
        assert e["mass"] == pytest.approx(e0["mass"], rel=1e-13)
    assert e["kinetic"] > 0.4 * e0["potential"]
    assert e["total"] > 0.97 * e0["total"]


def check_standing_wave(n_depth: int, amp_min: float):
    from validation.sph.cases import standing_wave

    r = standing_wave(n_depth)          # the scene default h/dr
    print(f"\n[standing wave] h/dr={r['h_over_dr']} n_depth={n_depth} omega/omega_th="
          f"{r['omega_ratio']:.4f} amplitude first/last period {r['amp_first']:.3f} "
          f"{r['amp_last']:.3f}")
    assert abs(r["omega_ratio"] - 1.0) < 0.015, r["omega_ratio"]
    assert 0.95 < r["amp_first"] < 1.05, r["amp_first"]
    assert r["amp_last"] > amp_min, r["amp_last"]


def test_standing_wave_frequency_coarse():
    """Gravest sloshing mode of a closed tank (h = 0.5 m, 1 m long, a/h = 0.02), linear
    theory omega^2 = g k tanh(kh): frequency within 1.5 %, amplitude after four periods
    above 0.75 of the start (artificial viscosity alone takes ~20 % here). Measured at the
    default h/dr = 2.0: +/-0.3 % and 0.84; at h/dr = 1.3 it was +4.2 % and 0.49."""
    check_standing_wave(12, 0.75)


@pytest.mark.slow
def test_standing_wave_frequency_h_over_25():
    check_standing_wave(25, 0.85)


def test_wave_damping_is_the_artificial_viscosity_and_no_slip_walls_add_to_it():
    """The sloshing mode's decay rate against linear viscous theory, 2 nu k^2 with the
    artificial term's nominal nu = alpha h c0 / 8 (validation/sph/wave_damping.py), dr =
    h/12, 5 periods, default h/dr and alpha: free-slip walls decay at 0.4-1.0 of it
    (measured 0.68 here, 0.65 at h/25: the term acts on approaching pairs only), no-slip
    walls at more than 1.8 times free-slip's (measured 2.4 here, 3.7 at h/25: the
    viscosity's boundary layer)."""
    from validation.sph.wave_damping import run

    free = run(12, 5.0, {})
    no_slip = run(12, 5.0, {"slip": "no-slip"})
    oracle = free["gamma_viscous_oracle"]
    print(f"\n[wave damping] gamma free-slip {free['gamma']:.4f}, no-slip "
          f"{no_slip['gamma']:.4f} 1/s; 2 nu k^2 = {oracle:.4f} 1/s")
    assert 0.4 * oracle < free["gamma"] < 1.0 * oracle
    assert no_slip["gamma"] > 1.8 * free["gamma"]
