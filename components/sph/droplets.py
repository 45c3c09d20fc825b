"""Lone droplets: a fluid particle with no fluid or buffer neighbour is a drop in air.

A drop in air is never in tension. Its density means nothing the continuity equation
could keep: with only wall particles in its support (a drop thrown onto the dry beach, a
film's last particle) every approach to the wall raises it and every retreat lowers it,
and a drop in tension is pulled into the wall (whose own pressure is clipped at 0) while
the contact force pushes it back out: in the run-up scene a drop left behind the tongue
chattered on the bed at 1-2 m/s for half a second until its density fell to 0.75 rho0
and the guard stopped the run. This unit gives every fluid particle without a fluid or
buffer neighbour rho >= rho0 and p >= 0 (its predicted and half-step densities too),
before the walls and the forces see it. Compression is kept: a drop flying at a wall
still meets the pressure it builds against it (resetting it to rho0 as well let a drop
sliding up the frictionless beach at 2 m/s through the far wall, with only the contact
force, built for 0.1 c0, to stop it). Mass is untouched. The field ``lone`` is 1 on the
particles seen alone at the last evaluation; the SPH service reports their number as
``lone_droplets``.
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
            if rho[i] < rho0:
                rho[i] = rho0
                p[i] = 0.0
            if rho_h[i] < rho0:
                rho_h[i] = rho0
            lone[i] = 1.0


LONE = Unit("lone_droplets", lone_droplets, phase="pair", reads=("kind",),
            writes=("rho", "rho_h", "p", "lone"), params=("rho0",), fields=(("lone", 0.0),),
            doc=__doc__, symbols=False)
MODEL = Model("droplets", units={"state": (LONE,)})
