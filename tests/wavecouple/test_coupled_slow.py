"""Coupling validation on seed case A (slow: ~45 min on one core; results in docs/results.md).

Runs benchmarks/validate_coupling.py and checks its measurements against the criteria.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def validation(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("validate")
    r = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "validate_coupling.py"),
                        "--out", str(out)], capture_output=True, text=True, timeout=7200)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads((ROOT / "benchmarks" / "results" / "validate_coupling.json").read_text())


@pytest.mark.slow
def test_coupling_validation_case_a(validation: dict) -> None:
    res = validation
    assert res["one_way_vs_bsq_only_g05_before_reflection"] < 0.10
    # two-way beats one-way, at the linear height where both models describe one wave
    assert res["two_way_linear_vs_bsq_wall_gm2"] < 0.10
    assert res["two_way_linear_vs_bsq_wall_gm2"] < 0.5 * res["one_way_linear_vs_bsq_wall_gm2"]
    assert res["two_way_vs_bsq_wall_gm2"] < res["one_way_vs_bsq_wall_gm2"]
    assert res["implicit"]["iterations_per_window"] <= 5
    assert res["implicit"]["unconverged_windows"] == 0


@pytest.mark.slow
def test_two_way_at_the_seed_height_within_10pct(validation: dict) -> None:
    """The issue's criterion at the seed's H = 0.12 m. Measured 0.080 since the driven
    buffer moves on its rows (0.148 while it followed w: a strict xfail until then)."""
    assert validation["two_way_vs_bsq_wall_gm2"] < 0.10
