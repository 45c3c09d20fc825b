"""What the coupler feeds back (components/coupler/feedback.py), against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from components.coupler.feedback import Feedback

W = 0.02


def test_the_last_sample_is_held_and_an_implicit_iterate_replaces_it():
    fb = Feedback("state", window=W)
    assert fb.boundary(0.0, W) is None              # nothing yet: the end stays radiating
    for n in range(1, 4):                           # SPH samples centred on window middles
        fb.accept((n - 0.5) * W, 0.01 * n, -0.02 * n)
    b = fb.boundary(3 * W, 4 * W)
    assert b.kind == "state" and b.side == "right"
    np.testing.assert_array_equal(b.t, [3 * W, 4 * W])
    np.testing.assert_array_equal(b.eta, [0.03, 0.03])
    np.testing.assert_array_equal(b.u_alpha, [-0.06, -0.06])
    b = Feedback("characteristic", window=W).boundary(3 * W, 4 * W, candidate=(0.5, 0.25))
    assert b.kind == "characteristic"
    np.testing.assert_array_equal(b.eta, [0.5, 0.5])


def test_detrend_removes_a_level_and_a_slow_drift_and_passes_the_wave():
    """Second-order low-pass, tau = 3 s: a constant offset goes entirely, a drift of
    slope s leaves s * 2 tau, a wave of T = 1.2 s keeps 1 - 1/(1 + (omega tau)^2)."""
    tau, T, a, s, off = 3.0, 1.2, 0.05, -1e-3, 0.004
    fb = Feedback("characteristic", detrend=tau, window=W)
    t = (np.arange(3000) + 0.5) * W                       # 60 s
    eta = off + s * t + a * np.sin(2 * np.pi * t / T)
    fed = np.array([fb.accept(tc, e, 0.0)[0] for tc, e in zip(t, eta, strict=True)])
    late = t > 40.0
    resid = fed[late] - a * np.sin(2 * np.pi * t[late] / T)
    assert np.mean(resid) == pytest.approx(s * 2 * tau, rel=0.05)
    gain = np.std(fed[late] - np.mean(fed[late])) / (a / np.sqrt(2))
    assert gain == pytest.approx(1.0, abs=0.01)


def test_checkpoint_round_trip():
    fb = Feedback("characteristic", detrend=3.0, window=W)
    for n in range(5):
        fb.accept((n + 0.5) * W, 0.01 * n, 0.002 * n)
    again = Feedback("characteristic", detrend=3.0, window=W)
    again.restore(fb.state())
    a, b = fb.boundary(5 * W, 6 * W), again.boundary(5 * W, 6 * W)
    np.testing.assert_array_equal(a.eta, b.eta)
    np.testing.assert_array_equal(a.u_alpha, b.u_alpha)


def test_a_delay_feeds_the_state_of_that_long_before_the_window_end():
    """Samples centred on window middles, linear in t: the window [t0, t1] gets the value
    at t1 - delay; a delay within the 1.5 windows of the hold changes nothing."""
    fb, held = Feedback("characteristic", window=W, delay=3.3 * W), Feedback(window=W,
                                                                             delay=1.2 * W)
    for n in range(1, 12):
        for f in (fb, held):
            f.accept((n - 0.5) * W, 2.0 * (n - 0.5) * W, -1.0 * (n - 0.5) * W)
    b = fb.boundary(11 * W, 12 * W)
    np.testing.assert_allclose(b.eta, 2.0 * (12 - 3.3) * W, rtol=1e-12)
    np.testing.assert_allclose(b.u_alpha, -1.0 * (12 - 3.3) * W, rtol=1e-12)
    np.testing.assert_allclose(held.boundary(11 * W, 12 * W).eta, 2.0 * 10.5 * W, rtol=1e-12)
    with pytest.raises(ValueError, match="feedback_delay"):
        Feedback(delay=-0.01)
