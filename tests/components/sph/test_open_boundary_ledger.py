"""Open boundary: the driven buffer's kinematics and its mass-flux ledger.

Oracles: closed-form flux integrals, the particles' own positions (a buffer moving on its
rows keeps them), and the imposed volume of a tank filled through the buffer.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.linear_waves import wavenumber
from components.sph.open_boundary import kernels as K
from validation.sph.open_boundary import cases as C

H = 0.2


def test_profile_flux_of_a_linear_profile_is_exact():
    """int_bed^top rho0 (a + b z) dz, incompressible (B -> inf: rho = rho0), with the top
    between two profile points: rho0 [a (top - zb) + b (top^2 - zb^2) / 2]; above the
    last point the profile is constant."""
    zp = np.linspace(-0.2, 0.1, 31)
    a, b, zb, top = 0.3, -0.7, -0.2, 0.0137
    q = K.profile_flux(zp, a + b * zp, zb, top, top, 1000.0, 1e30, 7.0, 9.81)
    want = 1000.0 * (a * (top - zb) + 0.5 * b * (top * top - zb * zb))
    assert q == pytest.approx(want, rel=1e-12)
    q = K.profile_flux(zp, np.full(zp.size, 0.4), zb, 0.13, 0.13, 1000.0, 1e30, 7.0, 9.81)
    assert q == pytest.approx(1000.0 * 0.4 * 0.33, rel=1e-12)


def test_profile_flux_uses_the_hydrostatic_density():
    """u = U: U int rho_h dz with rho_h = rho0 (1 + rho0 g (eta - z) / B)^(1/xi), in closed
    form U B xi / (g (xi + 1)) [(1 + rho0 g (eta - zb) / B)^((xi + 1) / xi) - 1]."""
    zp = np.linspace(-0.2, 0.1, 61)
    rho0, g, xi, U, zb = 1000.0, 9.81, 7.0, 0.5, -0.2
    B = rho0 * 14.0 ** 2 / xi
    q = K.profile_flux(zp, np.full(zp.size, U), zb, 0.0, 0.0, rho0, B, xi, g)
    want = U * B * xi / (g * (xi + 1)) * ((1 + rho0 * g * (0.0 - zb) / B) ** ((xi + 1) / xi)
                                          - 1)
    assert q == pytest.approx(want, rel=1e-6)


def _lifted_tank(motion: str):
    """A closed tank whose buffer is given w = 0.05 m/s and u = 0 for one window."""
    p = C.channel_params(H=H, n_depth=10, length=0.4, right="wall")
    s = C.make(p, buffer_motion=motion)
    mask = s.boundary.buffer_mask()
    ids0 = s.store.ids[: s.store.n][mask].copy()
    z0 = s.store["z"][: s.store.n][mask].copy()
    C.window(s, lambda t, z: (0.0, np.zeros(z.size), np.full(z.size, 0.05)), 0.02)
    n = s.store.n
    mask = s.boundary.buffer_mask()
    ids1, z1 = s.store.ids[:n][mask], s.store["z"][:n][mask]
    w1 = s.store["w"][:n][mask]
    common, i0, i1 = np.intersect1d(ids0, ids1, return_indices=True)
    return z1[i1] - z0[i0], w1, common.size


def test_buffer_rows_stay_on_their_rows():
    """buffer_motion = "rows": the buffer carries the imposed w but keeps its rows."""
    dz, w, n = _lifted_tank("rows")
    assert n > 50
    assert np.all(dz == 0.0), np.abs(dz).max()
    assert np.allclose(w, 0.05)


def test_horizontal_buffer_carries_the_w_it_moves_with():
    """buffer_motion = "horizontal": on its rows, and w = 0 (its own motion)."""
    dz, w, n = _lifted_tank("horizontal")
    assert n > 50
    assert np.all(dz == 0.0), np.abs(dz).max()
    assert np.all(w == 0.0)


def test_buffer_that_follows_w_is_lifted():
    """buffer_motion = "follow" (the paper's buffer): lifted by w t = 1 mm in 0.02 s."""
    dz, _, n = _lifted_tank("follow")
    assert n > 50
    assert np.allclose(dz, 0.05 * 0.02, atol=1e-9), (dz.min(), dz.max())


def _tank_mass(control: str, motion: str, periods: int = 1) -> tuple[list[float], list[float]]:
    """Closed tank filled and drained through the buffer (eta = a sin wt, the standing
    wave's linear field): fluid mass change against the initial mass, in particles, at the
    end of each period (where the imposed net flux is zero), and its mean over each period
    (sampled every window)."""
    T, a = 4.0, 0.02
    p = C.channel_params(H=H, n_depth=10, length=0.44, right="wall")
    s = C.make(p, buffer_flux_control=control, buffer_motion=motion)
    xb = float(s.boundary.boundary_x[0])
    om = 2 * math.pi / T
    k = wavenumber(om, H)
    A = a / math.cos(k * (xb - 0.44))
    st = s.store
    n = st.n
    fl = st.kind[:n] == 0
    _, u0, w0 = C.standing_field(A, om, k, H, 0.44)(0.0, st["x"][:n][fl], st["z"][:n][fl])
    st["u"][:n][fl] = u0
    st["w"][:n][fl] = w0
    m0 = float(st["m"][:n][fl].sum())
    mp = 1000.0 * p.dr ** 2
    t, dm = [], []

    def rec(sv) -> None:
        n = sv.store.n
        t.append(sv.t)
        dm.append((float(sv.store["m"][:n][sv.store.kind[:n] == 0].sum()) - m0) / mp)

    C.run(s, C.standing(A, om, k, H, 0.44, xb), periods * T, every=rec, every_dt=0.02)
    t_, dm_ = np.array(t), np.array(dm)
    ends = [float(dm_[np.argmin(np.abs(t_ - (j + 1) * T))]) for j in range(periods)]
    means = [float(np.mean(dm_[(t_ > j * T + 1e-9) & (t_ <= (j + 1) * T + 1e-9)]))
             for j in range(periods)]
    assert np.min(np.abs(t_[None, :] - T * np.arange(1, periods + 1)[:, None]), axis=1).max() \
        < 1e-6
    return ends, means


@pytest.mark.parametrize("motion", ["horizontal",
                                    pytest.param("rows", marks=pytest.mark.slow)])
def test_tank_keeps_its_water_over_periods(motion):
    """After whole periods of filling and draining the imposed net flux is zero: with the
    ledger the tank holds its initial water within one particle over 3 periods (dr =
    H/10; as long as the tank without the ledger takes to drift past 1.5 particles, test
    below), at every period end and on the mean over every period. The ledger acts in whole
    particles, 0.7 particle behind the imposed flux, so a period end reads 0 or +-1
    particle (a particle's mass is rho dr^2 with rho up to ~1.01 rho0 here, hence the 1.1)
    and which one depends on round-off: over 4 periods horizontal read 0, 0, +1.01, 0 on
    one machine and 0, 0, +1.006, +1.005 on another (period means 0.51, 0.19, -0.15,
    0.93); the first 3 read 0, 0, +1.006 here. A bound under one
    particle would be a coin toss; the ledger's guarantee is one particle, and without it
    the tank drifts past that (test below)."""
    ends, means = _tank_mass("ledger", motion, 3)
    print("particles gained per period end", np.round(ends, 3),
          "period means", np.round(means, 3))
    assert max(abs(d) for d in ends) <= 1.1, ends
    assert max(abs(m) for m in means) <= 1.1, means


def test_tank_without_the_ledger_drifts_past_one_particle():
    """The same tank with buffer_flux_control = "none": the rows lose water period after
    period (1.98 particles in 3 periods), so the one-particle bound above tells the ledger
    from no ledger."""
    ends, means = _tank_mass("none", "rows", 3)
    print("particles gained per period end", np.round(ends, 3),
          "period means", np.round(means, 3))
    assert ends[-1] < -1.5 and means[-1] < -1.2, (ends, means)


def test_ledger_off_a_row_face_is_bounded():
    """Still level 0.4 dr above a row face: eq. (11) fills the buffer to the rows below
    eta, so the rows carry 0.4 dr u less than the imposed flux and no lattice hole opens
    to pay it. Uniform inflow of 0.2 m/s (ramped) into a channel with an absorbing outlet
    for 14 s: the smoothed ledger reaches one column at about 10 s and is held there, the
    dropped debt is counted (``forgiven``, positive: owed to the fluid), the raw ledger stays
    within 1.5 columns, and the fluid mass follows in - out within one particle."""
    H_, U, dr = 0.2, 0.2, 0.02
    eta0 = 0.4 * dr
    p = C.channel_params(H=H_, n_depth=10, length=0.6, right="outlet", eta0=eta0)
    s = C.make(p, outlet_absorb_time=3.0, outlet_level=eta0)
    m0 = float(s.store["m"][: s.store.n][s.store.kind[: s.store.n] == 0].sum())
    led = []
    C.run(s, C.ramped(C.uniform(U, eta0), 1.0), 14.0,
          every=lambda sv: led.append(sv.boundary.diagnostics()["inlet"]["ledger"]),
          every_dt=0.05)
    column = 1000.0 * (H_ + eta0) * dr
    d = s.boundary.diagnostics()
    print("ledger / column", min(led) / column, max(led) / column,
          "forgiven / column", d["inlet"]["forgiven"] / column)
    assert np.max(np.abs(led)) <= 1.5 * column, led
    assert d["inlet"]["forgiven"] > 0.1 * column     # 0.26 columns at 14 s (0.14 at 12 s)
    n = s.store.n
    mf = float(s.store["m"][:n][s.store.kind[:n] == 0].sum())
    net = d["inlet"]["total"]["mass_flux_in"] + d["outlet"]["total"]["mass_flux_in"]
    assert abs(mf - m0 - net) <= 1000.0 * dr * dr * 1.05
