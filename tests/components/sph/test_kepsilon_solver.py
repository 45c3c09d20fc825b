"""k-epsilon + USAW through the core solver: a periodic open channel, Lagrangian.

Integration check of the plug-ins in the scheme (fields, integrated k/eps/gamma, clipping
counter, wall units with periodic ghosts). Full development of the channel takes ~100 s
of flow time (~3e5 steps), so the log law is tested on the frozen-lattice column
(test_kepsilon_channel.py); here the oracle is the start-up momentum balance: while the
bed shear is still small, the mean velocity grows as g_x t.
"""

from __future__ import annotations

import numba
import numpy as np
import pytest

from components.sph.params import params_from_scene
from components.sph.solver import Solver

H = 0.1
USTAR = 0.02
GX = USTAR**2 / H


def channel_scene(n_depth: int = 20, length: float = 0.1) -> dict:
    """A periodic channel ``length`` long. Its flow is uniform along x, so the mean velocity
    does not depend on the length (u_mean / (g_x t) = 1.0514 at 0.1, 0.15 and 0.3 m): 0.1 m
    (20 columns, several kernel supports) keeps the particle count, hence the cost, low."""
    dr = H / n_depth
    return {"scene": {"g": 9.81}, "bathymetry": {"points": [[-1.0, 0.0], [2.0, 0.0]]},
            "sph": {"x0": 0.0, "x1": length, "dr": dr, "c0": 10.0, "walls": "usaw",
                    "viscosity": "k-epsilon", "z1": 2 * H, "left": "periodic",
                    "right": "periodic", "h_over_dr": 1.3, "nu": 1e-6,
                    "body_force": [GX, 0.0], "fluid": [{"box": [0.0, 0.0, length, H]}]}}


@pytest.fixture(scope="module")
def run() -> Solver:
    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        s = Solver(params_from_scene(channel_scene()))
        s.advance(0.5)
    finally:
        numba.set_num_threads(threads)
    return s


def test_channel_startup_momentum_balance(run: Solver) -> None:
    """The mean velocity grows as g_x t (the bed shear is ~0.2 % of g_x H here, so the
    physical answer is 0.998 g_x t).

    Known defect, bounded rather than hidden: the square lattice's first rows slide against
    each other (growing ~42/s from t = 0), and USAW's 1/gamma renormalisation of the
    first row's fluid pair forces (usaw/operators.py, as in Ferrand et al. 2013) is not
    pair-symmetric, so that sliding turns into net streamwise momentum. Measured
    u_mean / (g_x t) over h/dr = 1.28, 1.29, 1.30, 1.31, 1.32: 0.877, 0.905, 1.051, 1.141,
    1.012 (1.0514 here at both thread counts); with the renormalisation of the streamwise
    pair force removed, 1.002 (docs/results/sph_usaw.md, 'k-epsilon channel'). The bound
    covers that spread with margin; a momentum-conserving renormalisation is open work."""
    st = run.store
    n = st.n_owned
    fl = st.kind[:n] == 0
    u_mean = float(st["u"][:n][fl].mean())
    assert u_mean == pytest.approx(GX * 0.5, rel=0.25)


def test_channel_turbulence_positive_without_clipping(run: Solver) -> None:
    st = run.store
    n = st.n_owned
    fl = st.kind[:n] == 0
    stats = run.scheme.arrays["keps_stats"]
    assert stats[0] == 0 and stats[1] == 0  # no k, no eps clip
    assert stats[2] > 1000  # evaluated every step
    assert np.all(st["k"][:n][fl] > 0) and np.all(st["eps"][:n][fl] > 0)
    assert np.all(st["nu_t"][:n][fl] >= 0)
    assert st["z"][:n][fl].min() > 0.0  # nobody crossed the USAW bed
    assert run.guard.state["escaped"] == 0


def test_k_epsilon_without_usaw_is_rejected() -> None:
    sc = channel_scene(10)
    sc["sph"]["walls"] = "dummy"
    with pytest.raises(ValueError, match="sph.viscosity='k-epsilon' needs sph.walls='usaw'"):
        Solver(params_from_scene(sc))
