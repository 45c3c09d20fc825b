"""Independent oracles for the wave component's tests and reports: closed-form theory (Nwogu
1993), Stoker's dam break and reference solitary-wave celerities, written here without the
solver's code. Airy theory is the shared leaf components/linear_waves.py (tested on its own
against a bracketing root finder in tests/components/test_linear_waves.py)."""

from __future__ import annotations

import numpy as np
from scipy.optimize import brentq

from components import linear_waves

G = 9.81
BETA = -0.531
ALPHA = BETA**2 / 2 + BETA           # -0.390020 (Nwogu 1993, z_alpha = -0.531 h)

# solitary-wave celerity C / sqrt(g h): exact Euler (Babenko-Petviashvili iteration,
# cross-checked with Grimshaw's third-order series), and Nwogu's own solitary solution
# (Wei & Kirby 1995)
EULER_SOLITARY = {0.1: 1.048548, 0.2: 1.094345}
WEI_KIRBY_SOLITARY = {0.1: 1.048483, 0.2: 1.094416}


def c_nwogu(k, h, g=G):
    """Nwogu's linear phase speed, c^2/(g h) = (1 - (alpha + 1/3)(kh)^2) / (1 - alpha (kh)^2)."""
    kh2 = (k * h) ** 2
    return np.sqrt(g * h * (1 - (ALPHA + 1 / 3) * kh2) / (1 - ALPHA * kh2))


c_airy = linear_waves.celerity        # c(k, h, g)
airy_k = linear_waves.wavenumber      # k(omega, h, g)


def nwogu_kinematics(omega, h, z, g=G):
    """|u(z)|/|eta| and |w(z)|/|eta| of a linear progressive wave of Nwogu's equations on a
    flat bed: u_alpha/eta = omega / (k h (1 - (alpha + 1/3)(kh)^2)) from the mass equation,
    u(z) = u_alpha [1 - k^2 ((z_a^2 - z^2)/2 + h (z_a - z))], w(z) = (h + z) k u_alpha."""
    k = brentq(lambda k: k * c_nwogu(k, h, g) - omega, 1e-9, 50 / h)
    za = BETA * h
    ua = omega / (k * h * (1 - (ALPHA + 1 / 3) * (k * h) ** 2))
    return (ua * (1 - k**2 * ((za**2 - z**2) / 2 + h * (za - z))),
            (h + np.asarray(z)) * k * ua)


def omega_semidiscrete(k, h, dx, g=G):
    """Frequency of a linear wave cos(kx) under Nwogu's equations discretised with the
    4th-order central stencils (their Fourier symbols), exact in time."""
    th = k * dx
    k1 = (8 * np.sin(th) - np.sin(2 * th)) / 6          # D1 -> i k1 / dx
    k2 = (30 - 32 * np.cos(th) + 2 * np.cos(2 * th)) / 12  # D2 -> -k2 / dx^2
    r2 = (h / dx) ** 2
    return np.sqrt(g * h * (k1 / dx) ** 2 * (1 - (ALPHA + 1 / 3) * r2 * k2) / (1 - ALPHA * r2 * k2))


def stoker(x, t, h_left, h_right, x0, g=G):
    """Wet-bed dam break (Stoker 1957): depth at x, t."""
    cl = np.sqrt(g * h_left)

    def f(hm):
        um = 2 * (cl - np.sqrt(g * hm))
        s = hm * um / (hm - h_right)           # shock speed from mass
        return s * hm * um - (hm * um**2 + 0.5 * g * (hm**2 - h_right**2))   # momentum

    hm = brentq(f, h_right * (1 + 1e-12), h_left * (1 - 1e-12))
    um = 2 * (cl - np.sqrt(g * hm))
    s = hm * um / (hm - h_right)
    cm = np.sqrt(g * hm)
    xi = (np.asarray(x) - x0) / t
    return np.where(xi < -cl, h_left,
                    np.where(xi < um - cm, (2 * cl - xi) ** 2 / (9 * g),
                             np.where(xi < s, hm, h_right)))
