"""One buffer zone: its geometry, regular lattice F_B-hat (eq. 11) and per-step counters."""

from __future__ import annotations

import math

import numpy as np

from .kernels import NSTAT, bed_at

STAT_NAMES = ("to_fluid", "mass_to_fluid", "to_buffer", "mass_to_buffer", "deleted_outer",
              "mass_deleted_outer", "deleted_surface", "mass_deleted_surface",
              "deleted_spacing", "mass_deleted_spacing")


class Zone:
    """Buffer [x_in - D, x_in] (sgn = +1, left end) or [x_in, x_in + D] (sgn = -1, right).

    ``passive``: velocity extrapolated from the fluid (outlet); otherwise imposed (driven).
    ``density_mode``: 0 hydrostatic of ``level``, 1 pressure mirrored from the fluid.
    """

    def __init__(self, name: str, x_in: float, sgn: int, layers: int, dr: float,
                 bed_x: np.ndarray, bed_z: np.ndarray, z_ref: float, z_top: float,
                 passive: bool, density_mode: int, level: float) -> None:
        self.name = name
        self.x_in = float(x_in)
        self.sgn = int(sgn)
        self.layers = int(layers)
        self.dr = float(dr)
        self.D = layers * dr
        self.passive = passive
        self.density_mode = int(density_mode)
        self.level = float(level)
        self.bed_x = np.ascontiguousarray(bed_x, dtype=np.float64)
        self.bed_z = np.ascontiguousarray(bed_z, dtype=np.float64)
        xs = self.x_in - self.sgn * (np.arange(layers) + 0.5) * dr
        zb = np.array([bed_at(v, self.bed_x, self.bed_z) for v in xs])
        j0 = math.floor((zb.min() - z_ref) / dr - 0.5)
        j1 = math.ceil((z_top - z_ref) / dr)
        zs = z_ref + (np.arange(j0, j1 + 1) + 0.5) * dr
        X, Z = np.meshgrid(xs, zs)
        ZB = np.broadcast_to(zb, X.shape)
        keep = Z >= ZB + 0.45 * dr
        order = np.lexsort((X[keep], Z[keep]))  # bottom rows first
        self.site_x = np.ascontiguousarray(X[keep][order])
        self.site_z = np.ascontiguousarray(Z[keep][order])
        self.ledger = 0.0  # kg/m: imposed mass flux into the fluid minus what crossed
        self.forgiven = 0.0  # kg/m: ledger beyond one column dropped (OpenBoundary._control)
        self.stats = np.zeros(NSTAT)
        self.window = np.zeros(NSTAT + 4)   # + created (translation, lattice), their mass
        self.total = np.zeros(NSTAT + 4)
        self.cand_x = np.zeros(256)
        self.cand_z = np.zeros(256)

    @property
    def x_outer(self) -> float:
        return self.x_in - self.sgn * self.D

    def bed(self, xv: float) -> float:
        return float(bed_at(float(xv), self.bed_x, self.bed_z))

    def ensure_candidates(self, n: int) -> None:
        if n > self.cand_x.size:
            self.cand_x = np.zeros(2 * n)
            self.cand_z = np.zeros(2 * n)

    def add_step(self, created_t: int, created_l: int, m_t: float, m_l: float) -> None:
        for acc in (self.window, self.total):
            acc[:NSTAT] += self.stats
            acc[NSTAT] += created_t
            acc[NSTAT + 1] += created_l
            acc[NSTAT + 2] += m_t
            acc[NSTAT + 3] += m_l

    def counters(self, acc: np.ndarray) -> dict[str, float]:
        d: dict[str, float] = {}
        for k, name in enumerate(STAT_NAMES):
            d[name] = int(acc[k]) if not name.startswith("mass") else float(acc[k])
        d["created_translation"] = int(acc[NSTAT])
        d["created_lattice"] = int(acc[NSTAT + 1])
        d["mass_created"] = float(acc[NSTAT + 2] + acc[NSTAT + 3])
        d["mass_flux_in"] = float(acc[1] - acc[3])  # into the fluid through x_in (kg/m)
        return d
