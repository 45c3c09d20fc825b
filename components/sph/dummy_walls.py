"""Dummy-particle walls (Adami, Hu & Adams 2012, J. Comput. Phys. 231), ``walls = "dummy"``.

Layers of fixed wall particles (kind 1, spacing dr, at least the kernel support thick) lie
behind every wall. Each step, before the pair sums, every wall particle w gets from its
fluid neighbours f (Shepard sums, W_wf = W(r_w - r_f)):

    p_w   = [sum_f p_f W_wf + (g - a_w) . sum_f rho_f (r_w - r_f) W_wf] / sum_f W_wf
    rho_w = rho0 (1 + p_w / B)^(1/xi)                        (inverse Tait)

(Adami's eq. 27 with a_w = 0 for fixed walls), with one limit: p_w >= 0, a wall is never
in tension, because no adhesion is modelled. Without it a wall particle above the water
line (with h/dr = 2 those up to 4 dr above the surface see fluid) gets a negative p_w from
the body-force term, and so does one beside surface fluid in tension as a standing wave's
trough leaves a vertical wall: the wall pulls fluid in, and a surface particle through it.
Where p_w >= 0 nothing changes. (Clipping the fluid-wall pair term at 0 in the momentum
equation instead also stops the pull but injects energy: the dam break's energy budget
grows by 2.4e-4, over its 1e-4 test bound.)

The velocity viscous terms see, ``(ut, wt)``:

* no-slip: ``2 v_wall - v(m_w)``, v(m_w) the fluid velocity interpolated to first order
  (linear moving least squares over the fluid neighbours) at the mirror image m_w of the
  wall particle across the nearest wall point (as the fixed ghost particles of Marrone et
  al. 2011 and mDBC, English et al. 2022). Adami's own choice, the Shepard average around
  w itself, sees fluid at ~1 dr from the wall for every layer and so under-represents the
  shear for the deeper layers (laminar Poiseuille flow 4 % too fast at h/dr = 1.3, 20
  particles across); the mirror value is the linear extrapolation no-slip needs. Without
  fluid near the mirror point Adami's average is used.
* free-slip: Adami's Shepard average v~_w (no shear against the wall).

Continuity sees the wall's own velocity ``(u, w)`` (zero for fixed walls). A wall particle
without fluid neighbours keeps p = 0, rho = rho0. Which lattice nodes become wall
particles is in ``geometry.py``; ``setup`` computes the mirror points ``xm zm`` once.

A short-range contact force (``wall_contact.py``, ``sph.wall_contact_range``) holds the
particles the mirrored pressure cannot: films at a few pascals, particles in tension. The
wall law's friction on free-slip walls is ``wall_friction.py`` (``sph.wall_friction``).

``adami_walls`` arguments (``bundles.py``): ``pairs`` the pair arrays; ``a`` an
``AdamiArrays`` (kind x z u w m, the mirror points xm zm read; p rho ut wt of the walls
written); ``cg`` the ``CellGrid`` of the current cell lists (for the mirror-point MLS
query); ``c`` a ``Hydro`` (gx gz rho0 B xi); ``noslip`` (1 no-slip, 0 free-slip) and the
smoothing length ``h``.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from .bundles import AdamiArrays, CellGrid, Hydro, PointFields
from .eos import density_of
from .geometry import nearest_on_segments
from .kernel import pair_t, symbol_constants, w_of_t
from .point_sums import point_moments
from .units import Model, Unit
from .wall_contact import CONTACT
from .wall_contact import check as contact_check
from .wall_contact import derive as contact_derive
from .wall_friction import FRICTION
from .wall_friction import check as friction_check
from .wall_friction import derive as friction_derive


@njit(cache=True, inline="always")
def mirror_velocity(px, pz, cg, pf, u, w, h):
    """First-order (linear MLS) interpolation of fluid (u, w) at (px, pz); ``cg`` a
    ``CellGrid``, ``pf`` the ``PointFields`` of the particles.

    Returns (ok, u, w); falls back to the Shepard value when the 3 x 3 moment matrix is
    ill-conditioned (few fluid neighbours), ok = False without fluid at all.
    """
    a00, a01, a02, a11, a12, a22, bu0, bu1, bu2, bw0, bw1, bw2, _ = point_moments(
        px, pz, cg, pf, u, w, u, 0, 2, 0, 1, h)
    if a00 <= 0.0:
        return False, 0.0, 0.0
    # cofactors of the symmetric 3x3 matrix; first row of the inverse
    c00 = a11 * a22 - a12 * a12
    c01 = a02 * a12 - a01 * a22
    c02 = a01 * a12 - a02 * a11
    det = a00 * c00 + a01 * c01 + a02 * c02
    scale = a00 * (a11 * a22)
    if scale > 0.0 and det > 1e-3 * scale:
        uu = (c00 * bu0 + c01 * bu1 + c02 * bu2) / det
        ww = (c00 * bw0 + c01 * bw1 + c02 * bw2) / det
        return True, uu, ww
    return True, bu0 / a00, bw0 / a00


@njit(cache=True, parallel=True, nogil=True)
def adami_walls(n, pairs, a, cg, c, noslip, h):
    nbr_start = pairs.nbr_start
    nbr_j = pairs.nbr_j
    inv_h, cw, _ = symbol_constants(h)
    kind = a.kind
    x = a.x
    z = a.z
    u = a.u
    w = a.w
    m = a.m
    xm = a.xm
    zm = a.zm
    p = a.p
    rho = a.rho
    ut = a.ut
    wt = a.wt
    gx = c.gx
    gz = c.gz
    rho0 = c.rho0
    B = c.B
    xi = c.xi
    pf = PointFields(kind, x, z, m, rho)
    for i in prange(n):
        if kind[i] != 1:
            continue
        sw = 0.0
        sp = 0.0
        su = 0.0
        sv = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            if kind[j] == 1:
                continue
            wk = w_of_t(pair_t(x[i] - x[j], z[i] - z[j], inv_h), cw)  # the symbol wij
            sw += wk
            sp += (p[j] + rho[j] * (gx * (x[i] - x[j]) + gz * (z[i] - z[j]))) * wk
            su += u[j] * wk
            sv += w[j] * wk
        if sw > 0.0:
            pw = sp / sw
            pw = max(pw, 0.0)   # walls never in tension: module notes
            p[i] = pw
            rho[i] = density_of(pw, rho0, B, xi)
            uf = su / sw
            wf = sv / sw
        else:
            p[i] = 0.0
            rho[i] = rho0
            uf = u[i]
            wf = w[i]
        if noslip != 0.0:
            ok, mu, mv = mirror_velocity(xm[i], zm[i], cg, pf, u, w, h)
            if ok:
                uf = mu
                wf = mv
            ut[i] = 2.0 * u[i] - uf
            wt[i] = 2.0 * w[i] - wf
        else:
            ut[i] = uf
            wt[i] = wf


def setup(store, geometry, params) -> dict[str, np.ndarray]:
    """Mirror points of the wall particles across the nearest wall point."""
    n = store.n
    wall = store.kind[:n] == 1
    xw = store["x"][:n][wall]
    zw = store["z"][:n][wall]
    qx, qz = nearest_on_segments(xw, zw, geometry.seg)
    store["xm"][:n][wall] = 2.0 * qx - xw
    store["zm"][:n][wall] = 2.0 * qz - zw
    return {}


ADAMI = Unit("adami_walls", adami_walls, phase="pair",
             reads=("kind", "x", "z", "u", "w", "m", "xm", "zm", "grid", "cell_start",
                    "cell_order"),
             writes=("p", "rho", "ut", "wt"),
             params=("gx", "gz", "rho0", "B", "xi", "noslip", "h"),
             fields=(("xm", 0.0), ("zm", 0.0)),
             bundles=(AdamiArrays, CellGrid, Hydro, "noslip", "h"), doc=__doc__,
             symbols=False)


def derive(params) -> dict[str, float]:
    return {**contact_derive(params), **friction_derive(params)}


def check(params) -> list[str]:
    return contact_check(params) + friction_check(params)


# the contact force (wall_contact.py) and the friction (wall_friction.py) run after the
# pair sums, so the fused force loop (scheme.FUSIONS) still matches the core forces stage
MODEL = Model("dummy", units={"walls": (ADAMI,), "post": (CONTACT, FRICTION)}, setup=setup,
              derive=derive, check=check)
