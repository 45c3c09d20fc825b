"""The stability classifier, on synthetic summaries and on real runs of both models."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from wavecouple.study import runner
from wavecouple.study.stability import classify
from wavecouple.study.variants import Variant

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


@pytest.mark.parametrize("status, reason, summary, label", [
    ("completed", "", {"diagnostics": {"wave": {"breaking": {"detected": False}}}}, "ok"),
    ("completed", "", {"diagnostics": {"wave": {"breaking": {"detected": True, "first_x": 3.0,
                                                             "criterion": "H/h"}}}}, "breaking"),
    ("failed", "RemoteError: wave raised UnstableRun: wave model stopped at t = 1", {},
     "bsq-blowup"),
    ("failed", "RemoteError: sph raised SPHInstabilityError: density", {}, "sph-unstable"),
    ("completed", "", {"coupling": {"unconverged_windows": 3, "max_residual": 0.2}},
     "coupling-diverged"),
    ("completed", "", {"diagnostics": {"sph": {"mass_error_rel": 0.02}}}, "mass-loss"),
    ("failed", "service 'sph' died: exit code -9", {}, "failed"),
    ("invalid", "sph.dr ...", {}, "invalid"),
])
def test_classify_table(status, reason, summary, label) -> None:
    assert classify(status, reason, summary)[0] == label


def _variant(name: str, data: dict) -> Variant:
    return Variant(name, "test", "none", "m", None, None, data)


def test_sph_with_c0_too_low_for_the_flow_is_labelled_unstable(tmp_path: Path) -> None:
    d = tomllib.loads((CONFIGS / "dam_break.toml").read_text())
    # c0 at the lowest value the scene check admits (5 sqrt(g H) = 7 m/s) is too low for the
    # surge (~2 sqrt(g H)): the density error passes the 2 % the guard is told to accept
    d["sph"].update(c0=7.1, dr=0.005, density_tolerance=0.02)
    d["scene"]["duration"] = 0.2
    o = runner.run_one(_variant("low-c0", d), tmp_path)
    label, detail = classify(o.status, o.reason, o.summary)
    assert label == "sph-unstable", (o.status, o.reason)


def test_breaking_wave_model_case_is_labelled_breaking(tmp_path: Path) -> None:
    d = tomllib.loads((CONFIGS / "flat_bottom_bsq_only.toml").read_text())
    d["bathymetry"]["points"] = [[-10.0, -0.5], [-2.0, -0.5], [5.5, -0.1]]   # 1/19 beach
    d["waves"].update(height=0.14, period=1.5)
    d["scene"]["duration"] = 14.0
    d["gauges"] = []
    o = runner.run_one(_variant("breaking", d), tmp_path)
    label, detail = classify(o.status, o.reason, o.summary)
    assert label == "breaking", (o.status, o.reason, detail)
    x_break = float(detail.split(",")[0].removeprefix("x = "))
    assert -2.0 < x_break < 5.5                                # on the beach


def test_sph_mass_through_open_boundaries_is_not_a_loss() -> None:
    """-3 % mass with -2.9 % net outflow through the driven buffer balances to 0.1 %."""
    ob = {"left": {"total": {"mass_flux_in": -29.0}}, "timing": {"impose": 0.1}}
    summary = {"diagnostics": {"sph": {"mass": 970.0, "mass_error_rel": -0.03,
                                       "open_boundary": ob}}}
    assert classify("completed", "", summary)[0] == "ok"
    ob["left"]["total"]["mass_flux_in"] = 0.0
    assert classify("completed", "", summary)[0] == "mass-loss"


def test_generated_long_wave_is_not_a_mass_loss(tmp_path: Path) -> None:
    """kh = 0.5 in the 13 m flume: the end-time volume is 1 % off (the crest inside the
    domain), its mean over the last period is not; the label is 'ok'."""
    from wavecouple.scene import load
    from wavecouple.study.stability import bsq_sweep

    base = load(CONFIGS / "flat_bottom.toml")
    v = next(v for v in bsq_sweep(base, [0.5], [0.01], periods=4.0) if "nwogu" in v.name)
    v.scene.pop("_axes")
    o = runner.run_one(v, tmp_path)
    assert o.status == "completed", o.reason
    raw = abs(o.summary["diagnostics"]["wave"]["mass"]["volume_drift_rel"])
    label, detail = classify(o.status, o.reason, o.summary, o.out, v.scene["waves"]["period"])
    assert raw > 0.005 and label == "ok", (raw, label, detail)
