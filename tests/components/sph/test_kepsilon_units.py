"""k-epsilon units alone: wall function, laminar limit, state unit, production."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_usaw_operators import Lattice

from components.sph.turbulence import kepsilon as ke
from components.sph.turbulence.wall_function import YPLUS_C, friction_velocity
from components.sph.units import call_unit
from components.sph.usaw.operators import USAW_NOSLIP
from components.sph.viscosity import LAMINAR

KAPPA, B = 0.41, 5.2
NU = 1e-6


@pytest.mark.parametrize("ustar, d", [(0.02, 0.01), (0.05, 0.002), (0.003, 0.05)])
def test_friction_velocity_inverts_the_log_law(ustar: float, d: float) -> None:
    yplus = d * ustar / NU
    assert yplus > YPLUS_C
    ut = ustar * (math.log(yplus) / KAPPA + B)
    assert friction_velocity(ut, d, NU, KAPPA, B, 0.0, 8.5) == pytest.approx(ustar, rel=1e-12)


def test_friction_velocity_sublayer_and_rough() -> None:
    d, ut = 1e-4, 0.01  # y+ = sqrt(ut d / nu) = 1 -> linear law u+ = y+
    us = friction_velocity(ut, d, NU, KAPPA, B, 0.0, 8.5)
    assert us == pytest.approx(math.sqrt(NU * ut / d), rel=1e-14)
    ks, d, us_ref = 0.001, 0.02, 0.03  # fully rough: u+ = ln(d/ks)/kappa + 8.5
    ut = us_ref * (math.log(d / ks) / KAPPA + 8.5)
    assert friction_velocity(ut, d, NU, KAPPA, B, ks, 8.5) == pytest.approx(us_ref, rel=1e-14)
    assert friction_velocity(0.0, d, NU, KAPPA, B, 0.0, 8.5) == 0.0


def keps_lattice() -> Lattice:
    L = Lattice()
    L.params.update(ke.derive(L.params))
    s = L.store
    for f, v in (("k", 0.0), ("eps", 1e-8), ("nu_t", 0.0), ("keps_P", 0.0),
                 ("keps_ustar", 0.0), ("dk", 0.0), ("deps", 0.0)):
        s.add_field(f, v)
    L.all = {**L.arrays, **s.arrays()}
    return L


def test_laminar_limit_k_zero_equals_laminar_with_noslip() -> None:
    """k = 0: nu_t = 0 and a slow flow sits in the viscous sublayer, so the k-epsilon
    momentum term must equal the laminar Morris sum (renormalised) plus the USAW laminar
    no-slip wall flux."""
    L = keps_lattice()
    s = L.store
    n = s.n
    z = s["z"][:n]
    fluid = s.kind[:n] == 0
    s["u"][:n] = np.where(fluid, 1e-3 * np.sin(40 * z) + 2e-4, 0.0)
    s["w"][:n] = np.where(fluid, 1e-4 * np.cos(30 * s["x"][:n]), 0.0)
    s["ut"][:n] = 0.0
    s["wt"][:n] = 0.0
    call_unit(ke.KEPS_STATE, n, L.all, L.params)
    assert np.all(s["nu_t"][:n] == 0.0)
    L.zero()
    call_unit(ke.KEPS_VISC, n, L.all, L.params, L.pairs)
    a_ke = np.stack([s["au"][:n], s["aw"][:n]])[:, fluid]
    L.zero()
    call_unit(LAMINAR, n, L.all, L.params, L.pairs)
    s["au"][:n] /= s["gamma"][:n]
    s["aw"][:n] /= s["gamma"][:n]
    L.params["usaw_laminar_wall"] = 1.0
    call_unit(USAW_NOSLIP, n, L.all, L.params)
    a_lam = np.stack([s["au"][:n], s["aw"][:n]])[:, fluid]
    scale = np.abs(a_lam).max()
    assert scale > 0
    np.testing.assert_allclose(a_ke, a_lam, atol=1e-9 * scale)
    # and the turbulence itself stays off: P = 0, dk = -eps
    L.zero()
    call_unit(ke.KEPS_RATES, n, L.all, L.params, L.pairs)
    assert np.all(s["keps_P"][:n][fluid] == 0.0)
    np.testing.assert_allclose(s["dk"][:n][fluid], -1e-8, rtol=1e-12)


def test_state_unit_modified_pressure_and_eddy_viscosity() -> None:
    n = 3
    arrays = {"kind": np.array([0, 0, 1], dtype=np.int32), "rho": np.full(n, 1000.0),
              "k": np.array([0.01, 0.04, 0.04]), "eps": np.array([0.001, 0.002, 0.002]),
              "p": np.array([100.0, 200.0, 300.0]), "nu_t": np.zeros(n)}
    call_unit(ke.KEPS_STATE, n, arrays, {"c_mu": 0.09})
    np.testing.assert_allclose(arrays["p"], [100 + 2 / 3 * 1000 * 0.01,
                                             200 + 2 / 3 * 1000 * 0.04, 300.0])
    np.testing.assert_allclose(arrays["nu_t"], [0.09 * 1e-4 / 1e-3, 0.09 * 16e-4 / 2e-3, 0.0])


def test_production_of_uniform_shear_away_from_walls() -> None:
    """u = a z over the bed: S^2 = a^2, P = nu_t a^2. The flow is slow enough to sit in
    the viscous sublayer, where the wall-law jump is the no-slip linear profile, so the
    gamma gradient with its wall term must be exact up to the lattice quadrature error
    down to the first row."""
    a = 3.0
    L = keps_lattice()
    s = L.store
    n = s.n
    s["u"][:n] = np.where(s.kind[:n] == 0, a * s["z"][:n], 0.0)
    s["k"][:n] = 1e-4
    s["eps"][:n] = 1e-5
    call_unit(ke.KEPS_STATE, n, L.all, L.params)
    L.zero()
    call_unit(ke.KEPS_RATES, n, L.all, L.params, L.pairs)
    z = s["z"][:n]
    x = s["x"][:n]
    band = (s.kind[:n] == 0) & (z < 0.04) & (np.abs(x) < 0.05)  # full support above
    assert band.sum() > 100
    assert s["keps_ustar"][:n][band].max() * 0.04 / L.params["nu"] < 11.06  # sublayer
    np.testing.assert_allclose(s["keps_P"][:n][band], 0.09 * 1e-8 / 1e-5 * a * a, rtol=0.02)
