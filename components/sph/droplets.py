"""Lone droplets: a fluid particle with no fluid or buffer neighbour is a drop in air.

Its density then means nothing the continuity equation could keep: with only wall
particles in its support (a drop thrown onto the dry beach, a film's last particle) every
approach to the wall raises it and every retreat lowers it, and the pressure that follows
pulls a drop in tension into the wall (whose own pressure is clipped at 0) while the
contact force pushes it back out: in the run-up scene a drop left behind the tongue
chattered on the bed at 1-2 m/s for half a second until its density fell to 0.75 rho0 and
the guard stopped the run. A drop in air is at the ambient pressure, so this unit gives
every fluid particle without a fluid or buffer neighbour p = 0 and rho = rho0 (its
predicted and half-step densities), before the walls and the forces see it; its weight
then rests on the wall's extrapolated pressure as a film's does. Mass is untouched.
The field ``lone`` is 1 on the particles reset at the last evaluation; the SPH service
reports their number as ``lone_droplets``.
"""

from __future__ import annotations

from numba import njit, prange

from .units import Model, Unit


@njit(cache=True, parallel=True, nogil=True)
def lone_droplets(n, nbr_start, nbr_j, wij, fij, kind, rho, rho_h, p, lone, rho0):
    for i in prange(n):
        lone[i] = 0.0
        if kind[i] != 0:
            continue
        alone = True
        for k in range(nbr_start[i], nbr_start[i + 1]):
            if kind[nbr_j[k]] != 1:
                alone = False
                break
        if alone:
            rho[i] = rho0
            rho_h[i] = rho0
            p[i] = 0.0
            lone[i] = 1.0


LONE = Unit("lone_droplets", lone_droplets, phase="pair", reads=("kind",),
            writes=("rho", "rho_h", "p", "lone"), params=("rho0",), fields=(("lone", 0.0),),
            doc=__doc__, symbols=False)
MODEL = Model("droplets", units={"state": (LONE,)})
