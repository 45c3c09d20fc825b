"""Scene schema, the rules table, overrides, and the resolved-scene round trip."""

from __future__ import annotations

import copy
import tomllib
from pathlib import Path
from typing import get_args

import pytest

from components.sph.options import SPHOptions
from wavecouple import scene_rules
from wavecouple.scene import SceneError, apply_overrides, load, parse, to_toml

CONFIGS = Path(__file__).resolve().parents[2] / "configs"

COUPLED = {
    "scene": {"duration": 1.0},
    "bathymetry": {"points": [[-10.0, -0.5], [2.5, -0.5]]},
    "waves": {"kind": "regular", "height": 0.05, "period": 1.2, "x": -6.0},
    "boussinesq": {"x0": -10.0, "x1": 0.0, "nx": 250, "dt": 0.02, "left": "sponge",
                   "right": "coupled", "sponge": {"left": 3.0}},
    "sph": {"x0": 0.0, "x1": 2.5, "dr": 0.01, "left": "open", "right": "wall"},
    "coupling": {"mode": "two-way"},
    "gauges": [{"name": "a", "x": -2.0}],
}


def test_every_config_parses_and_passes_the_rules() -> None:
    for path in sorted(CONFIGS.glob("*.toml")):
        scene = parse(tomllib.loads(path.read_text()), str(path))
        assert scene_rules.validate(scene, components=False) == [], path.name


def test_unknown_key_and_bad_choice_are_named() -> None:
    data = copy.deepcopy(COUPLED)
    data["sph"]["wals"] = "usaw"
    data["boussinesq"]["model"] = "nwgu"
    with pytest.raises(SceneError) as e:
        parse(data)
    text = str(e.value)
    assert "unknown key 'sph.wals'" in text
    assert "boussinesq.model = 'nwgu': Input should be 'nwogu', 'fnl', 'nlsw' or 'linear'" in text


def test_missing_required_and_bad_values() -> None:
    with pytest.raises(SceneError, match=r"scene.duration: required key is missing"):
        parse({"scene": {}, "bathymetry": {"points": [[0, -1]]}})
    with pytest.raises(SceneError, match=r"bathymetry.points = .*x must increase"):
        parse({"scene": {"duration": 1}, "bathymetry": {"points": [[1, -1], [0, -1]]}})
    with pytest.raises(SceneError, match=r"sph.dr = -0.01: Input should be greater than 0"):
        parse({**COUPLED, "sph": {**COUPLED["sph"], "dr": -0.01}})


def _another_choice(option: str, value: object) -> object:
    """A choice of [sph] ``option`` other than ``value`` (to leave a model unselected)."""
    if isinstance(value, bool):
        return not value
    return next(c for c in get_args(SPHOptions.model_fields[option].annotation) if c != value)


def _model_key_breakers() -> dict[str, object]:
    """R-model-key-KEY: KEY given (at its default) while its model is not selected."""
    def edit(key: str, option: str, value: str):
        return lambda d: d["sph"].update({key: SPHOptions.default(key),
                                          option: _another_choice(option, value)})
    return {f"R-model-key-{k}": edit(k, *needs) for k, needs in SPHOptions.model_keys().items()}


# rule id -> an edit of COUPLED that breaks exactly that rule (None: no scene can, today)
BREAK = {
    "R-coupling-needs-both-models": lambda d: d.pop("sph"),
    "R-both-models-need-a-mode": lambda d: d["coupling"].update(mode="none"),
    "R-coupled-end-needs-feedback": lambda d: (d["coupling"].update(mode="one-way"),
                                               d["boussinesq"].update(x1=3.0, right="coupled")),
    "R-two-way-coupled-end": lambda d: d["boussinesq"].update(right="wall"),
    "R-open-left-needs-a-driver": lambda d: (d.pop("boussinesq"),
                                             d["coupling"].update(mode="none")),
    "R-coupled-sph-left-open": lambda d: d["sph"].update(left="wall"),
    "R-usaw-needs-wendland": None,       # only one kernel exists
    "R-wave-model-covers-buffer": lambda d: d["boussinesq"].update(x1=-1.0),
    "R-coupled-end-at-interface": lambda d: d["boussinesq"].update(x1=0.5),
    "R-one-way-sponge-beyond-interface": lambda d: (
        d["coupling"].update(mode="one-way"),
        d["boussinesq"].update(right="sponge", x1=3.0, sponge={"left": 3.0, "right": 3.5})),
    "R-output-every-window": lambda d: d.update(output={"every": 0.01}),
    "R-unique-gauges": lambda d: d.update(gauges=[{"name": "a", "x": -2.0},
                                                  {"name": "a", "x": -1.0}]),
    "R-connect-addresses": lambda d: d["coupling"].update(connect={"sph": "host:5555"}),
    "R-detrend-longer-than-period": lambda d: d["coupling"].update(feedback_detrend=0.5),
    "R-unique-probes": lambda d: d.update(probes=[{"name": "p", "x": 1.0, "z": -0.2},
                                                  {"name": "p", "x": 2.0, "z": -0.2}]),
    "R-probes-in-sph": lambda d: d.update(probes=[{"name": "p", "x": -1.0, "z": -0.2}]),
    "R-sph-x0-below-x1": lambda d: d["sph"].update(x0=3.0),
    "R-boussinesq-x0-below-x1": lambda d: d["boussinesq"].update(x0=1.0),
    "R-obstacle-simple-polygon": lambda d: d.update(
        obstacles=[{"polygon": [[1.0, -0.5], [1.2, -0.2], [1.2, -0.5], [1.0, -0.2]]}]),
    "R-wave-model-needs-gravity": lambda d: d["scene"].update(g=0.0),
    "R-gauges-in-a-domain": lambda d: d.update(gauges=[{"name": "far", "x": 40.0}]),
    "R-obstacles-in-sph": lambda d: d.update(
        obstacles=[{"polygon": [[-3.0, -0.5], [-2.0, -0.5], [-2.0, -0.3]]}]),
    "R-wave-below-breaking": lambda d: d["waves"].update(height=0.4),
    "R-sph-ranks-features": lambda d: d["sph"].update(ranks=2, walls="usaw"),
    "R-sph-ranks-transport": lambda d: (d["sph"].update(ranks=2),
                                        d["coupling"].update(transport="inproc")),
    **_model_key_breakers(),
    "R-gauge-in-water": lambda d: d.update(
        obstacles=[{"polygon": [[1.0, -0.2], [1.1, -0.2], [1.1, 0.1], [1.0, 0.1]]}],
        gauges=[{"name": "in_block", "x": 1.05}]),
}
RULES = {r.id: r for r in scene_rules.RULES}


def test_the_base_scene_breaks_no_rule() -> None:
    assert scene_rules.validate(parse(COUPLED), components=False) == []


def test_rule_ids_are_unique_and_each_has_a_breaking_scene_here() -> None:
    assert len(RULES) == len(scene_rules.RULES)
    assert set(BREAK) == set(RULES)


@pytest.mark.parametrize("rule_id", sorted(RULES))
def test_each_rule_has_a_failing_scene(rule_id: str) -> None:
    rule, edit = RULES[rule_id], BREAK[rule_id]
    if edit is None:
        pytest.skip("no scene can break this rule with the options that exist today")
    d = copy.deepcopy(COUPLED)
    edit(d)
    scene = parse(d)
    assert rule.broken(scene), rule.reason
    problems = scene_rules.validate(scene, components=False)
    assert any(rule.reason in p for p in problems)


MODE_DEFAULTS = {m.id: m for m in scene_rules.MODE_DEFAULTS}


@pytest.mark.parametrize("default_id", sorted(MODE_DEFAULTS))
def test_each_mode_default_applies_in_its_modes_only_and_a_given_value_wins(
        default_id: str) -> None:
    m = MODE_DEFAULTS[default_id]
    table, key = m.key.split(".")
    for mode in scene_rules.COUPLED_MODES:
        d = copy.deepcopy(COUPLED)
        d["coupling"]["mode"] = mode
        d["boussinesq"].update(right="coupled" if mode != "one-way" else "sponge",
                               x1=0.0 if mode != "one-way" else 3.0)
        scene = parse(d)
        got = getattr(getattr(scene, table), key)
        plain = getattr(type(getattr(scene, table))(), key)
        expected = (m.value(scene) if callable(m.value) else m.value) if mode in m.modes \
            else plain
        assert got == expected, (mode, got)
    d = copy.deepcopy(COUPLED)                # two-way: every mode default applies to it
    value = m.value(parse(d)) if callable(m.value) else m.value
    own = [{"box": [0.0, -0.5, 2.5, -0.1]}] if key == "fluid" \
        else _another_choice(key, value) if isinstance(value, str) else 0.01
    d[table][key] = own
    options = getattr(parse(d), table)
    assert getattr(options, key) == getattr(type(options).model_validate({key: own}), key)


def test_overrides() -> None:
    d = apply_overrides(COUPLED, ["scene.duration=2.5", "sph.walls=usaw", "coupling.mode=none",
                                  "output.every=0.5", "waves.seed=3"])
    assert d["scene"]["duration"] == 2.5 and d["sph"]["walls"] == "usaw"
    assert d["output"]["every"] == 0.5 and d["waves"]["seed"] == 3
    assert COUPLED["scene"]["duration"] == 1.0            # the input is not modified
    with pytest.raises(SceneError, match="expected KEY.SUB=VALUE"):
        apply_overrides(COUPLED, ["nonsense"])


def test_resolved_scene_round_trips_through_toml() -> None:
    for path in sorted(CONFIGS.glob("*.toml")):
        scene = parse(tomllib.loads(path.read_text()))
        again = parse(tomllib.loads(to_toml(scene.resolved())))
        assert again.resolved() == scene.resolved(), path.name


def test_load_reports_file_problems(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match="no such scene file"):
        load(tmp_path / "nope.toml")
    (tmp_path / "bad.toml").write_text("[scene\n")
    with pytest.raises(SceneError, match="not valid TOML"):
        load(tmp_path / "bad.toml")


def test_feedback_keys_reach_the_coupler_and_bad_values_are_named() -> None:
    from components.coupler.feedback import Feedback
    from wavecouple.run import coupling_settings

    scene = parse(COUPLED)
    c = coupling_settings(scene)
    assert (c.feedback, c.feedback_detrend) == ("characteristic", 0.0)
    other = parse({**COUPLED, "coupling": {"mode": "implicit", "feedback": "state",
                                           "feedback_detrend": 3.0}})
    c = coupling_settings(other)
    assert (c.feedback, c.feedback_detrend) == ("state", 3.0)
    with pytest.raises(SceneError) as e:
        parse({**COUPLED, "coupling": {"mode": "two-way", "feedback": "riemann",
                                       "feedback_detrend": -1.0}})
    text = str(e.value)
    assert "coupling.feedback = 'riemann': Input should be 'characteristic' or 'state'" in text
    assert "coupling.feedback_detrend = -1.0: Input should be greater than or equal to 0" in text
    with pytest.raises(ValueError, match="coupling.feedback = 'dirichlet': expected one of"):
        Feedback(kind="dirichlet")


def test_model_keys_pass_with_their_model_and_bounds_are_named() -> None:
    usaw = {"walls": "usaw", "usaw_max_segments": 16, "usaw_wall_dmin": 0.3,
            "usaw_continuity_wall": 1.0}
    keps = {"viscosity": "k-epsilon", "k_init": 1e-5, "eps_init": 1e-6,
            "wall_roughness": 1e-3, "k_min": 1e-10, "eps_min": 1e-12}
    scene = parse({**COUPLED, "sph": {**COUPLED["sph"], **usaw, **keps}})
    assert scene_rules.validate(scene, components=False) == []
    assert scene.resolved()["sph"]["usaw_continuity_wall"] == 1.0
    keys_only = {k: v for k, v in keps.items() if k != "viscosity"}
    problems = scene_rules.validate(parse({**COUPLED, "sph": {**COUPLED["sph"], **keys_only}}),
                                    components=False)
    assert any(p.startswith("sph.k_init / sph.viscosity: sph.k_init is read only with "
                            "sph.viscosity = 'k-epsilon'") for p in problems), problems
    with pytest.raises(SceneError) as e:
        parse({**COUPLED, "sph": {**COUPLED["sph"], "walls": "usaw",
                                  "usaw_continuity_wall": 3.0, "usaw_max_segments": 2.5,
                                  "k_init": 0.0, "wall_roughness": -1.0}})
    text = str(e.value)
    assert "sph.usaw_continuity_wall = 3.0: Input should be less than or equal to 2" in text
    assert "sph.usaw_max_segments = 2.5" in text
    assert "sph.k_init = 0.0: Input should be greater than 0" in text
    assert "sph.wall_roughness = -1.0: Input should be greater than or equal to 0" in text


def test_feedback_scenes_drive_the_buffer_from_its_centre() -> None:
    """Two-way and implicit scenes ask for the buffer's driving state at its centre (asked
    at the face, the wave model's end node carries SPH's own feedback: a loop with no lag
    that blew up seed case A); one-way scenes keep the open boundary's default (the face);
    an explicit choice wins, and a bad one is named."""
    assert load(CONFIGS / "flat_bottom_two_way.toml").sph.buffer_drive_at == "centre"
    assert load(CONFIGS / "flat_bottom_two_way.toml",
                ["coupling.mode=implicit"]).sph.buffer_drive_at == "centre"
    assert load(CONFIGS / "flat_bottom.toml").sph.buffer_drive_at == "face"
    assert load(CONFIGS / "flat_bottom_two_way.toml",
                ["sph.buffer_drive_at=face"]).sph.buffer_drive_at == "face"
    with pytest.raises(SceneError, match="buffer_drive_at"):
        load(CONFIGS / "flat_bottom.toml", ["sph.buffer_drive_at=middle"])


def test_coupled_scenes_leave_the_ledger_off() -> None:
    """Coupled buffers keep the mass the fluid lets through: no flux ledger unless the
    scene asks for it (held to the wave model's flux, seed case A one-way filled SPH's
    domain); an explicit choice wins, and a bad one is named."""
    assert load(CONFIGS / "flat_bottom.toml").sph.buffer_flux_control == "none"
    assert load(CONFIGS / "flat_bottom_two_way.toml").sph.buffer_flux_control == "none"
    assert load(CONFIGS / "flat_bottom.toml",
                ["sph.buffer_flux_control=ledger"]).sph.buffer_flux_control == "ledger"
    with pytest.raises(SceneError, match="buffer_flux_control"):
        load(CONFIGS / "flat_bottom.toml", ["sph.buffer_flux_control=always"])


def test_coupled_walls_are_free_slip_with_artificial_viscosity_only() -> None:
    """M-coupled-free-slip: artificial viscosity's shear is numerical, a physical viscosity's
    is not; a standalone scene keeps the option's default."""
    d = copy.deepcopy(COUPLED)
    assert parse(d).sph.slip == "free-slip"
    d["sph"].update(viscosity="laminar", nu=1e-6)
    assert parse(d).sph.slip == "no-slip"
    d = copy.deepcopy(COUPLED)
    d["coupling"]["mode"] = "none"
    assert parse(d).sph.slip == SPHOptions.default("slip") == "no-slip"
