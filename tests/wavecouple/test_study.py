"""Study building blocks against independent checks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wavecouple.study.metrics import nrms
from wavecouple.study.pareto import pareto_front
from wavecouple.study.variants import airy_wavelength


def test_pareto_front_on_a_table() -> None:
    cost = [1, 2, 3, 4, 5, 2, math.nan]
    err = [5, 3, 3, 1, 0.5, 4, 0.1]
    assert pareto_front(cost, err) == [0, 1, 3, 4]


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 100), st.floats(0, 100)), min_size=1, max_size=30))
def test_pareto_front_is_exactly_the_non_dominated_set(pts) -> None:
    cost, err = [p[0] for p in pts], [p[1] for p in pts]
    front = set(pareto_front(cost, err))

    def dominated(i: int) -> bool:
        return any(cost[j] <= cost[i] and err[j] <= err[i]
                   and (cost[j], err[j]) != (cost[i], err[i]) for j in range(len(pts)))

    brute = {i for i in range(len(pts)) if not dominated(i)}
    # among exact duplicates the front keeps one representative
    assert front <= brute
    assert {(cost[i], err[i]) for i in front} == {(cost[i], err[i]) for i in brute}


def test_nrms_known_values() -> None:
    t = np.linspace(0, 10, 1001)
    ref = np.sin(t)
    assert nrms(t, ref, t, ref) == 0.0
    assert nrms(t, 1.1 * ref, t, ref) == pytest.approx(0.1, rel=1e-12)
    # a phase error of dphi gives sqrt(2 - 2 cos dphi) for sines over whole periods
    t2 = np.linspace(0, 20 * np.pi, 20001)
    assert nrms(t2, np.sin(t2 + 0.1), t2, np.sin(t2)) == pytest.approx(
        math.sqrt(2 - 2 * math.cos(0.1)), rel=1e-3)


@pytest.mark.parametrize("T, h, L, rel", [
    (1.2, 0.5, 2.05, 5e-3),                      # configs/flat_bottom.toml: L = 2.05 m
    (0.6, 0.5, 0.562, 1e-3),                     # the printed case A: L = 0.562 m
    (2.02, 0.4, 2 * math.pi / 1.681244, 1e-6),   # Beji & Battjes: k = 1.681244 1/m
])
def test_airy_wavelength(T: float, h: float, L: float, rel: float) -> None:
    assert airy_wavelength(T, h) == pytest.approx(L, rel=rel)
    k = 2 * math.pi / airy_wavelength(T, h)
    omega = 2 * math.pi / T
    assert omega ** 2 == pytest.approx(9.81 * k * math.tanh(k * h), rel=1e-12)


def test_the_reference_uncertainty_comes_from_its_run_at_twice_the_dr(tmp_path) -> None:
    from wavecouple.study import speed_accuracy as sa

    def row(name, status, err, ref=False):
        return {"name": name, "family": "full-sph" if "sph" in name else "coupled",
                "status": status, "error_eta_nrms": err, "error_eta_nrms_vs_nwogu": 0.5,
                "cpu_s": 10.0, "reference": ref}

    rows = [row("full-sph-ref", "completed", 0.0, True), row("full-sph-2dr", "completed", 0.6),
            row("one-way-L0-dr1", "completed", 0.3)]
    assert sa.reference_uncertainty(rows) == pytest.approx(0.6 / (2 ** sa.REFERENCE_ORDER - 1))
    rows[1]["status"] = "invalid"
    assert math.isnan(sa.reference_uncertainty(rows))
    assert math.isnan(sa.reference_uncertainty([rows[0], rows[2]]))
    for r in rows:
        r["pareto"] = False
    rows[1]["status"] = "completed"
    sa.chart(rows, tmp_path / "a.png", "band")          # draws with and without the band
    rows[1]["status"] = "invalid"
    sa.chart(rows, tmp_path / "b.png", "no band")
    assert (tmp_path / "a.png").stat().st_size > 10_000 < (tmp_path / "b.png").stat().st_size


def test_quick_study_on_a_tiny_scene(tmp_path, monkeypatch) -> None:
    """The whole speed-accuracy pipeline on a tiny coupled scene: CSV and chart (every
    variant's services in its `wavecouple run` process: the transports are tested elsewhere,
    the study's own work here)."""
    import csv
    from pathlib import Path

    from wavecouple.scene import load
    from wavecouple.study import speed_accuracy

    cfg = Path(__file__).resolve().parents[2] / "configs" / "flat_bottom.toml"
    base = load(cfg, ["scene.duration=0.6", "sph.dr=0.025", "sph.x1=1.2",
                      "gauges=[{name = 'a', x = -2.0}, {name = 'b', x = 0.5}]",
                      "probes=[{name = 'p', x = 0.6, z = -0.3}]",
                      "coupling.transport='library'"])
    rows = speed_accuracy.run(base, tmp_path, quick=True, jobs=2)
    assert (tmp_path / "speed_accuracy.png").stat().st_size > 10_000
    table = list(csv.DictReader((tmp_path / "study.csv").open()))
    assert [r["name"] for r in table] == [r["name"] for r in rows]
    assert table[0]["reference"] == "True" and table[0]["status"] == "completed"
    done = [r for r in table if r["status"] == "completed"]
    assert len(done) >= 8, [(r["name"], r["status"], r["reason"]) for r in table]
    for r in done:
        assert float(r["wall_s"]) > 0 and float(r["cpu_s"]) > 0 and float(r["peak_rss_mb"]) > 0
    assert any(r["pareto"] == "True" for r in table)
    names = [r["name"] for r in table]
    assert "one-way-plan-dr1" in names       # the plan moves the interface next to the wall
    sph_done = [r for r in done if r["family"] != "bsq" and r["reference"] == "False"]
    assert sph_done and all(math.isfinite(float(r["error_pressure_nrms"])) for r in sph_done)
    assert all(r["error_pressure_nrms"] == "nan" for r in table if r["family"] == "bsq")
    # the resume would draw the charts above again from the same rows (4 s): left out
    monkeypatch.setattr(speed_accuracy, "chart", lambda *a, **k: None)
    monkeypatch.setattr(speed_accuracy, "gauge_chart", lambda *a, **k: None)
    again = speed_accuracy.run(base, tmp_path, quick=True, jobs=2)     # resumes: no reruns
    assert [r["wall_s"] for r in again] == [r["wall_s"] for r in rows]


def test_wave_model_variants_stay_off_a_dry_beach() -> None:
    """Seed case B's SPH end is dry (x = 12.6 m, 0.235 m above still water): the wave model
    has no wetting and drying, so its variants end where the water is 5 % of the interface
    depth, with a short sponge, and pass every scene rule."""
    from pathlib import Path

    from wavecouple.scene import load, parse
    from wavecouple.scene_rules import validate
    from wavecouple.study.variants import bsq_only, depth_at

    cfg = Path(__file__).resolve().parents[2] / "configs" / "coastal_protection.toml"
    base = load(cfg)
    for model in ("nwogu", "linear"):
        d = bsq_only(base, model, f"bsq-{model}").scene
        b = d["boussinesq"]
        assert b["right"] == "sponge" and depth_at(d["bathymetry"]["points"], b["x1"]) > 0.02
        assert validate(parse(d, "variant")) == []


def test_a_completed_run_is_reused_only_for_the_same_scene(tmp_path) -> None:
    """Resuming reuses a completed run of the same scene; an edited scene runs again."""
    from pathlib import Path

    from wavecouple.scene import load
    from wavecouple.study import runner
    from wavecouple.study.variants import bsq_only

    cfg = Path(__file__).resolve().parents[2] / "configs" / "flat_bottom.toml"
    v = bsq_only(load(cfg, ["scene.duration=0.4"]), "nwogu", "bsq")
    first = runner.run_one(v, tmp_path)
    assert first.status == "completed", first.reason
    assert runner.run_one(v, tmp_path).wall_s == first.wall_s           # reused
    v.scene["scene"]["duration"] = 0.6
    assert not runner.is_done(v, tmp_path)
    again = runner.run_one(v, tmp_path)
    assert again.status == "completed" and again.summary["sim_time_s"] > 0.5
