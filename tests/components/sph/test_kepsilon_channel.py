"""k-epsilon open channel: log law, momentum balance and positivity (no clipping), on the
frozen-lattice column of validation/sph/kepsilon_column.py."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from components.sph.turbulence import kepsilon as ke
from components.sph.units import call_unit
from validation.sph.kepsilon_column import Column

KAPPA, B = 0.41, 5.2


@pytest.fixture
def one_thread():
    """The column is small; on a shared 2-core machine thread start-up dominates."""
    n = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(n)


@pytest.fixture(scope="module")
def developed():
    n = numba.get_num_threads()
    numba.set_num_threads(1)
    # 5 columns: the centre column and the two either side that its kernel (radius 2.6 dr)
    # reaches give the centre's rates bit for bit as the default 9 do, at 5/9 of the pairs
    c = Column(depth=0.1, rows=40, ustar=0.02, nu=1e-6, cols=5)
    R, us = c.rows, c.ustar_ref
    # start from a uniform (plug) velocity with an arbitrary turbulence level
    c.set_rows(np.full(R, 0.4), np.full(R, us * us / 0.3), np.full(R, us**3 / (0.41 * 0.05)))
    c.run(150.0, cfl=0.3)   # the developed column as at cfl 0.25 within 3e-6 (Column.run)
    numba.set_num_threads(n)
    return c


def test_bed_shear_balances_driving_force(developed: Column) -> None:
    """Steady uniform flow: tau_w = rho g_x H, i.e. u*_bed = sqrt(g_x H) (exact)."""
    assert developed.bed_ustar() == pytest.approx(developed.ustar_ref, rel=0.01)


def test_log_law_profile(developed: Column) -> None:
    """u+ = (1/kappa) ln(y+) + B over the log region (y+ >= 20, y <= 0.2 H) within 1.0.

    Tolerance: Table I's constants imply kappa_eff = sqrt(sigma_eps (C_eps2 - C_eps1)
    sqrt(C_mu)) = 0.433, not 0.41 (0.36 in u+ over this range of ln y+), the log-law
    intercept itself is uncertain by ~0.3 (B = 5.0 ... 5.5), and one SPH particle spacing
    near the wall is 25 wall units; 1.0 is ~5 % of u+ here. The slope d u+/d ln y+ must
    match 1/kappa within 15 %.
    """
    c = developed
    z, u, _, _, _ = c.profile()
    us = c.ustar_ref
    yp = z * us / c.nu
    up = u / us
    sel = (yp >= 20) & (z <= 0.2 * c.depth)
    assert sel.sum() >= 6
    dev = up[sel] - (np.log(yp[sel]) / KAPPA + B)
    assert np.abs(dev).max() < 1.0, dev
    slope = np.polyfit(np.log(yp[sel]), up[sel], 1)[0]
    assert slope == pytest.approx(1 / KAPPA, rel=0.15)
    # not a trivially flat or plug profile: u rises by > 20 % across the log region
    assert up[sel][-1] > 1.2 * up[sel][0]


def test_k_eps_positive_without_clipping(developed: Column) -> None:
    _, _, k, e, nut = developed.profile()
    assert np.all(k > 0) and np.all(e > 0) and np.all(nut > 0)
    assert developed.clips == (0, 0)
    assert developed.arrays["keps_stats"][2] > 1000  # the clip unit did run every stage
    # log-layer equilibrium k = (tau / rho) / sqrt(C_mu), tau = rho u*^2 (1 - z/H), within
    # 10 % on rows 2..9 (the first row, on the wall function, sits ~40 % below: recorded
    # in docs/results/sph_usaw.md)
    z = developed.profile()[0]
    keq = developed.ustar_ref**2 * (1 - z / developed.depth) / 0.3
    np.testing.assert_allclose(k[1:9], keq[1:9], rtol=0.10)


def test_clipping_is_counted(one_thread) -> None:
    c = Column(depth=0.02, rows=8, ustar=0.01)
    R = c.rows
    c.set_rows(np.zeros(R), np.full(R, 1e-4), np.full(R, 1e-4))
    s = c.store
    s["k"][c.centre[2]] = -1e-6  # an unresolved start
    call_unit(ke.KEPS_CLIP, s.n, c.all, c.params)
    assert c.clips == (1, 0)
    assert s["k"][c.centre[2]] == c.params["keps_k_min"]
