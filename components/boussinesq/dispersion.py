"""Linear dispersion relations, wavenumber solvers and the discrete stability bound.

Nwogu (1993), z_alpha = beta h:  c^2/(g h) = (1 - (alpha + 1/3)(kh)^2) / (1 - alpha (kh)^2),
alpha = beta^2/2 + beta.  Airy: omega^2 = g k tanh(kh) (components/linear_waves.py).
Shallow water: c^2 = g h.
"""

from __future__ import annotations

import numpy as np

from components import linear_waves

from .grid import BETA

ALPHA = BETA**2 / 2 + BETA          # -0.390020
ALPHA1 = ALPHA + 1.0 / 3.0          # -0.056687


def omega_nwogu(k, h, g=9.81, alpha=ALPHA):
    kh2 = (np.asarray(k) * h) ** 2
    return np.asarray(k) * np.sqrt(g * h * (1 - (alpha + 1 / 3) * kh2) / (1 - alpha * kh2))


omega_airy = linear_waves.frequency


def omega_shallow(k, h, g=9.81):
    return np.asarray(k) * np.sqrt(g * h)


RELATIONS = {"nwogu": omega_nwogu, "airy": omega_airy, "shallow": omega_shallow}


def wavenumber(omega: float, h: float, g: float = 9.81, relation: str = "nwogu") -> float:
    """k > 0 with omega(k) = omega for the named relation (nwogu | airy | shallow)."""
    f = RELATIONS[relation]
    if relation == "shallow":
        return omega / np.sqrt(g * h)
    if relation == "airy":
        return linear_waves.wavenumber(omega, h, g)
    k_deep = omega**2 / g
    k_hi = max(k_deep, omega / np.sqrt(g * h)) * 2.0 + 1.0 / h
    if relation == "nwogu":
        # Nwogu's omega(k) is monotone but saturates: omega -> k sqrt(g h 0.145) for large kh
        while f(k_hi, h, g) < omega:
            k_hi *= 2.0
    from scipy.optimize import brentq  # here: scipy.optimize takes 0.8 s to import

    return brentq(lambda k: f(k, h, g) - omega, 1e-12 / h, k_hi, xtol=1e-15, rtol=1e-15)


def d1_symbol(theta):
    """kappa_1: dx times the Fourier symbol (over i) of the 4th-order first derivative."""
    return (8.0 * np.sin(theta) - np.sin(2.0 * theta)) / 6.0


def d2_symbol(theta):
    """kappa_2: minus dx^2 times the symbol of the 4th-order second derivative (>= 0)."""
    return (30.0 - 32.0 * np.cos(theta) + 2.0 * np.cos(2.0 * theta)) / 12.0


def max_frequency(h: float, dx: float, g: float = 9.81, dispersive: bool = True,
                  u_max: float = 0.0) -> float:
    """Largest |omega| of the linearised semi-discrete model on a flat bed of depth h,
    plus the Doppler shift u_max kappa_1/dx (the spectral radius the time step sees)."""
    theta = np.linspace(0.0, np.pi, 721)
    k1 = d1_symbol(theta)
    if dispersive:
        r2k2 = (h / dx) ** 2 * d2_symbol(theta)
        w2 = g * h * (k1 / dx) ** 2 * (1 - ALPHA1 * r2k2) / (1 - ALPHA * r2k2)
    else:
        w2 = g * h * (k1 / dx) ** 2
    return float(np.sqrt(w2.max()) + abs(u_max) * k1.max() / dx)


# The AB3 predictor with the AM4 corrector iterated to convergence is the implicit
# 3-step Adams-Moulton method. On the imaginary axis its amplification factor is
# 1 + 1.3e-6 at omega dt = 0.2, 3.2e-4 at 0.5, 2.4e-3 at 0.7 and 2.0e-2 at 1.0
# (roots of z^3 - z^2 = lam (9 z^3 + 19 z^2 - 5 z + 1)/24): weakly unstable, the
# fastest resolved mode growing slowly from round-off. OMEGA_DT_MAX bounds that
# growth to 9.4e-4 per step (e^1 in ~1 060 steps, from round-off to 1e-3 of the wave
# in ~30 000); the guard catches anything worse. (The 2-point wave has omega = 0 and
# is held down by the selective dissipation instead, see nwogu.py.)
OMEGA_DT_MAX = 0.6
# finite-volume NLSW: Courant number (|u| + sqrt(g H)) dt / dx
COURANT_MAX_FV = 0.5
# Newtonian damping rate times dt (sponge): well inside AM4's real-axis interval (-3, 0)
DAMPING_DT_MAX = 1.0
