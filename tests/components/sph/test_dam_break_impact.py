"""Dam-break impact on a wall (configs/dam_break_impact.toml) against Buchner's measured
wall pressure (data/dam_break_impact/).

Oracles: the measured record (peak, impulse, arrival of sensor P1, data/dam_break_impact/
SOURCE.md) and the Richardson formulas on a series with a known limit. The bounds and the
measured values are in docs/results/sph.md ("Dam-break impact on a wall").
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from validation.sph import impact


def test_measured_record_measures() -> None:
    """The data's first-impact measures are those SOURCE.md and the results page quote."""
    m = impact.measures(*impact.measured("P1"))
    assert m["peak"] == pytest.approx(0.687, abs=5e-4)
    assert m["T_peak"] == pytest.approx(2.774, abs=1e-3)
    assert m["impulse"] == pytest.approx(0.784, abs=5e-4)
    assert m["arrival"] == pytest.approx(2.478, abs=1e-3)
    T, P = impact.measured("P2")
    assert T[0] > 3.0 and abs(P[0]) < 0.02        # P2 is dry at the first impact


def test_richardson_recovers_a_known_limit() -> None:
    """f(dr) = 1 + 0.5 dr^1.5 at dr = 4, 2, 1: observed order 1.5, limit 1."""
    f = [1.0 + 0.5 * d ** 1.5 for d in (4.0, 2.0, 1.0)]
    r = impact.richardson(f, 2.0)
    assert r["p"] == pytest.approx(1.5, rel=1e-12)
    assert r["f_inf"] == pytest.approx(1.0, rel=1e-12)
    assert math.isnan(impact.richardson([1.0, 2.0, 1.5], 2.0)["p"])   # not monotone


def test_smooth_is_a_centred_moving_average() -> None:
    import numpy as np

    t = np.arange(0.0, 0.1, 0.001)
    p = np.zeros_like(t)
    p[50] = 11.0
    s = impact.smooth(t, p, 0.010)                 # 11 samples
    assert s[45:56] == pytest.approx(np.ones(11))
    assert s[44] == 0.0 and s[56] == 0.0
    assert s.sum() == pytest.approx(p.sum())
