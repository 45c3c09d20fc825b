"""Open-channel k-epsilon column on a frozen lattice: the oracle case of
tests/components/sph/test_kepsilon_channel.py and of the ``loglaw`` figure
(validation/sph/usaw/report.py).

A uniform open-channel flow is homogeneous in x: w = 0, no pressure gradient along x,
and the particles of one row all carry the same u, k, eps. Moving the particles along x
would only slide identical rows past each other, so the column is integrated on a frozen
lattice (the Eulerian form of the same semi-discrete equations): rates come from the
USAW pair unit and the k-epsilon units, the centre column's rates are copied to its
row (this is periodicity in x), and a body force gx = u*^2 / H drives the flow.
At steady state the bed shear must balance the driving force, tau_w = rho gx H.
"""

from __future__ import annotations

import numpy as np

from components.sph import eos
from components.sph.neighbours import NeighbourSearch
from components.sph.store import FLUID, ParticleStore
from components.sph.turbulence import kepsilon as ke
from components.sph.units import call_unit
from components.sph.usaw.geometry import Polyline, build_geometry
from components.sph.usaw.model import derive as usaw_derive
from components.sph.usaw.model import setup as usaw_setup
from components.sph.usaw.operators import USAW_PAIRS


class Column:
    def __init__(self, depth: float = 0.1, rows: int = 40, ustar: float = 0.02,
                 nu: float = 1e-6, h_over_dr: float = 1.3, cols: int = 9) -> None:
        self.depth, self.rows, self.ustar_ref, self.nu = depth, rows, ustar, nu
        dr = depth / rows
        self.dr = dr
        h = h_over_dr * dr
        xs = (np.arange(cols) - cols // 2) * dr
        zs = (np.arange(rows) + 0.5) * dr
        X, Z = np.meshgrid(xs, zs)
        x, z = X.ravel(), Z.ravel()
        self.row = np.repeat(np.arange(rows), cols)
        self.centre = np.flatnonzero(x == 0.0)  # one per row, in row order
        s = ParticleStore(capacity=x.size + 200)
        self.params = {"rho0": 1000.0, "c0": 10.0, "h": h, "dr": dr, "g": 9.81, "gx": 0.0,
                       "gz": -9.81, "nu": nu, "noslip": 1.0}
        self.params.update(eos.derive(self.params))
        self.params.update(usaw_derive(self.params))
        self.params.update(ke.derive(self.params))
        for f, v in (("gamma", 1.0), ("ggx", 0.0), ("ggz", 0.0), ("usaw_vseg_in", -1.0),
                     ("usaw_vseg_out", -1.0), ("k", 0.0), ("eps", 0.0), ("nu_t", 0.0),
                     ("keps_P", 0.0), ("keps_ustar", 0.0), ("dk", 0.0), ("deps", 0.0),
                     ("k_h", 0.0), ("eps_h", 0.0)):
            s.add_field(f, v)
        s.add(FLUID, x=x, z=z, rho=1000.0, m=1000.0 * dr * dr)
        self.nf = x.size
        bed = Polyline(np.array([[-1.0, 0.0], [1.0, 0.0]]), name="bed")
        self.arrays = usaw_setup(s, build_geometry([bed], dr), self.params)
        self.arrays.update(ke.setup(s, None, self.params))
        self.store = s
        search = NeighbourSearch(h, capacity=s.capacity)
        search.build(s.n, s["x"], s["z"])
        self.pairs = search.pairs()
        self.all = {**self.arrays, **s.arrays()}
        call_unit(USAW_PAIRS, s.n, self.all, self.params)
        self.gx = ustar * ustar / depth
        self.t = 0.0

    def set_rows(self, u: np.ndarray, k: np.ndarray, eps: np.ndarray) -> None:
        s = self.store
        nf = self.nf
        s["u"][:nf] = u[self.row]
        s["k"][:nf] = k[self.row]
        s["eps"][:nf] = eps[self.row]
        s["k_h"][:nf] = s["k"][:nf]
        s["eps_h"][:nf] = s["eps"][:nf]

    def profile(self) -> tuple[np.ndarray, ...]:
        s = self.store
        c = self.centre
        return s["z"][c], s["u"][c], s["k"][c], s["eps"][c], s["nu_t"][c]

    def rates(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = self.store
        n = s.n
        for f in ("au", "aw", "dk", "deps"):
            s[f][:] = 0.0
        call_unit(ke.KEPS_STATE, n, self.all, self.params)
        call_unit(ke.KEPS_RATES, n, self.all, self.params, self.pairs)
        call_unit(ke.KEPS_VISC, n, self.all, self.params, self.pairs)
        c = self.centre
        return s["au"][c] + self.gx, s["dk"][c], s["deps"][c]

    def run(self, t_end: float, cfl: float = 0.25) -> None:
        """Heun (RK2) steps with dt = cfl min(h^2 / nu_eff, k / eps). The developed column
        of the test (150 s) is the same at cfl 0.1, 0.2, 0.25 and 0.3 within 3e-6 in u*/u*_ref
        and 3e-6 m/s in u; at 0.4 u moves by 7e-4 m/s."""
        s = self.store
        h = self.params["h"]
        while self.t < t_end - 1e-12:
            z, u, k, e, _ = self.profile()
            u0, k0, e0 = u.copy(), k.copy(), e.copy()
            du, dk, de = self.rates()
            nu_max = self.nu + float(s["nu_t"][self.centre].max())
            dt = cfl * min(h * h / nu_max, float(np.min(k0 / e0)))
            dt = min(dt, t_end - self.t)
            self.set_rows(u0 + dt * du, k0 + dt * dk, e0 + dt * de)
            call_unit(ke.KEPS_CLIP, s.n, self.all, self.params)
            du2, dk2, de2 = self.rates()
            self.set_rows(u0 + 0.5 * dt * (du + du2), k0 + 0.5 * dt * (dk + dk2),
                          e0 + 0.5 * dt * (de + de2))
            call_unit(ke.KEPS_CLIP, s.n, self.all, self.params)
            self.t += dt

    def bed_ustar(self) -> float:
        return float(self.store["keps_ustar"][self.centre[0]])

    @property
    def clips(self) -> tuple[int, int]:
        st = self.arrays["keps_stats"]
        return int(st[0]), int(st[1])
