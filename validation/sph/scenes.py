"""Scene tables of the standard SPH cases (hydrostatic tank, Martin & Moyce dam break,
body-force Poiseuille channel) as plain scene dicts, the form the service receives: used
by the validation cases (cases.py), the MPI runner (mpi_cases.py) and the tests. Keyword
arguments override or add ``[sph]`` keys (``walls="usaw"``, ...)."""

from __future__ import annotations

import math


def tank_scene(H: float = 0.5, n_depth: int = 25, width: float = 1.0, h_over_dr: float = 1.5,
               **sph) -> dict:
    """Still water H deep in a closed tank ``width`` long (dummy walls)."""
    dr = H / n_depth
    s = {"x0": 0.0, "x1": width, "dr": dr, "c0": 10 * math.sqrt(9.81 * H), "z1": 1.6 * H,
         "left": "wall", "right": "wall", "walls": "dummy", "viscosity": "artificial",
         "alpha": 0.02, "h_over_dr": h_over_dr, "fluid": [{"box": [0.0, 0.0, width, H]}]}
    s.update(sph)
    return {"scene": {"g": 9.81}, "bathymetry": {"points": [[-1.0, 0.0], [width + 1.0, 0.0]]},
            "sph": s}


def dam_break_scene(L: float = 1.0, n_width: int = 20, length: float = 6.0,
                    h_over_dr: float = 1.3, **sph) -> dict:
    """Martin & Moyce n^2 = 2: column L x 2L at the left end of a tank of length ``length`` L."""
    dr = L / n_width
    s = {"x0": 0.0, "x1": length * L, "dr": dr, "c0": 10 * math.sqrt(9.81 * 2 * L),
         "z1": 3.0 * L, "left": "wall", "right": "wall", "walls": "dummy",
         "viscosity": "artificial", "alpha": 0.02, "slip": "free-slip",
         "h_over_dr": h_over_dr, "fluid": [{"box": [0.0, 0.0, L, 2 * L]}]}
    s.update(sph)
    return {"scene": {"g": 9.81},
            "bathymetry": {"points": [[-1.0, 0.0], [length * L + 1.0, 0.0]]}, "sph": s}


def poiseuille_scene(n_across: int = 20, h_over_dr: float = 1.5, H: float = 1e-3,
                     nu: float = 1e-6, F: float = 1e-4, **sph) -> dict:
    """Body-force driven flow between plates z = 0 and z = H, periodic in x."""
    dr = H / n_across
    Lx = 10 * dr
    ext = 10 * dr
    umax = F * H * H / (8 * nu)
    s = {"x0": 0.0, "x1": Lx, "dr": dr, "c0": 100 * umax, "z1": 2 * H, "left": "periodic",
         "right": "periodic", "walls": "dummy", "viscosity": "laminar", "nu": nu,
         "body_force": [F, 0.0], "h_over_dr": h_over_dr,
         "fluid": [{"box": [0.0, 0.0, Lx, H]}]}
    s.update(sph)
    return {"scene": {"g": 0.0}, "bathymetry": {"points": [[-1.0, 0.0], [1.0, 0.0]]},
            "obstacles": [{"polygon": [[-ext, H], [Lx + ext, H], [Lx + ext, H + ext],
                                       [-ext, H + ext]]}],
            "sph": s}
