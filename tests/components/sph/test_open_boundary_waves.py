"""Open boundary with unsteady driving: oscillating through-flow, varying height, Airy wave.

Oracles: lattice geometry (every buffer site within dr of a particle, no pair closer than
0.5 dr), mass conservation of an oscillating flow over whole periods, and linear wave
theory (quasi-static tank filling, Airy progressive wave). Results of the slow versions are
recorded in docs/results/sph_open_boundary.md.
"""

from __future__ import annotations

import math

import numba
import numpy as np
import pytest
from scipy.spatial import cKDTree

from validation.sph.open_boundary import cases as C

H = 0.2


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


def oscillation(periods: int, T: float = 8.0, X: float = 0.13, cfg: dict | None = None):
    """u = U sin(wt) with excursion X = U/w > D through a 0.6 m channel driven at both ends."""
    om = 2 * math.pi / T
    p = C.channel_params(H=H, n_depth=10, length=0.6, right="outlet")
    s = C.make(p, **(cfg or {"outlet_mode": "driven"}))
    zone = s.boundary.driven
    dr = p.dr
    out = {"site": 0.0, "pair_buffer": np.inf, "pair_all": np.inf, "mass": [], "t": [],
           "m": []}
    m0 = fluid_mass(s)

    def check(sv):
        st = sv.store
        n = st.n_owned
        k = st.kind[:n]
        sel = k != 1
        P = np.c_[st["x"][:n][sel], st["z"][:n][sel]]
        kk = k[sel]
        tree = cKDTree(P)
        inside = zone.site_z < zone.level
        d, _ = tree.query(np.c_[zone.site_x[inside], zone.site_z[inside]])
        out["site"] = max(out["site"], float(d.max()) / dr)
        dd, ii = tree.query(P, k=2)
        buf = (kk == 2) | (kk[ii[:, 1]] == 2)
        out["pair_buffer"] = min(out["pair_buffer"], float(dd[buf, 1].min()) / dr)
        out["pair_all"] = min(out["pair_all"], float(dd[:, 1].min()) / dr)
        out["t"].append(sv.t)
        out["m"].append(fluid_mass(sv) / m0 - 1.0)

    for j in range(periods):
        C.run(s, C.oscillating(om * X, om), (j + 1) * T, every=check, every_dt=0.05)
        out["mass"].append(fluid_mass(s) / m0 - 1.0)
    out["diag"] = s.boundary.diagnostics()
    t, m = np.array(out["t"]), np.array(out["m"])
    out["period_mean"] = [float(m[(t > j * T) & (t <= (j + 1) * T)].mean())
                          for j in range(periods)]
    return out


COLUMN = 1.0 / 30  # one particle column of the 30-column channel, relative to its mass


def _assert_oscillation(r, periods):
    tot = r["diag"]["inlet"]["total"]
    # the buffer really alternated: particles deleted at X_min and released at x0
    assert tot["deleted_outer"] > 50 * periods and tot["to_fluid"] > 50 * periods, tot
    assert r["site"] <= 1.0, r["site"]
    assert r["pair_buffer"] >= 0.5, r["pair_buffer"]
    assert np.max(np.abs(r["mass"])) < COLUMN, r["mass"]


def _drift(r):
    """Mass drift: each period's mean fluid mass against the initial mass. A sample at one
    instant also holds the columns in transit: particles cross x0 a column at a time, and
    one column is 3.3 % of this channel's water (the period-end values are recorded)."""
    return np.abs(np.array(r["period_mean"]))


@pytest.fixture(scope="module")
def osc2():
    """Two 4 s periods: the excursion of the ten-period run's 8 s periods (0.13 m > D, ~130
    particles through the buffer each half period) at twice the velocity, in half the
    flow time."""
    return oscillation(2, T=4.0)


def test_oscillating_flow_no_holes_no_duplicates(osc2):
    print({k: v for k, v in osc2.items() if k not in ("diag", "t", "m")})
    _assert_oscillation(osc2, 2)


def test_oscillating_flow_mass_drift_below_1pct(osc2):
    """Target of the issue: fluid mass drift < 1 %: the period means (measured +0.08 %,
    +0.17 %) and the period ends (-0.66 %, -0.66 %; one particle is 0.33 %)."""
    print("period means", osc2["period_mean"], "ends", osc2["mass"])
    assert np.max(_drift(osc2)) < 0.01, osc2["period_mean"]
    assert np.max(np.abs(osc2["mass"])) < 0.01, osc2["mass"]


@pytest.mark.slow
def test_oscillating_flow_ten_periods():
    """Ten periods (recorded in docs/results/sph_open_boundary.md): the fluid mass at every
    period end within 1 % of the initial (measured -0.67..+0.67 %) and the period means
    too (within 0.12 %)."""
    r = oscillation(10)
    print({k: v for k, v in r.items() if k not in ("diag", "t", "m")})
    _assert_oscillation(r, 10)
    assert np.max(_drift(r)) < 0.01, r["period_mean"]
    assert np.max(np.abs(r["mass"])) < 0.01, r["mass"]


@pytest.fixture(scope="module")
def tank():
    return C.filling(1.0, "hydrostatic")


def test_buffer_is_filled_up_to_the_imposed_eta(tank):
    """Eq. (11): the buffer's top particle sits within dr below the imposed eta(t)."""
    r = tank
    gap = r["level"] - r["top"]
    assert np.all(gap > 0) and np.all(gap <= r["dr"] * 1.01), (gap.min(), gap.max())


def test_tank_eta_tracks_imposed_within_5pct(tank):
    """Target of the issue: |eta - eta_linear| <= 5 % of a next to the buffer (rms, one
    period, dr = H/20). Measured 3.2 % (column estimator) and 2.8 % (SPH surface) with the
    horizontal buffer and the ledger (the defaults); 3.7 % / 4.1 % carrying w on its rows;
    4.7 % / 4.1 % before the rows and the ledger. It was 6.7 % while the boundary
    sampled its driving state at the buffer centre: the buffer moves as a piston, so it
    pushed the flux u(x0 - 3 dr) = 1.06 u(x0) into the tank."""
    r = tank
    late = r["t"] > 0.25
    for key in ("eta", "eta_s"):
        err = np.sqrt(np.mean((r[key][late] - r["oracle"][late]) ** 2))
        print(key, "rms/a", err / r["a"])
        assert err <= 0.05 * r["a"], (key, err / r["a"])


def test_tank_eta_follows_imposed_phase_and_amplitude(tank):
    """Weaker, met: correlation > 0.9 and rms error < 30 % of a (SPH surface and column)."""
    r = tank
    late = r["t"] > 0.25
    for key in ("eta", "eta_s"):
        e, o = r[key][late], r["oracle"][late]
        corr = float(np.corrcoef(e, o)[0, 1])
        rms = float(np.sqrt(np.mean((e - o) ** 2))) / r["a"]
        print(key, "corr", corr, "rms/a", rms)
        assert corr > 0.9 and rms < 0.3, (key, corr, rms)


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["hydrostatic", "extrapolated"])
def test_tank_three_periods(mode):
    """Over three periods the amplitude stays right but the mean level sinks (the buffer
    loses particles, docs/results/sph_open_boundary.md): printed are the fit
    c + A sin(wt - phi) per key and the buffer's counters every half period."""
    r = C.filling(3.0, mode)
    late = r["t"] > 0.25
    om = 2 * math.pi / 4.0
    for key in ("eta", "eta_s"):
        e, o = r[key][late], r["oracle"][late]
        rms = float(np.sqrt(np.mean((e - o) ** 2))) / r["a"]
        M = np.c_[np.sin(om * r["t"][late]), np.cos(om * r["t"][late]), np.ones(late.sum())]
        c, *_ = np.linalg.lstsq(M, e, rcond=None)
        print(mode, key, "rms/a", rms, "max/a", float(np.max(np.abs(e - o))) / r["a"],
              "amplitude/a", math.hypot(c[0], c[1]) / r["a"], "mean/a", c[2] / r["a"])
        assert rms < 0.3
    half = np.searchsorted(r["t"], np.arange(6) * 2.0 + 1.0 - 1e-9)  # eta at +-a: in/outflow
    print(C.COUNTERS, np.diff(np.r_[[np.zeros(len(C.COUNTERS))], r["count"][half]], axis=0))


def wave_fit(t, eta, xg, k, omega, T, xb, a):
    """Height / target and phase error / period at each gauge over the last two periods."""
    late = t > t[-1] - 2 * T
    M = np.c_[np.cos(omega * t[late]), np.sin(omega * t[late]), np.ones(late.sum())]
    hs, ph = [], []
    for j in range(xg.size):
        c, *_ = np.linalg.lstsq(M, eta[late, j], rcond=None)
        hs.append((eta[late, j].max() - eta[late, j].min()) / (2 * a))
        d = math.atan2(c[1], c[0]) - k * (xg[j] - xb)  # Airy: eta = a cos(wt - k(x - xb))
        ph.append(((d + math.pi) % (2 * math.pi) - math.pi) / (2 * math.pi))
    return np.array(hs), np.array(ph)


@pytest.mark.slow
def test_airy_progressive_wave_h_over_50(tmp_path):
    """Airy wave (kh = 1, a/h = 0.05) imposed at the buffer, damping zone + wall at the far
    end, dr = h/50: wave height within 10 % and phase within 5 % of a period along 1.5 L.
    Measured (h/dr 2.0, 2026-12-18): 0.937-1.011, -0.016..+0.002 with the horizontal
    buffer (the default; 3 663 s on a shared core); 0.947-1.022, -0.015..+0.003 with the
    rows (3 677 s); 0.908-0.972, -0.013..-0.029 before the ledger."""
    from validation.sph.open_boundary import airy_run

    out = tmp_path / "airy50.npz"
    airy_run.main(50, str(out), periods=6.0)
    d = np.load(out, allow_pickle=True)
    hs, ph = wave_fit(d["t"], d["eta"], d["xg"], float(d["k"]), float(d["omega"]),
                      float(d["T"]), float(d["xb"]), airy_run.A)
    print("height/target", np.round(hs, 3), "phase/period", np.round(ph, 3))
    assert np.all(np.abs(hs - 1) <= 0.10) and np.all(np.abs(ph) <= 0.05)
