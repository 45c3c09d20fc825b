"""Wave generation: internal source function, JONSWAP seas, initial conditions.

Internal source (Wei, Kirby & Sinha 1999), added to the mass equation:
  f(x, t) = g(x) S(t),  g(x) = exp(-beta_s (x - x_s)^2),  beta_s = 80 / (delta^2 L^2),
  S(t) = ramp(t) sum_j D_j sin(phi_j - omega_j t),
  D_j = 2 a_j (omega_j^2 - alpha1 g k_j^4 h^3) / (omega_j k_j I_j [1 - alpha (k_j h)^2]),
  I_j = sqrt(pi / beta_s) exp(-k_j^2 / (4 beta_s)).
For a linear model with phase speed c = omega/k it radiates
eta = a_j sin(k_j |x - x_s| + phi_j - omega_j t) both ways (the Green's function
of the forced wave equation), which is what ``linear.py`` reproduces. A single
beta_s (from the peak wavelength) serves all JONSWAP components, so g(x) is common
and S(t) a scalar per step. (alpha, alpha1) = (-0.390020, alpha + 1/3) for Nwogu and
the fully nonlinear model, (0, 0) for shallow water.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import scipy.linalg

from .dispersion import ALPHA, wavenumber


def ramp(t, duration: float):
    """Smooth start, 0.5 (1 - cos(pi t / duration)) for 0 <= t < duration, then 1."""
    t = np.asarray(t, dtype=float)
    if duration <= 0:
        return np.where(t >= 0, 1.0, 0.0)
    s = np.clip(t / duration, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * s))


@dataclass(frozen=True)
class Components:
    """A sum of sinusoidal components a_j sin(phi_j - omega_j t) (regular or JONSWAP)."""

    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray

    @property
    def peak_omega(self) -> float:
        return float(self.omega[np.argmax(self.amplitude)])


def regular(height: float, period: float) -> Components:
    return Components(np.array([height / 2]), np.array([2 * np.pi / period]), np.zeros(1))


def jonswap_spectrum(f: np.ndarray, hs: float, tp: float, gamma: float = 3.3) -> np.ndarray:
    """JONSWAP S(f) (m^2/Hz) scaled so that 4 sqrt(m0) = hs over the given band."""
    fp = 1.0 / tp
    sigma = np.where(f <= fp, 0.07, 0.09)
    shape = f**-5.0 * np.exp(-1.25 * (fp / f) ** 4) * gamma ** np.exp(
        -((f - fp) ** 2) / (2 * sigma**2 * fp**2))
    df = np.gradient(f)
    m0 = np.sum(shape * df)
    return shape * (hs / 4.0) ** 2 / m0


def jonswap(hs: float, tp: float, f_max: float, seed: int, n: int = 200,
            gamma: float = 3.3, f_min_factor: float = 0.5) -> Components:
    """n components on equal bins of [f_min_factor fp, f_max], seeded random phases;
    the band's energy is scaled to hs."""
    fp = 1.0 / tp
    f_lo = f_min_factor * fp
    if f_max <= f_lo:
        raise ValueError(f"JONSWAP band is empty: f_max = {f_max:.4g} Hz <= {f_lo:.4g} Hz")
    edges = np.linspace(f_lo, f_max, n + 1)
    f = 0.5 * (edges[1:] + edges[:-1])
    df = edges[1] - edges[0]
    S = jonswap_spectrum(f, hs, tp, gamma)
    amp = np.sqrt(2 * S * df)
    rng = np.random.default_rng(seed)
    return Components(amp, 2 * np.pi * f, rng.uniform(0, 2 * np.pi, n))


class Source:
    """The internal source term g(x) S(t) for a model with dispersion (alpha, alpha1)."""

    def __init__(self, comps: Components, x: np.ndarray, x_s: float, h_s: float, g: float,
                 alpha: float, alpha1: float, delta: float, ramp_s: float):
        relation = "shallow" if alpha == 0.0 and alpha1 == 0.0 else "nwogu"
        k = np.array([wavenumber(w, h_s, g, relation) for w in comps.omega])
        k_peak = wavenumber(comps.peak_omega, h_s, g, relation)
        L = 2 * np.pi / k_peak
        self.beta = 80.0 / (delta**2 * L**2)
        I = np.sqrt(np.pi / self.beta) * np.exp(-k**2 / (4 * self.beta))
        w = comps.omega
        self.D = (2 * comps.amplitude * (w**2 - alpha1 * g * k**4 * h_s**3)
                  / (w * k * I * (1 - alpha * (k * h_s) ** 2)))
        self.k = k
        self.omega = w
        self.phase = comps.phase
        self.ramp_s = ramp_s
        self.shape = np.exp(-self.beta * (x - x_s) ** 2)
        self.shape[self.shape < 1e-14] = 0.0
        self.half_width = np.sqrt(np.log(1e14) / self.beta)

    def amplitude(self, t: float) -> float:
        r = float(ramp(t, self.ramp_s))
        if r == 0.0:
            return 0.0
        return r * float(np.dot(self.D, np.sin(self.phase - self.omega * t)))


# -- initial conditions ---------------------------------------------------------

def nwogu_solitary_celerity(a_over_h: float, alpha: float = ALPHA) -> float:
    """C / sqrt(g h) of Nwogu's exact solitary wave (Wei & Kirby 1995)."""
    a1 = alpha + 1 / 3

    def amplitude(c):
        c2 = c * c
        den = a1 - alpha * c2
        A1 = (c2 - 1) / (3 * den)
        A2 = -((c2 - 1) ** 2) / (2 * c2) * (a1 + 2 * alpha * c2) / den
        return A1 + A2 - a_over_h

    from scipy.optimize import brentq  # here: scipy.optimize takes 0.8 s to import

    return brentq(amplitude, 1.0 + 1e-14, 3.0, xtol=1e-15)


def nwogu_solitary(x: np.ndarray, a: float, h: float, x0: float, g: float,
                   alpha: float = ALPHA) -> tuple[np.ndarray, np.ndarray, float]:
    """eta, u_alpha and celerity C of Nwogu's solitary wave of amplitude a (Wei & Kirby 1995):
    eta = h [A1 sech^2 + A2 sech^4](B (x - x0)), u = sqrt(g h) (C^2 - 1)/C sech^2."""
    c = nwogu_solitary_celerity(a / h, alpha)
    c2 = c * c
    a1 = alpha + 1 / 3
    den = a1 - alpha * c2
    A1 = (c2 - 1) / (3 * den)
    A2 = -((c2 - 1) ** 2) / (2 * c2) * (a1 + 2 * alpha * c2) / den
    B = np.sqrt((c2 - 1) / (4 * den)) / h
    s2 = 1.0 / np.cosh(B * (x - x0)) ** 2
    eta = h * (A1 * s2 + A2 * s2 * s2)
    u = np.sqrt(g * h) * (c2 - 1) / c * s2
    return eta, u, c * np.sqrt(g * h)


@lru_cache(maxsize=16)
def nwogu_solitary_exact(a_over_h: float, alpha: float = ALPHA, n: int = 512,
                         tol: float = 1e-12) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """The solitary wave of Nwogu's weakly nonlinear equations themselves, g = h = 1.

    Wei & Kirby's closed form (nwogu_solitary) leaves a residual of order (a/h)^3 in
    the mass equation (the sech^6 term of eta u cannot cancel), so it sheds a small
    tail. Here the travelling-wave equations
      -C eta + (1 + eta) u + alpha1 u'' = 0,   eta = C (u + alpha u'') - u^2/2
    are solved by Newton's method with a Fourier collocation on a periodic interval,
    for an even u (which removes the translation mode), amplitude eta(0) = a fixed and
    C an unknown, from Wei & Kirby's profile.
    Returns xi, eta, u on the collocation points and C (all over h, sqrt(g h)).
    """
    c0 = nwogu_solitary_celerity(a_over_h, alpha)
    xi, k, D2 = _periodic_collocation(c0, alpha, n)
    eta, u, _ = nwogu_solitary(xi, a_over_h, 1.0, 0.0, 1.0, alpha)
    fold, rows = _even_fold(n)
    L = np.eye(n) + alpha * D2               # 1 + alpha d2/dxi2
    c = c0
    for _ in range(50):
        J, rhs = _newton_system(u, c, a_over_h, alpha, k, D2, L, fold, rows)
        step = scipy.linalg.lu_solve(scipy.linalg.lu_factor(J), -rhs)
        u = u + step[:-1][fold]
        c = c + step[-1]
        if np.abs(rhs).max() < tol:
            break
    else:
        raise RuntimeError(f"Nwogu solitary wave a/h = {a_over_h}: Newton did not converge")
    eta = c * (u + alpha * _d2(u, k)) - 0.5 * u * u
    return xi, eta, u, float(c)


def _periodic_collocation(c0: float, alpha: float, n: int
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n points on a periodic interval of 20 decay lengths 1/B either side of the crest
    (B of Wei & Kirby's profile at celerity c0), their wavenumbers and the Fourier
    second-derivative matrix."""
    a1 = alpha + 1 / 3
    B = np.sqrt((c0**2 - 1) / (4 * (a1 - alpha * c0**2)))
    half = 20.0 / B
    xi = np.linspace(-half, half, n, endpoint=False)
    k = 2 * np.pi * np.fft.fftfreq(n, xi[1] - xi[0])
    D2 = np.real(np.fft.ifft(-(k**2)[:, None] * np.fft.fft(np.eye(n), axis=0), axis=0))
    return xi, k, D2


def _even_fold(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Even functions on the n points: u_j = v_{fold[j]} with v on xi >= 0 (indices
    n/2 .. n, n wrapping to 0); ``rows`` are those points' indices."""
    i0 = n // 2
    m = n // 2 + 1
    fold = np.abs(np.arange(n) - i0)
    fold[0] = m - 1                          # xi[0] = -half mirrors +half
    return fold, np.arange(i0, i0 + m) % n


def _even_columns(M: np.ndarray, fold: np.ndarray) -> np.ndarray:
    """M @ E for the even fold E, without a BLAS call (E is a 0/1 selection; OpenBLAS
    thread pools of numpy and scipy starve each other on two cores, costing ~0.25 s per
    call here)."""
    out = np.zeros((int(fold.max()) + 1, M.shape[0]))
    np.add.at(out, fold, M.T)
    return out.T


def _d2(f: np.ndarray, k: np.ndarray) -> np.ndarray:
    return np.real(np.fft.ifft(-(k**2) * np.fft.fft(f)))


def _newton_system(u: np.ndarray, c: float, a_over_h: float, alpha: float, k: np.ndarray,
                   D2: np.ndarray, L: np.ndarray, fold: np.ndarray, rows: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Newton's Jacobian in (v, C) and residual of the travelling-wave mass equation on
    the even half, with the amplitude condition eta(0) = a as the last row."""
    m = rows.size
    i0 = int(rows[0])
    a1 = alpha + 1 / 3
    upp = _d2(u, k)
    eta = c * (u + alpha * upp) - 0.5 * u * u
    F = -c * eta + (1 + eta) * u + a1 * upp
    deta_du = c * L - np.diag(u)
    deta_dc = u + alpha * upp
    J = np.zeros((m + 1, m + 1))
    J[:m, :m] = _even_columns(((-c + u)[:, None] * deta_du + np.diag(1 + eta) + a1 * D2)[rows],
                              fold)
    J[:m, m] = (-eta + (u - c) * deta_dc)[rows]
    J[m, :m] = _even_columns(deta_du[i0:i0 + 1], fold)[0]
    J[m, m] = deta_dc[i0]
    rhs = np.concatenate([F[rows], [eta[i0] - a_over_h]])
    J[np.abs(J) < 1e-14 * np.abs(J).max()] = 0.0   # no denormals in the LU (100x slower)
    return J, rhs


def fourier_interpolate(xi: np.ndarray, f: np.ndarray, xq: np.ndarray) -> np.ndarray:
    """Trigonometric interpolation of the periodic samples f(xi) at xq (0 outside xi's span)."""
    n = xi.size
    span = (xi[1] - xi[0]) * n
    c = np.fft.rfft(f) / n
    kk = 2 * np.pi * np.fft.rfftfreq(n, xi[1] - xi[0])
    w = np.full(c.size, 2.0)
    w[0] = 1.0
    if n % 2 == 0:
        w[-1] = 1.0
    inside = (xq >= xi[0]) & (xq < xi[0] + span)
    out = np.zeros_like(xq, dtype=float)
    xr = xq[inside] - xi[0]
    out[inside] = np.real(np.exp(1j * np.outer(xr, kk)) @ (w * c))
    return out


def solitary(x: np.ndarray, a: float, h: float, x0: float, g: float):
    """eta, u_alpha, C of Nwogu's exact solitary wave at the points x (dimensional)."""
    xi, eta, u, c = nwogu_solitary_exact(a / h)
    s = (x - x0) / h
    return (h * fourier_interpolate(xi, eta, s), np.sqrt(g * h) * fourier_interpolate(xi, u, s),
            c * np.sqrt(g * h))


def solitary_length(a: float, h: float) -> float:
    """Distance over which Nwogu's solitary wave exceeds 1 % of its crest (m)."""
    c2 = nwogu_solitary_celerity(a / h) ** 2
    B = np.sqrt((c2 - 1) / (4 * (ALPHA + 1 / 3 - ALPHA * c2))) / h
    return 2 * np.arccosh(10.0) / B
