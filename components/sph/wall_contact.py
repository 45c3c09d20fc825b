"""Short-range wall contact force of the dummy-particle walls (``sph.wall_contact_range``).

The Adami wall (``dummy_walls.py``) pushes fluid back only through the pressure it
mirrors, and that push vanishes with the pressure: in a thin film at a few pascals the
wall holds a particle with a force of the order of gravity, and a particle that has lost
its neighbours (negative own pressure, the wall clipped at p >= 0) is even drawn towards
it: in seed case B a film draining over the seaward top corner of a block at ~20 Pa
carries a particle dr/2 into the block without it, and a film sliding off a block in a
tank (tests/components/sph/test_wall_contact.py) goes through at the downstream corner at
-150 Pa, squeezed between two particles of the wall's first row. Pressure-free contact
forces are the usual remedy (Lennard-Jones walls, Monaghan 1994; Monaghan & Kajtar
2009); unlike those, this one acts only closer than ``r_c = wall_contact_range * dr``
(default 0.75, at most 0.8) to a wall particle, where no particle of a resolved flow is
-- the lattice starts at dr from the wall particles, and still water relaxed on a 1/3
slope comes to 0.83 dr of them (hence the cap) -- so it
leaves hydrostatics alone:

    a_i += K (1 - r/r_c)^2 (r_i - r_j) / r,    r = |r_i - r_j| < r_c,  j a wall particle

A central force of a potential, U(r) = K r_c / 3 (1 - r/r_c)^3 (zero force and stiffness
at r_c: it switches on without a jolt, and the leapfrog conserves its energy). The
narrowest way through the first wall row is midway between two of its particles, at dr/2
from both; with r_c > dr/2 the row is closed there by a barrier 2 U(dr/2), set to the
kinetic energy of the speed the weakly compressible model bounds the flow by,
v_c = 0.1 c0:  K = 3 v_c^2 / (4 r_c (1 - dr / (2 r_c))^3). (With r_c = dr/2 the row would
be open midway: the film in the test passed there.) For seed case B (c0 = 20 m/s,
dr = 5 mm) K = 2.2e4 m/s^2 at contact, a stiffness period of 2-3 ms against a step of
~0.1 ms; the integrator's 0.25 sqrt(h / |a|) limit applies while it acts. It stops
motion, it does not hold a steady push of any size: on the way through midway its
largest push is 0.059 K (1.3e3 m/s^2, 130 g, in case B), against ~500 m/s^2 for a film
particle at -2 500 Pa. ``wall_contact_range = 0`` switches it off.
"""
from __future__ import annotations

import math
from collections.abc import Mapping

from numba import njit, prange

from .options import DUMMY, plugin_defaults
from .units import Unit

DEFAULTS = plugin_defaults(DUMMY)  # contact_range
SPEED_OVER_C0 = 0.1  # v_c / c0: the first wall row stops a particle up to 0.1 c0


@njit(cache=True, parallel=True, nogil=True)
def wall_contact(n, nbr_start, nbr_j, wij, fij, kind, x, z, au, aw, contact_rc, contact_k):
    if contact_rc <= 0.0:
        return
    rc2 = contact_rc * contact_rc
    for i in prange(n):
        if kind[i] == 1:
            continue
        sx = 0.0
        sz = 0.0
        for k in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr_j[k]
            if kind[j] != 1:
                continue
            dx = x[i] - x[j]
            dz = z[i] - z[j]
            r2 = dx * dx + dz * dz
            if r2 >= rc2 or r2 == 0.0:
                continue
            r = math.sqrt(r2)
            s = 1.0 - r / contact_rc
            f = contact_k * s * s / r
            sx += f * dx
            sz += f * dz
        au[i] += sx
        aw[i] += sz


def derive(params: Mapping[str, float]) -> dict[str, float]:
    rc = params.get("contact_range", DEFAULTS["contact_range"]) * params["dr"]
    vc = SPEED_OVER_C0 * params["c0"]
    if rc <= 0.5 * params["dr"]:          # off (check() rejects 0 < range <= 1/2)
        return {"contact_rc": 0.0, "contact_k": 0.0}
    gap = 1.0 - 0.5 * params["dr"] / rc
    return {"contact_rc": rc, "contact_k": 0.75 * vc * vc / (rc * gap ** 3)}


def check(params: Mapping[str, float]) -> list[str]:
    r = params.get("contact_range", DEFAULTS["contact_range"])
    if 0.0 < r <= 0.5:        # the upper bound is the option's (components/sph/options.py)
        return [f"sph.wall_contact_range={r:g}: expected 0 (off) or above 0.5 (dr; at 1/2 "
                "or less the first wall row is open midway between its particles)"]
    return []


CONTACT = Unit("wall_contact", wall_contact, phase="pair", reads=("kind", "x", "z"),
               writes=("au", "aw"), params=("contact_rc", "contact_k"), doc=__doc__,
               symbols=False)
