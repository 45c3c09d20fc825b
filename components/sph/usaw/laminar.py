"""Laminar viscosity with USAW walls: the gamma-renormalised Morris operator (eq. 5 L).

    a_a += (1/gamma_a) sum_b m_b (mu_a + mu_b)/(rho_a rho_b) F_ab u_ab
           - (1/gamma_a) sum_s |grad gamma_as| (Q_a + Q_s)/rho_a,   Q = tau_w (no-slip)

This is the k-epsilon viscous unit (turbulence/kepsilon.py) with nu_T = 0: its wall
function is the linear (no-slip) law in the viscous sublayer and the log law beyond
y+ = 11.06, so it is the laminar no-slip wall shear wherever the flow is laminar.

The core selects ``MODEL`` for ``sph.viscosity = "laminar"`` when ``sph.walls = "usaw"``
(``scheme.WALL_VISCOSITY``; the core's LAMINAR sum is not gamma-renormalised, and the USAW
wall flux next to an unrenormalised sum is inaccurate), and ``derive`` lowers the core's
viscous time-step factor ``visc_dt_factor`` from 0.125 to ``VISCOUS_DT_FACTOR`` = 0.05:
the wall flux adds ~2 |grad gamma| nu / (gamma d) to the first row's damping rate, and
with 0.125 the explicit kick-drift-kick goes unstable next to USAW walls (a first-row
checkerboard in the Poiseuille case, docs/results/sph_usaw.md section 6c).

``sph.slip = "free-slip"`` drops the wall shear (``keps_wall_shear`` = 0): the Laplacian
is then the renormalised particle sum alone (zero shear flux through the wall).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from components.sph.turbulence.kepsilon import KEPS_VISC
from components.sph.turbulence.wall_function import B_ROUGH, B_SMOOTH, KAPPA
from components.sph.units import Model

VISCOUS_DT_FACTOR = 0.05

USAW_LAMINAR = dataclasses.replace(KEPS_VISC, name="usaw_laminar_viscosity",
                                   fields=(("nu_t", 0.0),))


def derive(params: Mapping[str, float]) -> dict[str, float]:
    return {"kappa": float(params.get("kappa", KAPPA)),
            "keps_B": float(params.get("keps_B", B_SMOOTH)),
            "keps_ks": 0.0,  # laminar: smooth walls (sph.wall_roughness is k-epsilon's key)
            "keps_B_rough": float(params.get("keps_B_rough", B_ROUGH)),
            "keps_wall_shear": float(params.get("noslip", 1.0)),
            "usaw_laminar_wall": 0.0,  # this unit applies the wall shear itself
            "visc_dt_factor": min(float(params.get("visc_dt_factor", VISCOUS_DT_FACTOR)),
                                  VISCOUS_DT_FACTOR)}


MODEL = Model("laminar-usaw", units={"forces": (USAW_LAMINAR,)}, derive=derive)
