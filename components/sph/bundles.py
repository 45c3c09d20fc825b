"""Argument bundles of the SPH kernels: named tuples of arrays and scalars.

A kernel takes a handful of bundles instead of one positional argument per array. A
``collections.namedtuple`` whose members are arrays and scalars is a numba (named,
heterogeneous) tuple, so ``a.x[i]`` compiles to the same code as a separate argument
``x[i]``. The kernels copy the members they use into locals before the loops, one
assignment per member (``x = a.x``): numba's parallel loops (0.68) drop the stores into an
array that was bound by unpacking a tuple (``x, y = a``, or ``a, b, c, d = t.a, t.b, ...``
which Python compiles to a tuple unpack), so the results would silently stay zero. The
classes are
defined here, at module level, because numba's on-disk cache (``cache=True``) pickles a
signature's tuple types by module and name.

Equation units (``units.py``) name their bundles in ``Unit.bundles``; the scheme fills
each member from the unit's declared ``reads``/``writes``/``params`` by member name, so a
bundle's members are exactly those names. Calling a bundled unit:

* ``phase="particle"``: ``kernel(n, *bundles)``;
* ``phase="pair"``:     ``kernel(n, pairs, *bundles)``, ``pairs`` a :data:`Pairs`.

The comment above each class says what its members mean (particle fields as in
``units.py``; the ``usaw_*`` arrays are registered by ``usaw/model.py``'s setup).
"""

from __future__ import annotations

from collections import namedtuple

# -- neighbour structure --------------------------------------------------------------
# CSR pair arrays of neighbours.NeighbourSearch: nbr_start[i] .. nbr_start[i+1] index
# nbr_j (int32), wij = W(r_ij), fij with grad_i W_ij = fij (x_i - x_j)
Pairs = namedtuple("Pairs", ("nbr_start", "nbr_j", "wij", "fij"))
# cell grid for point queries: grid = (x0, z0, cs, ncx, ncz) float64[5], cell_start
# [ncell + 1], cell_order (particles sorted by cell); the names of NeighbourSearch.arrays()
CellGrid = namedtuple("CellGrid", ("grid", "cell_start", "cell_order"))
# the cell lists the pair search walks: ncx, ncz cells (int), cell[i] of each particle,
# cell_start, order, and the positions in cell order xs, zs
CellLists = namedtuple("CellLists", ("ncx", "ncz", "cell", "cell_start", "order", "xs", "zs"))

# -- particle arrays (unit members: the store's field names) --------------------------
# what a kernel sum at a point reads (point_sums.point_moments)
PointFields = namedtuple("PointFields", ("kind", "x", "z", "m", "rho"))
# wcsph_forces: state read + drho, au, aw written
ForceArrays = namedtuple("ForceArrays", ("kind", "x", "z", "u", "w", "ut", "wt", "m", "rho",
                                         "p", "drho", "au", "aw"))
# artificial / laminar viscosity: state read (ut, wt: the velocity a wall shows) + au, aw
ViscousArrays = namedtuple("ViscousArrays", ("kind", "x", "z", "u", "w", "ut", "wt", "m",
                                             "rho", "au", "aw"))
# delta-SPH: state read + drho
DeltaArrays = namedtuple("DeltaArrays", ("kind", "z", "m", "rho", "drho"))
# dummy walls: fluid state and wall mirror points read; p, rho, ut, wt of walls written
AdamiArrays = namedtuple("AdamiArrays", ("kind", "x", "z", "u", "w", "m", "xm", "zm", "p",
                                         "rho", "ut", "wt"))
# dummy-wall friction: fluid state and wall mirror points read; au, aw added to
FrictionArrays = namedtuple("FrictionArrays", ("kind", "x", "z", "u", "w", "m", "xm", "zm",
                                               "au", "aw"))

# -- scalar constants (unit members: the scheme's parameter names) --------------------
# delta-SPH with its hydrostatic correction
DeltaConsts = namedtuple("DeltaConsts", ("delta", "h", "c0", "rho0", "B", "xi", "g",
                                         "delta_hydro"))
# viscosity of the fused force loop: alpha (artificial) and nu (laminar), 0 = off
FusedVisc = namedtuple("FusedVisc", ("fused_alpha", "fused_nu"))
ArtViscConsts = namedtuple("ArtViscConsts", ("alpha", "h", "c0"))
LaminarConsts = namedtuple("LaminarConsts", ("nu", "h"))
# hydrostatic wall extrapolation and the inverse Tait law: body force (gx, gz), rho0, B, xi
Hydro = namedtuple("Hydro", ("gx", "gz", "rho0", "B", "xi"))
# dummy-wall friction (wall_friction.py): on/off, 1 / L_w, roughness, nu, dr, h, rho0
FrictionConsts = namedtuple("FrictionConsts", ("friction_on", "friction_norm", "friction_ks",
                                               "nu", "dr", "h", "rho0"))

# -- USAW walls and the k-epsilon wall functions --------------------------------------
# segment cell list (usaw/segment_cells.py): grid = (x0, z0, cs, ncx, ncz), cell start,
# segment indices by cell
SegGrid = namedtuple("SegGrid", ("usaw_grid", "usaw_cstart", "usaw_csegs"))
# wall segments: end points, inward unit normal, length
Segments = namedtuple("Segments", ("usaw_sx0", "usaw_sz0", "usaw_sx1", "usaw_sz1", "usaw_snx",
                                   "usaw_snz", "usaw_slen"))
# the (particle, segment) pair store (rows, K): segment index, |grad gamma_as| (1/m),
# signed distance d_as (m), pairs per particle
SegPairs = namedtuple("SegPairs", ("usaw_pair_seg", "usaw_pair_gw", "usaw_pair_dist",
                                   "usaw_pair_count"))
# what a gamma operator reads: gamma_a, the pair store and the segment normals
GammaPairs = namedtuple("GammaPairs", ("gamma", "usaw_pair_seg", "usaw_pair_gw",
                                       "usaw_pair_dist", "usaw_pair_count", "usaw_snx",
                                       "usaw_snz"))
# USAW vertex state: vertex -> segment links (float, -1 = none) read; p, rho of vertices and
# the per-segment wall values (nseg, 2) written
VertexArrays = namedtuple("VertexArrays", ("kind", "x", "z", "usaw_vseg_in", "usaw_vseg_out",
                                           "p", "rho", "usaw_seg_p", "usaw_seg_rho"))
# USAW renormalisation: state read, rates written (drho, dgamma and the accelerations)
RenormArrays = namedtuple("RenormArrays", ("kind", "u", "w", "rho", "p", "au", "aw", "drho",
                                           "dgamma"))
# a velocity read and the accelerations written (wall shear terms)
VelAccel = namedtuple("VelAccel", ("kind", "u", "w", "au", "aw"))
# wall distance floor usaw_dmin * dr, and the molecular viscosity nu
WallDist = namedtuple("WallDist", ("nu", "dr", "usaw_dmin"))
# wall-law constants (turbulence/wall_function.py): kappa, smooth B, roughness ks, rough B
WallLaw = namedtuple("WallLaw", ("kappa", "keps_B", "keps_ks", "keps_B_rough"))
# k-epsilon model constants (Table I)
KepsConsts = namedtuple("KepsConsts", ("c_eps1", "c_eps2", "sigma_k", "sigma_eps"))
# k-epsilon rates: state read; dk, deps and the diagnostics keps_P, keps_ustar written
KepsArrays = namedtuple("KepsArrays", ("kind", "x", "z", "u", "w", "m", "rho", "k", "eps",
                                       "nu_t", "dk", "deps", "keps_P", "keps_ustar"))
# k-epsilon (and USAW laminar) viscous term: state read; au, aw written
KepsViscArrays = namedtuple("KepsViscArrays", ("kind", "x", "z", "u", "w", "m", "rho", "nu_t",
                                               "au", "aw"))

# -- multi-value returns ----------------------------------------------------------------
# kernel sums at a point (point_sums.point_moments): S, (Sx, Sz), (Sxx, Sxz, Szz), A0, (Ax,
# Az), B0, (Bx, Bz), C0
Moments = namedtuple("Moments", ("s", "sx", "sz", "sxx", "sxz", "szz", "a0", "ax", "az", "b0",
                                 "bx", "bz", "c0"))
# bounding box of the active particles
Box = namedtuple("Box", ("x_lo", "x_hi", "z_lo", "z_hi"))
