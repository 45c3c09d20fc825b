"""Figures for docs/results/sph_usaw.md: ``python -m validation.sph.usaw.report [which]``.

* ``gamma``  -> docs/figures/sph_usaw_gamma.png: gamma and h |grad gamma| near a flat wall
  and on the bisector of 90 / 270 deg corners (closed form, the tabulated values of
  tests/components/sph/test_usaw_gamma.py, dblquad).
* ``loglaw`` -> docs/figures/sph_usaw_loglaw.png: k-epsilon open-channel column, u+ (y+)
  against the log law, and k / k_eq.
* ``tank``   -> docs/figures/sph_usaw_tank.png: USAW hydrostatic tank (H = 0.5 m,
  dr = H/25 and H/50, 2 s): bed pressure in time, pressure against depth, speeds.
* ``balance`` (no figure): net vertical acceleration per row at t = 0, dummy vs USAW.
* ``energy`` (no figure): total energy change of the H/25 tank in time, dummy vs USAW.
* ``cwall`` (no figure): the tank with Ferrand's consistent wall term (usaw_cwall = 1).

Each prints the numbers it plots, so the docs quote the command's own output.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from validation.figures import FIGURE_DIR, pyplot, save


def fig_gamma() -> None:
    from scipy import integrate

    from components.sph.usaw.geometry import Polyline, build_geometry
    from components.sph.usaw.walls import UsawWalls

    h = 0.1
    dr = h / 1.5
    flat = UsawWalls(build_geometry([Polyline(np.array([[-1.0, 0.0], [1.0, 0.0]]))], dr), h,
                     400)
    d = np.linspace(0.0, 2.2, 221) * h
    x = np.zeros_like(d)
    gam = np.zeros_like(d)
    flat.init_gamma(x, d, d.size, gam)
    flat.update_pairs(x, d, d.size)
    hg = h * np.hypot(flat.pairs.ggx[: d.size], flat.pairs.ggz[: d.size])
    ref = np.array([(0.0, 0.5, 0.74272), (0.5, 0.82350, 0.48373), (1.0, 0.97149, 0.13633),
                    (1.5, 0.99913, 0.00907), (2.0, 1.0, 0.0)])
    corners = {90: [[0.0, 1.0], [0.0, 0.0], [1.0, 0.0]], 270: [[-1.0, 0.0], [0.0, 0.0],
                                                              [0.0, -1.0]]}
    cref = {90: [(0.25, 0.46085), (0.5, 0.67730), (1.0, 0.94335)],
            270: [(0.25, 0.89692), (0.5, 0.96969), (1.0, 0.99963)]}
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    ax[0].plot(d / h, gam, "k-", label=r"$\gamma$ closed form")
    ax[0].plot(d / h, hg, "b-", label=r"$h|\nabla\gamma|$ closed form")
    ax[0].plot(ref[:, 0], ref[:, 1], "ko", mfc="none", ms=8, label="tabulated")
    ax[0].plot(ref[:, 0], ref[:, 2], "bo", mfc="none", ms=8)
    ax[0].set_xlabel("d / h")
    ax[0].set_title("flat wall (Wendland C2)")
    ax[0].legend()
    print("flat wall: d/h, gamma, h|grad gamma|  (closed form)")
    for dd, g_ref, hg_ref in ref:
        i = int(round(dd * 100))
        print(f"  {dd:.1f}  {gam[i]:.5f} (ref {g_ref:.5f})  {hg[i]:.5f} (ref {hg_ref:.5f})")
    for deg, col in ((90, "r"), (270, "g")):
        w = UsawWalls(build_geometry([Polyline(np.array(corners[deg], dtype=float))], dr), h,
                      400)
        s = np.linspace(0.0, 1.6, 161) * h
        gs = np.zeros_like(s)
        w.init_gamma(s.copy(), s.copy(), s.size, gs)
        ax[1].plot(s / h, gs, col + "-", label=f"{deg} deg fluid, closed form")
        pts = np.array(cref[deg])
        ax[1].plot(pts[:, 0], pts[:, 1], col + "o", mfc="none", ms=8, label="tabulated")
        qs = []
        for t in (0.1, 0.4, 0.7, 1.2):
            qs.append((t, _quad_corner(deg, t * h, h, integrate)))
        q = np.array(qs)
        ax[1].plot(q[:, 0], q[:, 1], col + "x", ms=8, label="dblquad")
        print(f"corner {deg}: vertex gamma {gs[0]:.5f}; bisector d/h, gamma, dblquad:")
        for t, qv in qs:
            i = int(round(t * 100))
            print(f"  {t:.2f}  {gs[i]:.6f}  {qv:.6f}")
    ax[1].set_xlabel("distance along each axis d / h (point (d, d))")
    ax[1].set_ylabel(r"$\gamma$")
    ax[1].set_title("corner bisector")
    ax[1].legend(fontsize=8)
    save(fig, FIGURE_DIR / "sph_usaw_gamma.png")


def _quad_corner(deg: int, d: float, h: float, integrate) -> float:
    from components.sph.kernel import w_of_r

    def wk(zz: float, xx: float) -> float:
        return w_of_r(math.hypot(xx - d, zz - d), h)

    R = 2 * h
    if deg == 90:
        a, _ = integrate.dblquad(wk, d - R, 0.0, d - R, d + R, epsabs=1e-11)
        b, _ = integrate.dblquad(wk, 0.0, d + R, d - R, 0.0, epsabs=1e-11)
        return 1.0 - a - b
    a, _ = integrate.dblquad(wk, d - R, 0.0, d - R, 0.0, epsabs=1e-11)
    return 1.0 - a


def fig_loglaw() -> None:
    import numba

    from validation.sph.kepsilon_column import Column

    numba.set_num_threads(1)
    c = Column(depth=0.1, rows=40, ustar=0.02, nu=1e-6)
    R, us = c.rows, c.ustar_ref
    c.set_rows(np.full(R, 0.4), np.full(R, us * us / 0.3), np.full(R, us**3 / (0.41 * 0.05)))
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for t_end, sty in ((10.0, ":"), (50.0, "--"), (150.0, "-")):
        c.run(t_end)
        z, u, k, _, _ = c.profile()
        yp = z * us / c.nu
        ax[0].semilogx(yp, u / us, "k" + sty, label=f"SPH k-eps, t = {t_end:g} s")
        keq = us * us * (1 - z / c.depth) / 0.3
        ax[1].plot(k / keq, z / c.depth, "k" + sty, label=f"t = {t_end:g} s")
        sel = (yp >= 20) & (z <= 0.2 * c.depth)
        dev = u[sel] / us - (np.log(yp[sel]) / 0.41 + 5.2)
        print(f"t = {t_end:5.0f} s: u*_bed/u*_ref = {c.bed_ustar() / us:.4f}, "
              f"max |u+ - log law| (y+ >= 20, y <= 0.2 H) = {np.abs(dev).max():.3f}, "
              f"clips = {c.clips}")
    yy = np.logspace(np.log10(10), np.log10(2000), 50)
    ax[0].semilogx(yy, np.log(yy) / 0.41 + 5.2, "r-", lw=1, label=r"$\ln(y^+)/0.41 + 5.2$")
    ax[0].axvline(0.2 * c.depth * us / c.nu, color="gray", lw=0.5)
    ax[0].set_xlabel("$y^+$")
    ax[0].set_ylabel("$u^+$")
    ax[0].legend(fontsize=8)
    ax[0].set_title(r"open channel, $u_* = 0.02$ m/s, H = 0.1 m, 40 rows")
    ax[1].set_xlabel(r"$k / k_{eq}$,  $k_{eq} = u_*^2 (1 - z/H) / \sqrt{C_\mu}$")
    ax[1].set_ylabel("z / H")
    ax[1].set_xlim(0.0, 3.0)  # k_eq -> 0 at the free surface, where k/k_eq grows to ~20
    ax[1].axvline(1.0, color="r", lw=0.5)
    ax[1].legend(fontsize=8)
    save(fig, FIGURE_DIR / "sph_usaw_loglaw.png")


def bed_pressure(s) -> np.ndarray:
    """USAW wall pressure (vertex values) on the bed z = 0 at x = 0.25, 0.5, 0.75, in Pa."""
    st = s.store
    n = st.n_owned
    v = (st.kind[:n] == 1) & (np.abs(st["z"][:n]) < 1e-9)
    xv, pv = st["x"][:n][v], st["p"][:n][v]
    o = np.argsort(xv)
    return np.interp([0.25, 0.5, 0.75], xv[o], pv[o])


def run_tank(n_depth: int, t_end: float = 2.0, H: float = 0.5, sample: float = 0.01,
             cwall: float | None = None) -> dict:
    """USAW hydrostatic tank: bed pressure / (rho g H) every ``sample`` s, final speeds
    / sqrt(g H), final positions and max |gamma_ODE - gamma_exact| over the fluid.
    ``cwall``: the continuity wall-term weight (sph.usaw_continuity_wall; None: its
    default)."""
    import numba

    from components.sph.params import params_from_scene
    from components.sph.solver import Solver
    from components.sph.usaw.walls import UsawWalls

    threads = numba.get_num_threads()
    numba.set_num_threads(1)  # a few thousand particles: threads only add overhead here
    scene = tank_scene_usaw(H, n_depth)
    if cwall is not None:
        scene["sph"]["usaw_continuity_wall"] = float(cwall)
    try:
        s = Solver(params_from_scene(scene))
        ts, pb = [], []
        t = 0.0
        while t < t_end - 1e-9:
            t = min(t + sample, t_end)
            s.advance(t)
            ts.append(t)
            pb.append(bed_pressure(s) / (1000.0 * 9.81 * H))
    finally:
        numba.set_num_threads(threads)
    st = s.store
    n = st.n_owned
    fl = st.kind[:n] == 0
    x, z = st["x"][:n][fl].copy(), st["z"][:n][fl].copy()
    walls = UsawWalls(st.usaw_geometry, s.p.h, x.size)
    exact = np.zeros(x.size)
    walls.init_gamma(x, z, x.size, exact)
    return {"solver": s, "t": np.array(ts), "p_bed": np.array(pb), "x": x, "z": z,
            "p": st["p"][:n][fl].copy(),
            "speed": np.hypot(st["u"][:n][fl], st["w"][:n][fl]) / math.sqrt(9.81 * H),
            "gamma_err": float(np.abs(st["gamma"][:n][fl] - exact).max())}


def summary(nd: int, r: dict) -> str:
    late = r["t"] > 1.5 - 1e-9
    sp = r["speed"]
    return (f"H/{nd}: bed p/(rho g H) at x = 0.25, 0.5, 0.75 at t = 2 s: "
            f"{np.round(r['p_bed'][-1], 4)}; over 1.5-2 s (x = 0.5): mean "
            f"{r['p_bed'][late, 1].mean():.4f}, min {r['p_bed'][late, 1].min():.4f}, "
            f"max {r['p_bed'][late, 1].max():.4f}; speed/sqrt(gH) p99 "
            f"{np.percentile(sp, 99):.4f} max {sp.max():.4f}; z_min {r['z'].min():.4f} m; "
            f"escaped {r['solver'].guard.state['escaped']}; |gamma_ode - exact| max "
            f"{r['gamma_err']:.2e}; steps {r['solver'].step_count}")


def tank_cwall() -> None:
    """The tank with Ferrand's consistent continuity wall term (usaw_cwall = 1)."""
    for nd in (25, 50):
        r = run_tank(nd, cwall=1.0)
        print("usaw_cwall = 1, " + summary(nd, r))
        pb = r["p_bed"][:, 1]
        print("   bed p range per 0.25 s: " + ", ".join(
            f"{pb[i:i + 25].min():.3f}-{pb[i:i + 25].max():.3f}" for i in range(0, pb.size, 25)))


def fig_tank() -> None:
    H = 0.5
    runs = {nd: run_tank(nd, H=H) for nd in (25, 50)}
    plt = pyplot()
    fig, ax = plt.subplots(1, 3, figsize=(14, 4))
    for nd, r in runs.items():
        ax[0].plot(r["t"], r["p_bed"][:, 1], label=f"dr = H/{nd}")
        print(summary(nd, r))
        ax[2].hist(r["speed"], bins=60, histtype="step", label=f"dr = H/{nd}")
    r = runs[50]
    ax[0].axhspan(0.98, 1.02, color="g", alpha=0.15, label="+-2 %")
    ax[0].set_xlabel("t (s)")
    ax[0].set_ylabel(r"USAW bed pressure at x = 0.5 / $\rho g H$")
    ax[0].legend(fontsize=8)
    ax[1].plot(r["p"] / (1000 * 9.81 * H), r["z"] / H, "k.", ms=1, label="fluid, H/50, 2 s")
    zz = np.linspace(0, H, 10)
    ax[1].plot(1 - zz / H, zz / H, "r-", label=r"$\rho g (H - z)$")
    ax[1].set_xlabel(r"$p / \rho g H$")
    ax[1].set_ylabel("z / H")
    ax[1].legend(fontsize=8)
    ax[2].axvline(0.01, color="r", lw=0.8, label="1 % (p99 limit)")
    ax[2].axvline(0.02, color="m", lw=0.8, label="2 % (max limit)")
    ax[2].set_xlabel(r"$|u| / \sqrt{gH}$ at t = 2 s")
    ax[2].set_yscale("log")
    ax[2].legend(fontsize=8)
    fig.suptitle("USAW hydrostatic tank, H = 0.5 m, c0 = 10 sqrt(gH), alpha = 0.05, h = 1.5 dr, "
                 "usaw_cwall = 2")
    save(fig, FIGURE_DIR / "sph_usaw_tank.png")


def initial_balance() -> None:
    """Net vertical acceleration / g per row at t = 0 (x in 0.3 .. 0.7), both wall models."""
    import numba

    from components.sph.params import params_from_scene
    from components.sph.solver import Solver

    numba.set_num_threads(1)
    H = 0.5
    for walls in ("dummy", "usaw"):
        for nd in (25, 50):
            sc = tank_scene_usaw(H, nd)
            sc["sph"]["walls"] = walls
            s = Solver(params_from_scene(sc))
            st = s.store
            n = st.n
            k = st.kind[:n] == 0
            x, z, aw = st["x"][:n][k], st["z"][:n][k], st["aw"][:n][k]
            dr = H / nd
            m = (x > 0.3) & (x < 0.7)
            rows = [round(float(aw[m & (np.abs(z - (r + 0.5) * dr) < 0.1 * dr)].mean() / 9.81),
                          3) for r in range(5)]
            print(f"{walls} {nd} aw/g rows 0-4: {rows}")


def energy_budget() -> None:
    """Total fluid energy (kinetic + potential + Tait elastic) minus its initial value, J/m,
    in the H/25 tank for both wall models: a conservative scheme with artificial
    viscosity can only lose energy."""
    import numba

    from components.sph.diagnostics import energy
    from components.sph.params import params_from_scene
    from components.sph.solver import Solver

    numba.set_num_threads(1)
    for walls in ("dummy", "usaw"):
        sc = tank_scene_usaw(0.5, 25)
        sc["sph"]["walls"] = walls
        s = Solver(params_from_scene(sc))
        e0 = energy(s)["total"]
        rows = []
        for t in np.arange(0.25, 2.0001, 0.25):
            s.advance(float(t))
            e = energy(s)
            rows.append(f"{t:.2f}: {e['total'] - e0:+.3f} (kin {e['kinetic']:.3f})")
        print(f"{walls}: E - E0 [J/m] at " + ", ".join(rows))


def tank_scene_usaw(H: float, n_depth: int) -> dict:
    dr = H / n_depth
    return {"scene": {"g": 9.81}, "bathymetry": {"points": [[-1.0, 0.0], [2.0, 0.0]]},
            "sph": {"x0": 0.0, "x1": 1.0, "dr": dr, "c0": 10 * math.sqrt(9.81 * H),
                    "z1": 1.6 * H, "walls": "usaw", "viscosity": "artificial", "alpha": 0.05,
                    "h_over_dr": 1.5, "fluid": [{"box": [0.0, 0.0, 1.0, H]}]}}


if __name__ == "__main__":
    which = sys.argv[1:] or ["gamma", "loglaw", "tank"]
    for w in which:
        {"gamma": fig_gamma, "loglaw": fig_loglaw, "tank": fig_tank,
         "balance": initial_balance, "energy": energy_budget, "cwall": tank_cwall}[w]()
