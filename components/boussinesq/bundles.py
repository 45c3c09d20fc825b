"""Argument bundles of the wave-model right-hand-side kernels: named tuples (numba tuples).

A kernel takes a few bundles instead of one positional argument per array; the classes
live here, at module level, so numba's on-disk cache can pickle the signatures. Kernels
copy the members they use into locals, one assignment per member (``x = b.x``; see
``components/sph/bundles.py`` for why not ``x, y = b``).
"""

from __future__ import annotations

from collections import namedtuple

# the source and sponge terms of eta_t = ... + f(x) s_amp - w(x) eta: the source shape
# f, its amplitude at this time s_amp, the sponge damping rate w (1/s) per node
Forcing = namedtuple("Forcing", ("src", "s_amp", "damp"))
# finite-difference stencil data: the ghost rules at the left and right ends (grid.py),
# 1 / (12 dx) and 1 / (12 dx^2) of the 4th-order differences, gravity g
FDStencil = namedtuple("FDStencil", ("lg", "rg", "inv12dx", "inv12dx2", "g"))
# Nwogu's coefficients a1, a2, the nonlinear switch nl (1 on, 0 linearised) and the
# selective dissipation rate sigma (1/s, 0 off)
NwoguConsts = namedtuple("NwoguConsts", ("a1", "a2", "nl", "sigma"))
# Nwogu's work arrays on the extended (ghosted) grid: u, h u, eta, the flux M, U, and the
# dissipation's scratch
NwoguWork = namedtuple("NwoguWork", ("w_u", "w_hu", "w_eta", "w_M", "w_U", "w_4"))
# the fully nonlinear model's work arrays: extended u, h u, eta, M, P, V, scratch; and at
# the nodes u_x, (h u)_x, u_xx, (h u)_xx
FnlWork = namedtuple("FnlWork", ("w_u", "w_hu", "w_eta", "w_M", "w_P", "w_V", "w_4", "ax",
                                 "bx", "axx", "bxx"))
# the NLSW finite-volume work arrays: extended eta, u and their limited slopes; at the
# faces the HLL mass and momentum fluxes and the left/right depths
FVWork = namedtuple("FVWork", ("w_eta", "w_u", "s_eta", "s_u", "flux_m", "flux_q", "HL", "HR"))
