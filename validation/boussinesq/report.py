"""Figures and numbers for docs/results/boussinesq.md.

    .venv/bin/python -m validation.boussinesq.report [--out docs/figures] [--only NAME ...]

Each figure is made from the same runners the tests use (cases.py); the numbers are
printed as JSON lines on stdout.
"""

from __future__ import annotations

import argparse
import copy
import json
import tomllib
from pathlib import Path

import numpy as np

from components.boussinesq.dispersion import omega_airy, omega_nwogu
from components.boussinesq.service import BoussinesqService
from validation.boussinesq import cases
from validation.boussinesq.oracles import EULER_SOLITARY, omega_semidiscrete
from validation.figures import FIGURE_DIR, pyplot, save

plt = pyplot()

G = 9.81


def emit(name: str, data: dict) -> None:
    print(json.dumps({"case": name, **data}, default=float), flush=True)


def dispersion(out: Path) -> None:
    khs = np.round(np.linspace(0.25, 3.5, 14), 3)
    rows = []
    for ppw in (20, 40):
        for kh in (khs if ppw == 20 else khs[::3]):
            r = cases.phase_speed("nwogu", float(kh), ppw=ppw)
            rows.append(r | {"err_nwogu_pct": 100 * (r["c_measured"] / r["c_nwogu"] - 1),
                             "err_airy_pct": 100 * (r["c_measured"] / r["c_airy"] - 1)})
            emit("dispersion", {k: rows[-1][k] for k in ("kh", "ppw", "c_measured", "c_nwogu",
                                                         "c_airy", "err_nwogu_pct",
                                                         "err_airy_pct", "reflection")})
    kk = np.linspace(0.01, 3.6, 300)
    ratio = omega_nwogu(kk, 1.0, G) / omega_airy(kk, 1.0, G)
    fig, (a1, a2) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    a1.plot(kk, ratio, "k-", label="Nwogu (1993) theory")
    a1.axhline(1.0, color="0.5", ls="--", label="Airy (exact linear)")
    for ppw, mk in ((20, "o"), (40, "s")):
        sel = [r for r in rows if r["ppw"] == ppw]
        a1.plot([r["kh"] for r in sel], [r["c_measured"] / r["c_airy"] for r in sel], mk,
                mfc="none", label=f"measured, {ppw} points per wavelength")
        a2.plot([r["kh"] for r in sel], [r["err_nwogu_pct"] for r in sel], mk + "-", mfc="none",
                label=f"{ppw} points per wavelength")
    a1.set_ylabel("c / c_Airy")
    a1.legend()
    a1.set_title("Phase speed of a small wave generated in the Nwogu model")
    a2.axhspan(-0.2, 0.2, color="0.9", label="issue bound +/- 0.2 %")
    a2.axhline(0, color="k", lw=0.5)
    a2.set_xlabel("kh")
    a2.set_ylabel("measured / Nwogu theory - 1 (%)")
    a2.legend()
    save(fig, out / "boussinesq_dispersion.png")


def solitary(out: Path) -> None:
    fig, axes = plt.subplots(2, 1, figsize=(8, 7))
    euler = EULER_SOLITARY
    for model, ls in (("nwogu", "-"), ("fnl", "--")):
        for a in (0.1, 0.2):
            r = cases.solitary_run(model, a, every=25, keep_profiles=(a == 0.2))
            emit("solitary", {"model": model, "a_over_h": a, "C": r["C"],
                              "C_euler": euler[a], "err_euler_pct": 100 * (r["C"] / euler[a] - 1),
                              "amplitude_change_pct": 100 * (r["amplitude"][-1] / a - 1)})
            axes[1].plot((r["x_crest"] - r["x_crest"][0]) / 1.0, r["amplitude"] / a, ls,
                         label=f"{model}, a/h = {a}: C/sqrt(gh) = {r['C']:.4f} "
                               f"(Euler {euler[a]})")
            if a == 0.2:
                for i, prof in enumerate(r["profiles"]):
                    axes[0].plot(r["x"], prof, ls, color=f"C{i}", lw=1,
                                 label=f"{model}" if i == 0 else None)
    axes[0].set_xlim(5, 45)
    axes[0].set_xlabel("x (m), h = 1 m")
    axes[0].set_ylabel("eta (m)")
    axes[0].set_title("Solitary wave a/h = 0.2, every 0.5 s over 20 depths (solid Nwogu, "
                      "dashed fnl)")
    axes[0].legend(loc="upper right")
    axes[1].axhspan(0.98, 1.02, color="0.9")
    axes[1].set_xlabel("distance travelled by the crest (depths)")
    axes[1].set_ylabel("crest height / a")
    axes[1].legend(fontsize=8)
    save(fig, out / "boussinesq_solitary.png")


def convergence(out: Path) -> None:
    ppws = [8, 10, 14, 20, 28, 40, 56]
    es = [cases.standing_wave_error(p, 1600, 1e-12, lambda k, h, dx: omega_nwogu(k, h, G))
          for p in ppws]
    nts = [10, 14, 20, 28, 40, 56, 80, 113, 160]
    et = [cases.standing_wave_error(20, n, 1e-12, omega_semidiscrete) for n in nts]
    et4 = [cases.standing_wave_error(20, n, 1e-4, omega_semidiscrete) for n in nts]
    def orders(err, n):
        return list(np.diff(np.log(err)) / np.diff(np.log(1 / np.array(n))))

    emit("convergence_space", {"ppw": ppws, "error": es, "order": orders(es, ppws)})
    emit("convergence_time", {"steps_per_period": nts, "error": et, "error_tol_1e-4": et4,
                              "order": orders(et, nts)})
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4.2))
    dx = 1 / np.array(ppws)
    a1.loglog(dx, es, "o-", label="Nwogu model (all derivatives 4th order)")
    a1.loglog(dx, es[-1] * (dx / dx[-1]) ** 4, "k--", label="slope 4")
    a1.loglog(dx, es[-1] * (dx / dx[-1]) ** 2, "k:", label="slope 2")
    a1.set_xlabel("dx / L")
    a1.set_ylabel("max |eta - exact| / a after 2.25 periods")
    a1.set_title("space (vs continuous Nwogu), kh = 1")
    a1.legend()
    dt = 1 / np.array(nts)
    a2.loglog(dt, et, "o-", label="corrector to 1e-12")
    a2.loglog(dt, et4, "s-", mfc="none", label="corrector to 1e-4 (default)")
    a2.loglog(dt, et[-1] * (dt / dt[-1]) ** 4, "k--", label="slope 4")
    a2.set_xlabel("dt / T")
    a2.set_title("time (vs semi-discrete exact), 20 points/wavelength")
    a2.legend()
    save(fig, out / "boussinesq_convergence.png")


def dam_break(out: Path) -> None:
    from components.boussinesq.config import read_settings
    from components.boussinesq.simulation import build
    from validation.boussinesq.oracles import stoker

    L, h0 = 20.0, 0.5
    scene = {"scene": {"g": G}, "bathymetry": {"points": [[0.0, -h0], [L, -h0]]},
             "waves": {"kind": "dam_break", "height": 0.5, "x": L / 2},
             "boussinesq": {"model": "nlsw", "x0": 0.0, "x1": L, "nx": 401, "dt": 0.025,
                            "left": "wall", "right": "wall"}}
    sim = build(read_settings(scene))
    fig, ax = plt.subplots(figsize=(8, 4))
    x = sim.settings.grid.x
    for t in (0.5, 1.0, 1.5):
        sim.advance(t)
        He = stoker(x, sim.t, 1.0, 0.5, L / 2)
        emit("dam_break", {"t": sim.t, "mean_abs_err_over_hL": float(np.mean(np.abs(
            sim.eta + h0 - He))), "max_abs_err": float(np.max(np.abs(sim.eta + h0 - He)))})
        ax.plot(x, sim.eta + h0, label=f"NLSW t = {t} s")
        ax.plot(x, He, "k--", lw=0.8)
    ax.plot([], [], "k--", lw=0.8, label="Stoker (exact)")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("depth h + eta (m)")
    ax.set_title("Dam break, h_left = 1 m, h_right = 0.5 m, dx = 5 cm")
    ax.legend()
    save(fig, out / "boussinesq_dam_break.png")


def swap(out: Path) -> None:
    base = tomllib.loads((Path(__file__).parent / "scenes" / "flat_bottom_bsq.toml").read_text())
    fig, ax = plt.subplots(figsize=(9, 4))
    for model in ("nwogu", "fnl", "nlsw", "linear"):
        scene = copy.deepcopy(base)
        scene["boussinesq"]["model"] = model
        svc = BoussinesqService()
        svc.setup(scene)
        rep = svc.advance(20.0)
        d = svc.diagnostics()
        t = np.array(d["gauges"]["t"])
        eta = np.array(d["gauges"]["eta"][1])
        late = t > 14
        emit("swap", {"model": model, "wall_s": rep.wall_s, "H_g2_last_6s": float(
            eta[late].max() - eta[late].min()), "breaking": d["breaking"]["detected"],
            "breaking_first": [d["breaking"]["first_t"], d["breaking"]["first_x"],
                               d["breaking"]["criterion"]],
            "corrector_mean": d["corrector"]["iterations_mean"]})
        ax.plot(t, eta, label=f"{model} ({rep.wall_s:.2f} s wall)")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("eta at x = -2 m (m)")
    ax.set_title("flat_bottom_bsq scene (T = 1.2 s, H = 0.12 m, h = 0.5 m): only "
                 "boussinesq.model changes")
    ax.set_xlim(8, 20)
    ax.legend(ncol=2, fontsize=8)
    save(fig, out / "boussinesq_swap.png")


def beji_battjes(out: Path) -> None:
    r = cases.beji_battjes()
    emit("beji_battjes", {"x": r["x"], "rms_over_H": r["rms_over_H"], "shift_s": r["shift_s"]})
    fig, axes = plt.subplots(len(r["x"]), 1, figsize=(9, 11), sharex=True)
    for ax, x, m, o, e in zip(axes, r["x"], r["model"], r["measured"], r["rms_over_H"],
                              strict=True):
        ax.plot(r["t"], o, "k", lw=0.9, label="measured")
        ax.plot(r["t"], m, "r", lw=0.9, label="Nwogu model")
        ax.set_ylabel(f"x = {x} m")
        ax.text(0.01, 0.85, f"RMS diff {100 * e:.1f} % of H", transform=ax.transAxes,
                fontsize=8)
    axes[0].legend(loc="upper right", ncol=2, fontsize=8)
    axes[0].set_title("Beji & Battjes (1993) bar, T = 2.02 s, H = 0.02 m: eta (m); "
                      f"time shift {r['shift_s']:.2f} s fitted at x = 2 m")
    axes[-1].set_xlim(30, 45)
    axes[-1].set_xlabel("t (s)")
    save(fig, out / "boussinesq_beji_battjes.png")


def sponge_and_height(out: Path) -> None:
    for kh in (0.5, 1.0, 2.0):
        emit("sponge_height", {"kh": kh, **cases.sponge_reflection("nwogu", kh)})


FIGURES = {"dispersion": dispersion, "solitary": solitary, "convergence": convergence,
           "dam_break": dam_break, "swap": swap, "sponge_height": sponge_and_height,
           "beji_battjes": beji_battjes}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default=str(FIGURE_DIR))
    ap.add_argument("--only", nargs="*", choices=sorted(FIGURES))
    args = ap.parse_args()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for name in args.only or FIGURES:
        FIGURES[name](out)


if __name__ == "__main__":
    main()
