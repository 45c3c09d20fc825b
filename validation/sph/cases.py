"""Validation cases with their oracles, as functions, and the figures of docs/results/sph.md.

    .venv/bin/python -m validation.sph.cases [--n-tank 50] [--n-dam 50] [--out docs/figures]

runs the hydrostatic tank (H = 0.5 m, 2 s), the Martin & Moyce dam break and the laminar
Poiseuille flow, prints one JSON line with the measured values and writes
``sph_hydrostatic.png``, ``sph_dam_break.png`` and ``sph_poiseuille.png``.
tests/components/sph/test_validation.py runs the same cases at coarse resolution against these
oracles.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from components.data import data_file
from components.linear_waves import frequency
from components.sph.diagnostics import Probe
from components.sph.params import params_from_scene
from components.sph.solver import Solver
from validation.sph.scenes import dam_break_scene, poiseuille_scene, tank_scene


def measured_front(name: str) -> np.ndarray:
    """(T, Z) rows of a measured dam-break surge front, data/dam_break/<name>.csv."""
    return np.loadtxt(data_file("dam_break", f"{name}.csv"), delimiter=",", skiprows=1)


def hydrostatic(n_depth: int = 50, t_end: float = 2.0, H: float = 0.5) -> dict:
    s = Solver(params_from_scene(tank_scene(H, n_depth)))
    ref = math.sqrt(9.81 * H)
    hist = []
    for t in np.arange(0.05, t_end + 1e-9, 0.05):
        s.advance(float(t))
        st = s.store
        n = st.n_owned
        fl = st.kind[:n] == 0
        sp = np.hypot(st["u"][:n][fl], st["w"][:n][fl]) / ref
        hist.append((float(t), float(np.percentile(sp, 99)), float(sp.max())))
    st = s.store
    n = st.n_owned
    fl = st.kind[:n] == 0
    zc = np.linspace(0.0, H, 41)
    probe = Probe(s)
    p_col = probe.pressure(np.full(zc.size, 0.5), zc)
    p_bed = probe.pressure(np.array([0.25, 0.5, 0.75]), np.zeros(3)) / (1000 * 9.81 * H)
    return {"n_depth": n_depth, "steps": s.step_count, "hist": hist, "z": zc.tolist(),
            "p_col": p_col.tolist(), "p_bed_ratio": p_bed.tolist(),
            "p99_final": hist[-1][1], "max_final": hist[-1][2],
            "z_min": float(st["z"][:n][fl].min()), "escaped": s.guard.state["escaped"],
            "mass_error_rel": s.fluid_mass() / s.mass0 - 1.0}


def surge_front(s: Solver, T_end: float, L: float = 1.0,
                each: Callable[[float, Any, np.ndarray], None] | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """A dam break's surge front Z = x_front / L (x_front = the last fluid centre + dr/2)
    every 0.05 in T = t sqrt(2 g / L) up to T_end, from (T, Z) = (0, 1), as the arrays
    T, Z; ``each(T, store, fluid)`` sees the store and its owned fluid rows at each sample."""
    k = math.sqrt(2 * 9.81 / L)
    Ts, Zs = [0.0], [1.0]
    for T in np.arange(0.05, T_end + 1e-9, 0.05):
        s.advance(float(T / k))
        st = s.store
        n = st.n_owned
        fl = st.kind[:n] == 0
        Ts.append(float(T))
        Zs.append(float((st["x"][:n][fl].max() + 0.5 * s.p.dr) / L))
        if each is not None:
            each(float(T), st, fl)
    return np.array(Ts), np.array(Zs)


def dam_break(n_width: int = 50, T_end: float = 3.0, L: float = 1.0) -> dict:
    s = Solver(params_from_scene(dam_break_scene(L, n_width)))
    snaps = {}

    def snapshot(T: float, st, fl: np.ndarray) -> None:
        n = st.n_owned
        for Tsnap in (1.0, 2.0, 3.0):
            if abs(T - Tsnap) < 1e-6:
                snaps[Tsnap] = (st["x"][:n][fl].copy(), st["z"][:n][fl].copy(),
                                st["p"][:n][fl].copy())

    Ts, Zs = surge_front(s, T_end, L, snapshot)
    fit = fit_shift(Ts, Zs)
    return {"n_width": n_width, "steps": s.step_count, "T": Ts.tolist(), "Z": Zs.tolist(),
            **fit, "snaps": snaps}


def fit_shift(Ts: np.ndarray, Zs: np.ndarray) -> dict:
    """The surge front against Martin & Moyce over T <= 2.3: the gate-opening delay
    0 <= dT <= 0.3 that fits best, its mean relative error, and the mean relative lead of
    the unshifted front (>= 0: it does not lag the data)."""
    mm = measured_front("martin_moyce_1952")
    sel = mm[:, 0] <= 2.3
    Te, Ze = mm[sel, 0], mm[sel, 1]
    best = (0.0, math.inf)
    for dT in np.linspace(0.0, 0.3, 61):
        err = float(np.mean(np.abs(np.interp(Te - dT, Ts, Zs) - Ze) / Ze))
        if err < best[1]:
            best = (float(dT), err)
    lead = float(np.mean((np.interp(Te, Ts, Zs) - Ze) / Ze))
    return {"dT": best[0], "err_shifted": best[1], "lead_unshifted": lead}


def standing_wave_scene(n_depth: int, h: float = 0.5, length: float = 1.0,
                        h_over_dr: float | None = None, sph_set: dict | None = None) -> dict:
    """Closed tank, still water h deep; ``h_over_dr`` None keeps the scene default;
    ``sph_set``: [sph] keys replacing the case's (e.g. slip, alpha)."""
    sph = {"x0": 0.0, "x1": length, "dr": h / n_depth, "c0": 20.0, "z1": 0.3 * h,
           "walls": "dummy", "viscosity": "artificial", "alpha": 0.02, "slip": "free-slip",
           "fluid": [{"box": [0.0, -h, length, 0.0]}]}
    if h_over_dr is not None:
        sph["h_over_dr"] = h_over_dr
    sph.update(sph_set or {})
    return {"scene": {"g": 9.81},
            "bathymetry": {"points": [[-1.0, -h], [length + 1.0, -h]]}, "sph": sph}


def standing_wave(n_depth: int = 12, h_over_dr: float | None = None, periods: float = 4.0,
                  a: float = 0.01, h: float = 0.5, length: float = 1.0,
                  sph_set: dict | None = None) -> dict:
    """The gravest sloshing mode of a closed tank, linear (a/h = 0.02, kh = pi h / length):
    started from still water with the mode's velocity field, eta = a cos(kx) sin(wt) with
    omega^2 = g k tanh(kh), k = pi / length (potential theory). Measures the frequency
    (least-squares fit of a sinusoid, scanning omega) and the amplitude in the first and
    last period, from the antisymmetric part of the surface at x = 0.2 and length - 0.2.
    """
    s = Solver(params_from_scene(standing_wave_scene(n_depth, h, length, h_over_dr, sph_set)))
    k = math.pi / length
    om = frequency(k, h)
    st = s.store
    n = st.n
    fl = st.kind[:n] == 0
    x, z = st["x"][:n][fl], st["z"][:n][fl]
    st["u"][:n][fl] = -a * om * np.cosh(k * (z + h)) / math.sinh(k * h) * np.sin(k * x)
    st["w"][:n][fl] = a * om * np.sinh(k * (z + h)) / math.sinh(k * h) * np.cos(k * x)
    probe = Probe(s)
    xg = np.array([0.2, length - 0.2])
    T = 2 * math.pi / om
    ts, ys = [], []
    while s.t < periods * T - 1e-9:
        s.advance(s.t + 0.01)
        e = probe.eta(xg)
        ts.append(s.t)
        ys.append(0.5 * (e[0] - e[1]))
    t, y = np.array(ts), np.array(ys)
    best = (math.inf, om)
    for w in np.linspace(0.85 * om, 1.15 * om, 1501):
        M = np.c_[np.sin(w * t), np.cos(w * t), np.ones_like(t)]
        c = np.linalg.lstsq(M, y, rcond=None)[0]
        r = float(np.sum((M @ c - y) ** 2))
        if r < best[0]:
            best = (r, float(w))
    a_g = a * math.cos(k * xg[0])
    return {"n_depth": n_depth, "h_over_dr": s.p.h_over_dr, "particles": int(n),
            "dr": s.p.dr, "c0": s.p.c0, "alpha": s.p.alpha, "viscosity": s.p.viscosity,
            "nu": s.p.nu, "k": k, "omega_theory": om,
            "omega_ratio": best[1] / om,
            "amp_first": float(np.abs(y[t <= T]).max() / a_g),
            "amp_last": float(np.abs(y[t >= (periods - 1) * T]).max() / a_g),
            "t": t.tolist(), "y": (y / a_g).tolist()}


def poiseuille_analytic(z, t, H=1e-3, nu=1e-6, F=1e-4, nterm=60):
    """Morris et al. (1997) series for the start-up of body-force Poiseuille flow."""
    u = F / (2 * nu) * z * (H - z)
    for m in range(nterm):
        k = 2 * m + 1
        u = u - 4 * F * H * H / (nu * np.pi ** 3 * k ** 3) * np.sin(np.pi * z * k / H) * \
            np.exp(-k * k * np.pi ** 2 * nu * t / H ** 2)
    return u


def poiseuille(n: int = 20, h_over_dr: float = 1.5, times=(0.01, 0.03, 0.1, 1.0)) -> dict:
    s = Solver(params_from_scene(poiseuille_scene(n, h_over_dr)))
    umax = 1e-4 * 1e-6 / (8 * 1e-6)
    out = {"n": n, "h_over_dr": h_over_dr, "profiles": [], "err": []}
    for t in times:
        s.advance(t)
        st = s.store
        m = st.n_owned
        fl = st.kind[:m] == 0
        z, u = st["z"][:m][fl], st["u"][:m][fl]
        out["profiles"].append((t, z.tolist(), (u / umax).tolist()))
        out["err"].append(float(np.abs(u - poiseuille_analytic(z, t)).max() / umax))
    return out


def figures(tank: dict, dam: dict, pois: list[dict], out: Path) -> None:
    from validation.figures import pyplot, save

    plt = pyplot()
    H = 0.5
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    h = np.array(tank["hist"])
    ax[0].semilogy(h[:, 0], h[:, 1], label="99th percentile")
    ax[0].semilogy(h[:, 0], h[:, 2], label="maximum")
    ax[0].axhline(0.01, color="C0", ls=":", label="1 % target (p99)")
    ax[0].axhline(0.02, color="C1", ls=":", label="2 % target (max)")
    ax[0].set(xlabel="t (s)", ylabel="|v| / sqrt(g H)",
              title=f"Hydrostatic tank, dr = H/{tank['n_depth']}: spurious speed")
    ax[0].legend(fontsize=8)
    z = np.array(tank["z"])
    ax[1].plot(np.array(tank["p_col"]) / (1000 * 9.81 * H), z / H, "o", ms=3,
               label="SPH (probe column x = 0.5 m, t = 2 s)")
    ax[1].plot(1 - z / H, z / H, "k-", label="rho g (H - z)")
    ax[1].set(xlabel="p / (rho g H)", ylabel="z / H", title="Pressure")
    ax[1].legend(fontsize=8)
    save(fig, out / "sph_hydrostatic.png")

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    mm = measured_front("martin_moyce_1952")
    ko = measured_front("koshizuka_oka_1996")
    T, Z = np.array(dam["T"]), np.array(dam["Z"])
    ax[0].plot(T, Z, "k-", label=f"SPH dr = L/{dam['n_width']}")
    ax[0].plot(T + dam["dT"], Z, "k--", label=f"SPH shifted by dT = {dam['dT']:.2f}")
    ax[0].plot(mm[:, 0], mm[:, 1], "o", label="Martin & Moyce 1952")
    ax[0].plot(ko[:, 0], ko[:, 1], "s", mfc="none", label="Koshizuka & Oka 1996")
    ax[0].axvline(2.3, color="0.7", lw=0.8)
    ax[0].set(xlabel="T = t sqrt(2g/L)", ylabel="Z = x_front / L", xlim=(0, 3.2), ylim=(1, 5),
              title=f"Dam break surge front: mean error {100 * dam['err_shifted']:.1f} % "
                    f"(T <= 2.3, shifted)")
    ax[0].legend(fontsize=8)
    if 2.0 in dam["snaps"]:
        x, zz, p = dam["snaps"][2.0]
        sc = ax[1].scatter(x, zz, c=p, s=1, cmap="viridis")
        fig.colorbar(sc, ax=ax[1], label="p (Pa)")
        ax[1].set(aspect="equal", xlim=(0, 4), ylim=(0, 2.1), xlabel="x / L", ylabel="z / L",
                  title="particles at T = 2")
    save(fig, out / "sph_dam_break.png")

    fig, ax = plt.subplots(1, len(pois), figsize=(5 * len(pois), 4), squeeze=False)
    for a, po in zip(ax[0], pois, strict=True):
        zz = np.linspace(0, 1e-3, 101)
        for k, (t, z, u) in enumerate(po["profiles"]):
            a.plot(poiseuille_analytic(zz, t) / 1.25e-5, zz * 1e3, "k-", lw=0.8,
                   label="analytic" if k == 0 else None)
            a.plot(u, np.array(z) * 1e3, ".", ms=3, label=f"SPH t = {t:g} s "
                   f"(max err {100 * po['err'][k]:.2f} %)")
        a.set(xlabel="u / u_max", ylabel="z (mm)",
              title=f"Poiseuille, {po['n']} across, h/dr = {po['h_over_dr']}")
        a.legend(fontsize=7)
    save(fig, out / "sph_poiseuille.png")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n-tank", type=int, default=50)
    ap.add_argument("--n-dam", type=int, default=50)
    ap.add_argument("--n-pois", type=int, default=20)
    ap.add_argument("--out", default="docs/figures")
    a = ap.parse_args()
    t0 = time.perf_counter()
    tank = hydrostatic(a.n_tank)
    t1 = time.perf_counter()
    dam = dam_break(a.n_dam)
    t2 = time.perf_counter()
    pois = [poiseuille(a.n_pois, 1.5), poiseuille(a.n_pois, 1.3)]
    t3 = time.perf_counter()
    figures(tank, dam, pois, Path(a.out))
    summary = {
        "tank": {k: tank[k] for k in ("n_depth", "steps", "p_bed_ratio", "p99_final",
                                       "max_final", "z_min", "escaped", "mass_error_rel")},
        "dam_break": {k: dam[k] for k in ("n_width", "steps", "dT", "err_shifted",
                                          "lead_unshifted")},
        "dam_break_curve": [[round(t, 3), round(z, 4)] for t, z in zip(dam["T"], dam["Z"],
                                                                       strict=True)][::2],
        "poiseuille": [{"n": p["n"], "h_over_dr": p["h_over_dr"], "err": p["err"],
                        "times": [q[0] for q in p["profiles"]]} for p in pois],
        "wall_s": {"tank": round(t1 - t0, 1), "dam": round(t2 - t1, 1),
                   "poiseuille": round(t3 - t2, 1)},
    }
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
