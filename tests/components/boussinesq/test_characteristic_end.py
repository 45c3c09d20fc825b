"""The absorbing-generating coupled end (BoundaryState.kind = "characteristic") on the wave
model alone. Oracle: the same model over a longer flume with a fully reflecting wall. The
short flume ends where the long one has x = 0 and is given, window by window, the long
run's (eta, u_alpha) there; its end must take only the incoming (reflected) part of it
and let its own wave out, so x = -2 m must see the wall run's partial standing wave."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from components.boussinesq.config import read_settings
from components.boussinesq.simulation import build

H, T, DT, DURATION = 0.01, 1.2, 0.02, 20.0
N = int(round(DURATION / DT))


def _scene(x1: float, nx: int, right: str) -> dict:
    return {"scene": {"g": 9.81, "duration": DURATION},
            "bathymetry": {"points": [[-10.0, -0.5], [2.5, -0.5]]},
            "waves": {"kind": "regular", "height": H, "period": T, "x": -6.5},
            "boussinesq": {"model": "nwogu", "x0": -10.0, "x1": x1, "nx": nx, "dt": DT,
                           "left": "sponge", "right": right, "sponge": {"left": 3.0}}}


@pytest.fixture(scope="module")
def wall_run() -> dict:
    """dx = 0.05 m (41 points per wavelength) in both flumes; the wall at x = 2.5 m."""
    sim = build(read_settings(_scene(2.5, 251, "wall")))
    i0 = int(np.argmin(np.abs(sim.settings.grid.x)))
    assert sim.settings.grid.x[i0] == pytest.approx(0.0, abs=1e-12)
    eta, u, g = [sim.eta[i0]], [sim.u[i0]], []
    for n in range(1, N + 1):
        sim.advance(n * DT)
        eta.append(sim.eta[i0])
        u.append(sim.u[i0])
        g.append(sim.sample_eta(np.array([-2.0]))[0])
    return {"eta": np.array(eta), "u": np.array(u), "g": np.array(g)}


def _short_run(wall_run: dict | None, kind: str | None, lag: int = 0) -> np.ndarray:
    """The flume ending at x = 0 (coupled); ``kind`` None: nothing imposed (radiating);
    wall_run None: zero data. ``lag`` windows of delay in the data."""
    sim = build(read_settings(_scene(0.0, 201, "coupled")))
    g = []
    for n in range(1, N + 1):
        if kind is not None:
            k = np.array([max(n - 1 - lag, 0), max(n - lag, 0)])
            eta = wall_run["eta"][k] if wall_run else np.zeros(2)
            u = wall_run["u"][k] if wall_run else np.zeros(2)
            sim.impose("right", np.array([n - 1, n]) * DT, eta, u, kind)
        sim.advance(n * DT)
        g.append(sim.sample_eta(np.array([-2.0]))[0])
    return np.array(g)


def _rms_over_H(a: np.ndarray, b: np.ndarray) -> float:
    m = np.arange(1, N + 1) * DT >= 8.0           # the last 10 periods
    return float(np.sqrt(np.mean((a - b)[m] ** 2)) / H)


def test_incoming_wall_reflection_reproduces_the_wall_run(wall_run):
    """Measured 0.6 % of H (the radiating end alone: 24 %, it misses the reflection)."""
    char = _short_run(wall_run, "characteristic")
    assert _rms_over_H(char, wall_run["g"]) < 0.02
    assert _rms_over_H(_short_run(None, None), wall_run["g"]) > 0.15


def test_zero_incoming_wave_is_the_radiating_end():
    np.testing.assert_allclose(_short_run(None, "characteristic"), _short_run(None, None),
                               rtol=0, atol=1e-14)


def test_characteristic_end_tolerates_lagged_data_better_than_a_dirichlet_state(wall_run):
    """Data one window late (the explicit two-way lag): the Dirichlet state reflects the
    mismatch of the model's own wave, the characteristic end only lags the reflected wave
    (measured 2.7 % against 4.1 % of H)."""
    char = _rms_over_H(_short_run(wall_run, "characteristic", lag=1), wall_run["g"])
    state = _rms_over_H(_short_run(wall_run, "state", lag=1), wall_run["g"])
    assert char < 0.035 and char < 0.8 * state


def test_characteristic_data_must_lie_ahead_and_kinds_are_named():
    sim = build(read_settings(_scene(0.0, 201, "coupled")))
    sim.advance(2 * DT)
    with pytest.raises(ValueError, match="not after the model time"):
        sim.impose("right", np.array([0.0, 2 * DT]), np.zeros(2), np.zeros(2),
                   "characteristic")
    with pytest.raises(ValueError, match="BoundaryState.kind must be one of state, "
                                         "characteristic, not 'riemann'"):
        sim.impose("right", np.array([2 * DT, 3 * DT]), np.zeros(2), np.zeros(2), "riemann")


def test_incoming_record_survives_checkpoint_and_restore(wall_run):
    """Implicit coupling restores the wave model between iterations: the same window
    re-run from a checkpoint gives the same end state."""
    sim = build(read_settings(_scene(0.0, 201, "coupled")))
    for n in range(1, 51):
        k = np.array([n - 1, n])
        sim.impose("right", k * DT, wall_run["eta"][k], wall_run["u"][k], "characteristic")
        sim.advance(n * DT)
    ck = copy.deepcopy(sim.checkpoint())        # in-process: the state holds references
    k = np.array([50, 51])
    sim.impose("right", k * DT, wall_run["eta"][k], wall_run["u"][k], "characteristic")
    sim.advance(51 * DT)
    first = sim.eta.copy()
    sim.restore(ck)
    sim.impose("right", k * DT, wall_run["eta"][k], wall_run["u"][k], "characteristic")
    sim.advance(51 * DT)
    np.testing.assert_array_equal(sim.eta, first)
