"""Solitary-wave run-up on a plane beach (configs/solitary_runup.toml) against Synolakis'
(1987) measured maximum run-up (data/solitary_runup/).

Oracles: the measured run-up R/d = 0.551 of the H/d = 0.298, d = 15.62 cm test
(data/solitary_runup/SOURCE.md), Synolakis' run-up law for the non-breaking range, and
particle arrangements whose shoreline is known by construction (the run-up rule of
validation/sph/runup.py). The measured values and bounds are in docs/results/sph.md
("Solitary-wave run-up on a plane beach").
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from validation.sph import runup


def test_measured_runup_data() -> None:
    """The data hold the scene's test (H/d = 0.298 at d = 15.62 cm: R/d = 0.551), the
    law R/d = 2.831 sqrt(cot beta) (H/d)^(5/4) follows the non-breaking measurements with
    H/d < 0.03 within 35 % (measured: -15 % to +33 %; +11 to +17 % at H/d = 0.018-0.019)
    and fails past breaking (five times the H/d = 0.3 value)."""
    lab = runup.lab_runup()
    assert lab.shape == (77, 3)
    row = lab[(lab[:, 0] == 0.298) & (lab[:, 2] == 15.62)]
    assert row.shape == (1, 3) and row[0, 1] == runup.R_LAB
    nb = lab[lab[:, 0] < 0.03]
    law = np.array([runup.runup_law(h) for h in nb[:, 0]])
    assert np.all(np.abs(law / nb[:, 1] - 1.0) < 0.35)
    assert runup.runup_law(0.3) > 5 * runup.R_LAB
    prof = runup.lab_profiles()
    assert sorted(set(prof[:, 0])) == [15.0, 20.0, 25.0, 30.0]


def test_dr_puts_the_still_level_on_a_row_face() -> None:
    """dr_for(n): n rows of still water at the buffer's seaward face."""
    for n in (5, 10, 20):
        dr = runup.dr_for(n)
        depth = runup.H_I + runup.BUFFER * dr / runup.COT_BETA
        assert depth / dr == pytest.approx(n, rel=1e-12)


def _bed(x):
    return np.asarray(x) / runup.COT_BETA


def _film(dr: float, x_end: float) -> tuple[np.ndarray, np.ndarray]:
    """A body of water below z = 0 on the 1:19.85 bed, its first layer (centres dr/2 above
    the bed) carried on as a one-particle film up the beach to x_end."""
    xs, zs = [], []
    for xi in np.arange(-1.0, x_end + 1e-9, dr):
        for zi in np.arange(_bed(xi) + 0.5 * dr, max(0.0, _bed(xi) + dr), dr):
            xs.append(xi)
            zs.append(zi)
    return np.array(xs), np.array(zs)


def test_runup_rule_on_known_shorelines() -> None:
    """The film's end gives the shoreline (its last particle + dr/2); a hole of one
    particle in the film is bridged, a gap of four is not; a drop in the air or on the
    beach far ahead of the film is ignored."""
    dr = 0.01
    x, z = _film(dr, 0.80)
    xs, r = runup.frame_runup(x, z, dr, _bed)
    assert xs == pytest.approx(0.805, abs=1e-9)
    assert r == pytest.approx(0.805 / runup.COT_BETA, abs=1e-12)
    hole = ~np.isclose(x, 0.50) | (z < 0.0)               # one particle missing at 0.50
    assert runup.frame_runup(x[hole], z[hole], dr, _bed)[0] == pytest.approx(0.805)
    gap = ~((x > 0.495) & (x < 0.535) & (z > 0.0))         # four missing: 0.50 .. 0.53
    assert runup.frame_runup(x[gap], z[gap], dr, _bed)[0] == pytest.approx(0.495)
    xd = np.concatenate([x, [1.2, 1.0]])                   # a drop in the air at 1.2 and one
    zd = np.concatenate([z, [_bed(1.2) + 0.05, _bed(1.0) + 0.5 * dr]])   # landed at 1.0
    assert runup.frame_runup(xd, zd, dr, _bed)[0] == pytest.approx(0.805)


SCENE = Path(runup.SCENE)


def _run(tmp_path: Path, **overrides) -> Path:
    import wavecouple

    res = wavecouple.run(SCENE, tmp_path / "run", transport="library", progress=False,
                         **overrides)
    return Path(res.out)


@pytest.mark.slow
def test_coarse_runup_is_positive_and_of_the_right_order(tmp_path: Path) -> None:
    """n = 5 rows at the buffer (dr = 16.6 mm, ~300 particles), the first 4 s of the
    scene's 6 (t sqrt(g/d) = 31.7, past this resolution's maximum at 27.7; ~18 s on one
    thread): the wave runs up the dry beach, the run-up rule gives a finite maximum above
    the still shoreline (measured 0.139 d), below the measured 0.551 d (coarse SPH
    under-predicts: docs/results/sph.md) and above a tenth of it."""
    out = _run(tmp_path, **{"sph.dr": runup.dr_for(5), "scene.duration": 4.0})
    s = runup.runup_series(out)
    m = runup.max_runup(s)
    assert math.isfinite(m["R_over_d"])
    assert s["R"][0] < 0.0 < m["R"]                        # starts below, runs above still
    assert 0.1 * runup.R_LAB < m["R_over_d"] < runup.R_LAB
    assert 20.0 < m["T_max"] < 31.7


@pytest.mark.slow
def test_runup_at_the_scene_resolution_against_the_data(tmp_path: Path) -> None:
    """The scene as shipped (n = 20, dr = 3.96 mm, ~5 500 particles, to t sqrt(g/d) = 47.5;
    ~6 min on one thread) against the measured R/d = 0.551, the target: within 10 %
    (measured 0.529, -4.0 %; with dr changed in its fifth digit 0.557, +1.2 %;
    docs/results/sph.md). The maximum comes after the bore has crossed the still
    shoreline (t sqrt(g/d) = 39.6-44.8; the measured tongue is still rising at 30)."""
    out = _run(tmp_path)
    m = runup.max_runup(runup.runup_series(out))
    assert 0.9 * runup.R_LAB < m["R_over_d"] < 1.1 * runup.R_LAB
    assert 30.0 < m["T_max"] < 47.5
