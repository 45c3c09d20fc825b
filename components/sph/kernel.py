"""Wendland C2 kernel in 2-D (Wendland 1995; Dehnen & Aly 2012 normalisation).

    W(r, h) = 7 / (4 pi h^2) (1 - q/2)^4 (2 q + 1),   q = r / h,   support r < 2 h

and its radial derivative dW/dr = -5 q 7/(4 pi h^3) (1 - q/2)^3, so that

    grad_i W_ij = F_ij (x_i - x_j),   F_ij = (dW/dr) / r = -35 / (4 pi h^4) (1 - q/2)^3,

a form with no division by r (finite at r = 0, <= 0 everywhere). The default ``h_over_dr``
= 2.0 gives about 50 particles inside the support of a square lattice (pi 4^2); 1.3 gives
about 21, too few for waves (``sph.h_over_dr`` in options.py).
"""

from __future__ import annotations

import math

from numba import njit

SUPPORT = 2.0  # kernel radius in units of h
NAME = "wendland_c2"


def alpha(h: float) -> float:
    """Normalisation 7 / (4 pi h^2)."""
    return 7.0 / (4.0 * math.pi * h * h)


@njit(cache=True, inline="always")
def w_of_r(r: float, h: float) -> float:
    q = r / h
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    t2 = t * t
    return 7.0 / (4.0 * math.pi * h * h) * t2 * t2 * (2.0 * q + 1.0)


@njit(cache=True, inline="always")
def f_of_r(r: float, h: float) -> float:
    """(dW/dr)/r, so grad_i W = f * (x_i - x_j)."""
    q = r / h
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    return -35.0 / (4.0 * math.pi * h * h * h * h) * t * t * t


@njit(cache=True, inline="always")
def dwdr(r: float, h: float) -> float:
    return f_of_r(r, h) * r


# The pair symbols as the neighbour search stores them and the units that compute them
# in place evaluate them (the same operations, so the same bits): t = 1 - q/2 of a pair
# at separation (dx, dz), W = cw t^4 (5 - 4 t) (2q + 1 = 5 - 4t) and F = cf t^3, with
# cw = 7 / (4 pi h^2) and cf = -35 / (4 pi h^4) (:func:`symbol_constants`).
@njit(cache=True, inline="always")
def pair_t(dx: float, dz: float, inv_h: float) -> float:
    return 1.0 - 0.5 * math.sqrt(dx * dx + dz * dz) * inv_h


@njit(cache=True, inline="always")
def w_of_t(t: float, cw: float) -> float:
    t3 = t * t * t
    return cw * t3 * t * (5.0 - 4.0 * t)


@njit(cache=True, inline="always")
def f_of_t(t: float, cf: float) -> float:
    t3 = t * t * t
    return cf * t3


@njit(cache=True, inline="always")
def symbol_constants(h: float) -> tuple[float, float, float]:
    """(1 / h, cw, cf) of :func:`pair_t`, :func:`w_of_t`, :func:`f_of_t`."""
    return 1.0 / h, 7.0 / (4.0 * math.pi * h * h), -35.0 / (4.0 * math.pi * h * h * h * h)


def neighbours_on_lattice(h_over_dr: float) -> float:
    """Expected particles inside the support on a square lattice (area estimate)."""
    return math.pi * (SUPPORT * h_over_dr) ** 2
