"""Validate = run: each scene `run` refused with a traceback or ran
wrongly is refused by `validate` with the same one-line problem, and `run` prints the
warnings `validate` prints."""

from __future__ import annotations

import copy
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from wavecouple.scene import SceneError, load, to_toml

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "configs"
FLAT = tomllib.loads((CONFIGS / "flat_bottom.toml").read_text())
DAM = tomllib.loads((CONFIGS / "dam_break.toml").read_text())
BSQ = tomllib.loads((CONFIGS / "flat_bottom_bsq_only.toml").read_text())


def _write(tmp_path: Path, data: dict, name: str = "scene.toml") -> Path:
    p = tmp_path / name
    p.write_text(to_toml(data))
    return p


def _edit(base: dict, fn) -> dict:
    d = copy.deepcopy(base)
    fn(d)
    return d


# defect -> (scene, text the one problem must contain, text it must not contain)
DEFECTS = {
    "gauge outside the domains": (
        _edit(FLAT, lambda d: d["gauges"].append({"name": "far", "x": 100.0})),
        "outside every modelled domain: 'far' at x = 100.0", None),
    "NaN gauge position": (
        _edit(FLAT, lambda d: d["gauges"].append({"name": "nan", "x": float("nan")})),
        "gauges[6].x = nan: Input should be a finite number", None),
    "infinite duration": (
        _edit(FLAT, lambda d: d["scene"].update(duration=float("inf"))),
        "scene.duration = inf: Input should be a finite number", None),
    "obstacle outside the SPH domain": (
        _edit(FLAT, lambda d: d.update(obstacles=[{"polygon": [[50.0, -0.5], [51.0, -0.5],
                                                               [51.0, -0.2]]}])),
        "obstacles[0] spans x = 50.0..51.0", None),
    "self-intersecting polygon": (
        _edit(FLAT, lambda d: (d.update(obstacles=[{"polygon": [[1.0, -0.5], [1.2, -0.2],
                                                                [1.2, -0.5], [1.0, -0.2]]}]),
                               d["gauges"].append({"name": "in_bowtie", "x": 1.1}))),
        "obstacles[0].polygon: self-intersecting polygon", "gauge"),
    "sph.x0 > sph.x1": (
        _edit(FLAT, lambda d: d["sph"].update(x0=3.0)),
        "sph.x0 must be below sph.x1 (sph.x0 = 3.0, sph.x1 = 2.5)", "sponge"),
    "damping_length = 0 in a backwards domain": (
        _edit(DAM, lambda d: d["sph"].update(x0=0.9, damping_length=0.0)),
        "sph.x0 must be below sph.x1", "80 %"),
    "12 m wave in 0.5 m of water": (
        _edit(FLAT, lambda d: d["waves"].update(height=12.0)),
        "waves.height = 12.0 m at x = -6.5 m, depth 0.5 m: H/h = 24", None),
    "solitary wave above the breaking limit at its default crest": (
        _edit(BSQ, lambda d: (d["waves"].update(kind="solitary", height=0.45),
                              d["waves"].pop("period"), d["waves"].pop("x"))),
        "H/h = 0.9", None),
}


@pytest.mark.parametrize("name", sorted(DEFECTS))
def test_validate_refuses_each_defect_with_its_own_one_line_problem(
        name: str, tmp_path: Path) -> None:
    data, expected, unwanted = DEFECTS[name]
    with pytest.raises(SceneError) as err:
        load(_write(tmp_path, data))
    (problem,) = err.value.problems
    assert expected in problem and "\n" not in problem
    assert unwanted is None or unwanted not in problem


def test_breaking_input_is_accepted_when_the_scene_says_so(tmp_path: Path) -> None:
    data = _edit(BSQ, lambda d: d["waves"].update(height=0.45, allow_breaking_input=True))
    scene = load(_write(tmp_path, data))
    from wavecouple.scene_rules import warnings

    assert any("exceeds 0.78: the wave breaks" in w for w in warnings(scene))
    with pytest.raises(SceneError, match="allow_breaking_input = true"):
        load(_write(tmp_path, _edit(BSQ, lambda d: d["waves"].update(height=0.45))))


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "wavecouple", *args], capture_output=True,
                          text=True, timeout=300, cwd=ROOT)


@pytest.mark.parametrize("name", ["gauge outside the domains", "sph.x0 > sph.x1",
                                  "12 m wave in 0.5 m of water"])
def test_run_refuses_what_validate_refuses_with_the_same_message(
        name: str, tmp_path: Path) -> None:
    path = _write(tmp_path, DEFECTS[name][0])
    v = _cli("validate", str(path))
    r = _cli("run", str(path), "--out", str(tmp_path / "out"))
    assert v.returncode == r.returncode == 2, (v.stderr, r.stderr)
    assert "Traceback" not in v.stderr + r.stderr
    assert DEFECTS[name][1] in v.stderr
    assert v.stderr == r.stderr
    assert not (tmp_path / "out" / "summary.json").exists()


def test_run_prints_the_warnings_validate_prints(tmp_path: Path) -> None:
    data = _edit(BSQ, lambda d: (d["scene"].update(duration=0.06),
                                 d["boussinesq"]["sponge"].update(left=1.0)))
    path = _write(tmp_path, data)
    v = _cli("validate", str(path))
    r = _cli("run", str(path), "--out", str(tmp_path / "out"), "--transport", "library")
    assert v.returncode == 0 and r.returncode == 0, (v.stderr, r.stderr)
    warned = [line for line in v.stderr.splitlines() if line.startswith("warning:")]
    assert any("left sponge (1 m) is shorter than one wavelength" in w for w in warned)
    for w in warned:
        assert w in r.stderr
