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
    assert m["plateau"] == pytest.approx(0.567, abs=5e-4)
    T, P = impact.measured("P2")
    assert T[0] > 3.0 and abs(P[0]) < 0.02        # P2 is dry at the first impact
    dc = impact.measures(*impact.de_courcy())     # the numerical reference at P1's height
    assert dc["impulse"] == pytest.approx(0.271, abs=5e-4)
    assert dc["plateau"] == pytest.approx(0.246, abs=5e-4)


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


SCENE = Path(impact.SCENE)


def _run(tmp_path: Path, **overrides) -> Path:
    import wavecouple

    res = wavecouple.run(SCENE, tmp_path / "run", transport="library", progress=False,
                         **overrides)
    return Path(res.out)


def test_coarse_impact_arrives_with_the_measured_surge(tmp_path: Path) -> None:
    """H/20 to T = 2.63 (22-33 s on the loaded box, one thread; bit-identical on 1 and 2
    threads): the surge reaches P1 within 4 % of the measured arrival T = 2.478 (H/20 to
    H/80: 2.470-2.489, docs/results/sph.md), the front passes the gauges in order, and the
    first impact lifts P1 past half the measured peak (H/20: 1.21). With the default
    no-slip walls the same run arrives at T = 2.90 (+17 %)."""
    out = _run(tmp_path, **{"sph.dr": impact.H / 20, "scene.duration": 0.65})
    T, P = impact.sph_series(out)
    m = impact.measures(T, P)
    assert m["arrival"] == pytest.approx(2.478, rel=0.04)
    assert m["peak"] > 0.5 * 0.687
    front = impact.front_arrivals(out)
    passed = [front[g] for g in ("x1.6", "x2.0", "x2.4", "x2.8")]
    assert all(a < b for a, b in zip(passed, passed[1:], strict=False)), front
    assert passed[-1] < m["arrival"]


@pytest.mark.slow
def test_impact_at_the_scene_resolution_against_the_data(tmp_path: Path) -> None:
    """The scene as shipped (H/40, to T = 4.04; 213 s of SPH on one loaded thread).
    Against the measurement: arrival within 3 %, first-impact peak within the 20 % target
    (0.706 vs 0.687: but SPH's peak is the front's compression spike at T = 2.52, the
    measured one the top of a slower rise at T = 2.77). The impulse target (10 %) is
    missed: 0.287 against 0.784, SPH's plateau 0.24 against 0.57 rho g H. Against De Courcy
    et al.'s delta-SPH at H/400 at the same point, impulse and plateau agree within 15 %
    (measured: +6 %, -3 %): the miss is not resolution (docs/results/sph.md)."""
    out = _run(tmp_path)
    m = impact.measures(*impact.sph_series(out))
    data = impact.measures(*impact.measured("P1"))
    dc = impact.measures(*impact.de_courcy())
    assert m["arrival"] == pytest.approx(data["arrival"], rel=0.03)
    assert m["peak"] == pytest.approx(data["peak"], rel=0.20)
    assert 0.2 * data["impulse"] < m["impulse"] < 0.6 * data["impulse"]    # the known miss
    assert m["impulse"] == pytest.approx(dc["impulse"], rel=0.15)
    assert m["plateau"] == pytest.approx(dc["plateau"], rel=0.15)
