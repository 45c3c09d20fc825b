"""Laminar Poiseuille flow between USAW plates, through the core as it is.

The core's Poiseuille scene (body force, periodic, 20 particles across, h = 1.5 dr) with
``walls = "usaw"``: the scheme routes ``sph.viscosity = "laminar"`` to
``usaw.laminar.MODEL`` (gamma-renormalised Morris operator + wall shear,
``scheme.WALL_VISCOSITY``) and that model's ``derive`` bounds the viscous time step by
``VISCOUS_DT_FACTOR h^2/nu`` (``visc_dt_factor``). Oracle: the Morris et al. (1997)
start-up series; tolerance 2 % of u_max. With free-slip walls the wall shear
is off and the body force accelerates the whole channel uniformly (u = F t).
"""

from __future__ import annotations

import numpy as np
import pytest

from components.sph.params import params_from_scene
from components.sph.solver import Solver
from components.sph.usaw import laminar
from validation.sph.cases import poiseuille_analytic
from validation.sph.scenes import poiseuille_scene

H, NU, F = 1e-3, 1e-6, 1e-4
UMAX = F * H * H / (8 * NU)


def scene(n_across: int = 20, **sph) -> dict:
    """The core's Poiseuille channel (validation/sph/scenes.py) between USAW plates."""
    return poiseuille_scene(n_across, H=H, nu=NU, F=F, walls="usaw", **sph)


def test_scheme_routes_laminar_to_the_usaw_operator() -> None:
    s = Solver(params_from_scene(scene()))
    names = [u.name for u in s.scheme.stages["forces"]]
    assert "usaw_laminar_viscosity" in names and "laminar_viscosity" not in names
    assert s.scheme.params["visc_dt_factor"] == laminar.VISCOUS_DT_FACTOR
    assert s.scheme.params["keps_wall_shear"] == 1.0
    assert s.scheme.params["usaw_laminar_wall"] == 0.0  # the wall shear is applied once
    h = s.p.h
    assert s.integ.limits["viscous"] == pytest.approx(0.05 * h * h / NU)
    assert s.dt <= 0.05 * h * h / NU * (1 + 1e-12)


def test_free_slip_usaw_laminar_has_no_wall_shear() -> None:
    """No shear at either plate: the body force accelerates every particle, u = F t."""
    s = Solver(params_from_scene(scene(slip="free-slip")))
    assert s.scheme.params["keps_wall_shear"] == 0.0
    t_end = 0.01
    s.advance(t_end)
    st = s.store
    n = st.n_owned
    fl = st.kind[:n] == 0
    u = st["u"][:n][fl]
    assert np.abs(u - F * t_end).max() < 0.02 * F * t_end, (u.min(), u.max(), F * t_end)


@pytest.mark.parametrize("t_end", [0.05, 0.3])
def test_usaw_poiseuille_profile(t_end: float) -> None:
    s = Solver(params_from_scene(scene()))
    s.advance(t_end)
    st = s.store
    n = st.n_owned
    fl = st.kind[:n] == 0
    z, u = st["z"][:n][fl], st["u"][:n][fl]
    err = np.abs(u - poiseuille_analytic(z, t_end, H=H, nu=NU, F=F)).max() / UMAX
    print(f"\n[usaw poiseuille] t={t_end} max|u-u_a|/u_max={err:.5f}")
    assert err < 0.02, err
    assert z.min() > 0.0 and z.max() < H
