"""k-epsilon RANS closure for SPH with USAW walls (seed eqs. 1-4, Table I): ``MODEL``.

    dk/dt   = P - eps + (1/rho) div(mu_k grad k)
    deps/dt = eps/k (C_eps1 P - C_eps2 eps) + (1/rho) div(mu_eps grad eps)
    mu_T = C_mu rho k^2 / eps,  mu_k = mu + mu_T / sigma_k,  mu_eps = mu + mu_T / sigma_eps
    P = nu_T S^2,  S^2 = 2 S:S,  S = (grad u + grad u^T) / 2
    momentum: grad p~ with p~ = p + 2/3 rho k, and div((mu + mu_T) grad u)

Constants (Table I): C_mu 0.09, C_eps1 1.44, C_eps2 1.92, sigma_k 1.0, sigma_eps 1.3.

Discretisation (gamma operators of eq. 5; a fluid particle, b neighbours, s segments):

* grad u_a = -(1/gamma_a) sum_b V_b u_ab (x) grad W_ab + (1/gamma_a) sum_s A_as (x) gw_as n_s
  with the wall-law velocity jump A_as = J e_t + (u_a . n_s) n_s (wall_function.py: J is
  u*/kappa in the log layer, so the operator returns the log-law shear u*/(kappa d) at
  the particle, and J = u_t in the viscous sublayer, i.e. the no-slip linear profile).
* Laplacians in Morris form (1/gamma_a) sum_b m_b (mu_a + mu_b)/(rho_a rho_b) F_ab A_ab
  (F_ab = x_ab . grad W_ab / r^2), with the wall fluxes (eq. 6) -(1/gamma_a) sum_s gw_as
  (Q_a + Q_s)/rho_a, Q_a = Q_s the wall-law flux at the particle's distance d_as:
  momentum Q = rho u*^2 e_t (wall shear stress, weighted by ``keps_wall_shear``: 1 here,
  0 for free-slip walls under usaw/laminar.py), k: Q = 0, eps: Q = mu_eps d eps/dn with
  eps = u*^3 / (kappa d) (so the wall is a source of eps, as in the log layer).

Units: ``state`` KEPS_STATE (nu_t, p += 2/3 rho k after the EOS); ``forces`` KEPS_RATES
(dk, deps; also the production field ``keps_P`` and the friction velocity per particle
``keps_ustar``, the largest over its segments) and KEPS_VISC (turbulent viscous term and
wall shear); ``post`` KEPS_CLIP. Positivity: k and eps never go negative in a resolved
run (explicit sinks stay positive while dt < k/(C_eps2 eps)); if they would, KEPS_CLIP
raises them to ``keps_k_min``/``keps_eps_min`` and counts every event in
``keps_stats`` ([0] k clips, [1] eps clips, [2] evaluations, [3] min over fluid of
k/eps in s) — a nonzero count means the run was not resolved; nothing is hidden.

Requires ``sph.walls = "usaw"`` (its segment pair arrays), as GPUSPH allows k-epsilon
only with SA boundaries. SI units throughout; k in m2/s2, eps in m2/s3, nu_t in m2/s.

Kernel arguments of the pair units (``components/sph/bundles.py``): ``pairs`` the
particle pair arrays; ``a`` a ``KepsArrays`` (kind x z u w m rho k eps nu_t read; dk deps
added to, keps_P keps_ustar set) or a ``KepsViscArrays`` (kind x z u w m rho nu_t read;
au aw added to); ``wp`` a ``GammaPairs`` (gamma_a, the USAW pair store, segment normals);
``wd`` a ``WallDist`` (nu, dr, usaw_dmin: distances floored at usaw_dmin dr); ``kc`` the
``KepsConsts`` (c_eps1 c_eps2 sigma_k sigma_eps); ``law`` the ``WallLaw`` (kappa keps_B
keps_ks keps_B_rough); ``keps_wall_shear`` the weight of the wall-law shear.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numba import njit, prange

from components.sph.bundles import (
    GammaPairs,
    KepsArrays,
    KepsConsts,
    KepsViscArrays,
    WallDist,
    WallLaw,
)
from components.sph.options import KEPS, plugin_defaults
from components.sph.turbulence.wall_function import (
    B_ROUGH,
    B_SMOOTH,
    KAPPA,
    friction_velocity,
    wall_gradient_jump,
)
from components.sph.units import Model, Unit

CONSTANTS = {"c_mu": 0.09, "c_eps1": 1.44, "c_eps2": 1.92, "sigma_k": 1.0, "sigma_eps": 1.3}
# the wall-law constants, and the scene keys' defaults (keps_ks, keps_k_min, keps_eps_min,
# keps_k0, keps_eps0)
DEFAULTS = {"kappa": KAPPA, "keps_B": B_SMOOTH, "keps_B_rough": B_ROUGH,
            **plugin_defaults(KEPS)}


@njit(cache=True, parallel=True, nogil=True)
def keps_state(n, kind, rho, k, eps, p, nu_t, c_mu):
    for i in prange(n):
        if kind[i] == 1:
            continue
        e = eps[i]
        nu_t[i] = c_mu * k[i] * k[i] / e if e > 0.0 else 0.0
        p[i] += 2.0 / 3.0 * rho[i] * k[i]


@njit(cache=True, inline="always")
def _wall_pair(ua, wa, nx, nz, d, nu, kappa, b, ks, br):
    """(u*, J, e_tx, e_tz, u_n) for one (particle, segment) pair."""
    un = ua * nx + wa * nz
    tx = ua - un * nx
    tz = wa - un * nz
    ut = np.sqrt(tx * tx + tz * tz)
    if ut > 0.0:
        tx /= ut
        tz /= ut
    us = friction_velocity(ut, d, nu, kappa, b, ks, br)
    jump = wall_gradient_jump(ut, us, d, nu, kappa)
    return us, jump, tx, tz, un


@njit(cache=True, parallel=True, nogil=True)
def keps_rates(n, pairs, a, wp, wd, kc, law):
    nbr_start = pairs.nbr_start
    nbr_j = pairs.nbr_j
    fij = pairs.fij
    kind = a.kind
    x = a.x
    z = a.z
    u = a.u
    w = a.w
    m = a.m
    rho = a.rho
    k = a.k
    eps = a.eps
    nu_t = a.nu_t
    dk = a.dk
    deps = a.deps
    keps_P = a.keps_P
    keps_ustar = a.keps_ustar
    gamma = wp.gamma
    usaw_pair_seg = wp.usaw_pair_seg
    usaw_pair_gw = wp.usaw_pair_gw
    usaw_pair_dist = wp.usaw_pair_dist
    usaw_pair_count = wp.usaw_pair_count
    usaw_snx = wp.usaw_snx
    usaw_snz = wp.usaw_snz
    nu = wd.nu
    dr = wd.dr
    usaw_dmin = wd.usaw_dmin
    c_eps1 = kc.c_eps1
    c_eps2 = kc.c_eps2
    sigma_k = kc.sigma_k
    sigma_eps = kc.sigma_eps
    kappa = law.kappa
    keps_B = law.keps_B
    keps_ks = law.keps_ks
    keps_B_rough = law.keps_B_rough
    dmin = usaw_dmin * dr
    for a in prange(n):
        if kind[a] == 1:
            continue
        ra = rho[a]
        nka = ra * (nu + nu_t[a] / sigma_k)
        nea = ra * (nu + nu_t[a] / sigma_eps)
        gxx = 0.0
        gxz = 0.0
        gzx = 0.0
        gzz = 0.0
        lk = 0.0
        le = 0.0
        for q in range(nbr_start[a], nbr_start[a + 1]):
            b = nbr_j[q]
            if kind[b] == 1:
                continue
            rb = rho[b]
            f = fij[q]
            dx = x[a] - x[b]
            dz = z[a] - z[b]
            vb = m[b] / rb
            du = u[a] - u[b]
            dw = w[a] - w[b]
            gxx -= vb * du * f * dx
            gxz -= vb * du * f * dz
            gzx -= vb * dw * f * dx
            gzz -= vb * dw * f * dz
            c = m[b] * f / (ra * rb)
            lk += c * (nka + rb * (nu + nu_t[b] / sigma_k)) * (k[a] - k[b])
            le += c * (nea + rb * (nu + nu_t[b] / sigma_eps)) * (eps[a] - eps[b])
        wle = 0.0
        usmax = 0.0
        for q in range(usaw_pair_count[a]):
            s = usaw_pair_seg[a, q]
            nx = usaw_snx[s]
            nz = usaw_snz[s]
            gw = usaw_pair_gw[a, q]
            d = max(usaw_pair_dist[a, q], dmin)
            us, jump, tx, tz, un = _wall_pair(u[a], w[a], nx, nz, d, nu, kappa, keps_B,
                                              keps_ks, keps_B_rough)
            ax = jump * tx + un * nx
            az = jump * tz + un * nz
            gxx += ax * nx * gw
            gxz += ax * nz * gw
            gzx += az * nx * gw
            gzz += az * nz * gw
            # eps wall flux Q = mu_eps d eps/dn, eps = u*^3/(kappa d): -(2/rho) gw Q
            wle += 2.0 * gw * (nea / ra) * us * us * us / (kappa * d * d)
            usmax = max(usmax, us)
        ig = 1.0 / gamma[a]
        gxx *= ig
        gxz *= ig
        gzx *= ig
        gzz *= ig
        sxz = 0.5 * (gxz + gzx)
        s2 = 2.0 * (gxx * gxx + gzz * gzz + 2.0 * sxz * sxz)
        prod = nu_t[a] * s2
        keps_P[a] = prod
        keps_ustar[a] = usmax
        ka = k[a]
        ea = eps[a]
        dk[a] += prod - ea + lk * ig
        if ka > 0.0:
            deps[a] += ea / ka * (c_eps1 * prod - c_eps2 * ea) + (le + wle) * ig
        else:
            deps[a] += (le + wle) * ig


@njit(cache=True, parallel=True, nogil=True)
def keps_viscous(n, pairs, a, wp, wd, law, keps_wall_shear):
    nbr_start = pairs.nbr_start
    nbr_j = pairs.nbr_j
    fij = pairs.fij
    kind = a.kind
    u = a.u
    w = a.w
    m = a.m
    rho = a.rho
    nu_t = a.nu_t
    au = a.au
    aw = a.aw
    gamma = wp.gamma
    usaw_pair_seg = wp.usaw_pair_seg
    usaw_pair_gw = wp.usaw_pair_gw
    usaw_pair_dist = wp.usaw_pair_dist
    usaw_pair_count = wp.usaw_pair_count
    usaw_snx = wp.usaw_snx
    usaw_snz = wp.usaw_snz
    nu = wd.nu
    dr = wd.dr
    usaw_dmin = wd.usaw_dmin
    kappa = law.kappa
    keps_B = law.keps_B
    keps_ks = law.keps_ks
    keps_B_rough = law.keps_B_rough
    dmin = usaw_dmin * dr
    for a in prange(n):
        if kind[a] == 1:
            continue
        ra = rho[a]
        mua = ra * (nu + nu_t[a])
        sx = 0.0
        sz = 0.0
        for q in range(nbr_start[a], nbr_start[a + 1]):
            b = nbr_j[q]
            if kind[b] == 1:
                continue
            rb = rho[b]
            c = m[b] * (mua + rb * (nu + nu_t[b])) / (ra * rb) * fij[q]
            sx += c * (u[a] - u[b])
            sz += c * (w[a] - w[b])
        fx = 0.0
        fz = 0.0
        for q in range(usaw_pair_count[a]):
            s = usaw_pair_seg[a, q]
            d = max(usaw_pair_dist[a, q], dmin)
            us, _, tx, tz, _ = _wall_pair(u[a], w[a], usaw_snx[s], usaw_snz[s], d, nu, kappa,
                                          keps_B, keps_ks, keps_B_rough)
            c = 2.0 * keps_wall_shear * usaw_pair_gw[a, q] * us * us
            fx += c * tx
            fz += c * tz
        ig = 1.0 / gamma[a]
        au[a] += (sx - fx) * ig
        aw[a] += (sz - fz) * ig


@njit(cache=True, nogil=True)
def keps_clip(n, kind, k, eps, k_h, eps_h, keps_stats, keps_k_min, keps_eps_min):
    ck = 0
    ce = 0
    tmin = np.inf
    for i in range(n):
        if kind[i] == 1:
            continue
        if k[i] < keps_k_min or k_h[i] < keps_k_min:
            k[i] = max(k[i], keps_k_min)
            k_h[i] = max(k_h[i], keps_k_min)
            ck += 1
        if eps[i] < keps_eps_min or eps_h[i] < keps_eps_min:
            eps[i] = max(eps[i], keps_eps_min)
            eps_h[i] = max(eps_h[i], keps_eps_min)
            ce += 1
        tmin = min(tmin, k[i] / eps[i])
    keps_stats[0] += ck
    keps_stats[1] += ce
    keps_stats[2] += 1
    keps_stats[3] = tmin


_PAIRS = ("gamma", "usaw_pair_seg", "usaw_pair_gw", "usaw_pair_dist", "usaw_pair_count",
          "usaw_snx", "usaw_snz")
_WALL_LAW = ("kappa", "keps_B", "keps_ks", "keps_B_rough")

KEPS_STATE = Unit("keps_state", keps_state, phase="particle",
                  reads=("kind", "rho", "k", "eps"), writes=("p", "nu_t"), params=("c_mu",),
                  fields=(("k", 1e-6), ("eps", 1e-7), ("nu_t", 0.0), ("keps_P", 0.0),
                          ("keps_ustar", 0.0)), doc=__doc__)
KEPS_RATES = Unit("keps_rates", keps_rates, phase="pair",
                  reads=("kind", "x", "z", "u", "w", "m", "rho", "k", "eps", "nu_t", *_PAIRS),
                  writes=("dk", "deps", "keps_P", "keps_ustar"),
                  params=("nu", "dr", "usaw_dmin", "c_eps1", "c_eps2", "sigma_k", "sigma_eps",
                          *_WALL_LAW),
                  integrates=(("k", "dk"), ("eps", "deps")),
                  bundles=(KepsArrays, GammaPairs, WallDist, KepsConsts, WallLaw), doc=__doc__)
KEPS_VISC = Unit("keps_viscous", keps_viscous, phase="pair",
                 reads=("kind", "x", "z", "u", "w", "m", "rho", "nu_t", *_PAIRS),
                 writes=("au", "aw"), params=("nu", "dr", "usaw_dmin", *_WALL_LAW,
                                              "keps_wall_shear"),
                 bundles=(KepsViscArrays, GammaPairs, WallDist, WallLaw, "keps_wall_shear"),
                 doc=__doc__)
KEPS_CLIP = Unit("keps_clip", keps_clip, phase="particle",
                 reads=("kind",), writes=("k", "eps", "k_h", "eps_h", "keps_stats"),
                 params=("keps_k_min", "keps_eps_min"), doc=__doc__)


def derive(params: Mapping[str, float]) -> dict[str, float]:
    out = {k: float(params.get(k, v)) for k, v in {**CONSTANTS, **DEFAULTS}.items()}
    out["usaw_laminar_wall"] = 0.0  # the wall function replaces the laminar wall shear
    out["keps_wall_shear"] = 1.0  # weight of the wall-law shear in KEPS_VISC
    return out


def check(params: Mapping[str, float]) -> list[str]:
    e = []
    if "usaw_dmin" not in params:
        e.append("sph.viscosity='k-epsilon' needs sph.walls='usaw' (the wall functions "
                 "act on USAW wall segments)")
    return e


def setup(store, geometry, params: Mapping[str, float]) -> dict[str, np.ndarray]:
    errors = check(params)
    if errors:
        raise ValueError("; ".join(errors))
    n = store.n
    fl = store.kind[:n] != 1
    for f, key in (("k", "keps_k0"), ("eps", "keps_eps0")):
        v = float(params.get(key, DEFAULTS[key]))
        store[f][:n][fl] = v
        if f + "_h" in store.f:
            store[f + "_h"][:n][fl] = v
    return {"keps_stats": np.zeros(4)}


MODEL = Model("k-epsilon",
              units={"state": (KEPS_STATE,), "forces": (KEPS_RATES, KEPS_VISC),
                     "post": (KEPS_CLIP,)},
              setup=setup, derive=derive, check=check)
