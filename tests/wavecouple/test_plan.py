"""Automatic SPH extent: the interface lands seaward of where the wave model fails."""

from __future__ import annotations

import tomllib
from pathlib import Path

from wavecouple.scene import parse
from wavecouple.study.plan import make_plan

CONFIGS = Path(__file__).resolve().parents[2] / "configs"


def _scene(name: str, **sph):
    d = tomllib.loads((CONFIGS / name).read_text())
    d["sph"].update(sph)
    return parse(d)


def test_coastal_protection_interface_is_seaward_of_slope_and_blocks() -> None:
    p = make_plan(_scene("coastal_protection.toml"), margin_wavelengths=0.5, duration=4.0)
    assert p.reasons["steep bathymetry"] == 10.5            # the 1/3 slope starts there
    assert p.reasons["obstacle"] is not None and p.reasons["obstacle"] > 10.5
    assert p.limit_x <= 10.5 and p.interface_x < p.limit_x
    assert p.cost_ratio < 1.0


def test_geometry_margin_is_the_evanescent_decay_length() -> None:
    """Seaward of the 1/3 slope the margin is where the first evanescent mode of linear
    theory is down to 5 %: k_1 solves omega^2 = -g k tan(k h) (checked here by its
    residual, and against the deep-water bounds pi/2 < k_1 h < pi), d = ln 20 / k_1 ~ 0.49 m
    at h = 0.465 m, T = 1.5 s -- which lands on the paper's hand-placed x = 10 m."""
    import math

    import pytest

    from wavecouple.study.plan import evanescent_wavenumber

    for T, h in ((1.5, 0.465), (0.6, 0.5), (8.0, 0.3)):
        k = evanescent_wavenumber(T, h)
        w = 2 * math.pi / T
        assert abs(w * w + 9.81 * k * math.tan(k * h)) < 1e-8 * w * w
        assert math.pi / 2 < k * h < math.pi
    with pytest.raises(ValueError, match="depth"):
        evanescent_wavenumber(1.5, 0.0)
    p = make_plan(_scene("coastal_protection.toml"), duration=4.0)
    k1 = evanescent_wavenumber(1.5, 0.465)
    assert p.limit == "steep bathymetry" and "evanescent" in p.margin_rule
    assert p.margin_m == pytest.approx(math.log(20) / k1, rel=1e-9)
    assert 9.95 < p.interface_x < 10.05, p.text()


def test_a_wave_too_steep_to_exist_needs_sph_from_its_source() -> None:
    # the seed's printed case A: H/L = 0.214 > the Miche limit: it breaks where it is made
    scene = _scene("flat_bottom_paper.toml")
    p = make_plan(scene, margin_wavelengths=0.5, duration=3.0)
    assert p.reasons["steeper than Miche"] == scene.waves.x
    assert p.limit in ("steeper than Miche", "breaking onset")   # both say it breaks there
    assert p.limit_x <= scene.waves.x and p.interface_x < scene.waves.x


def _analytic_breaking_x(H0: float, T: float, h0: float, x_toe: float, slope: float) -> float:
    """Linear shoaling (energy flux H^2 c_g constant) until H/h = 0.78."""
    import math

    from wavecouple.study.variants import airy_wavelength

    def cg(h: float) -> float:
        k = 2 * math.pi / airy_wavelength(T, h)
        c = 2 * math.pi / T / k
        return 0.5 * c * (1 + 2 * k * h / math.sinh(2 * k * h))

    x = x_toe
    while True:
        h = h0 - (x - x_toe) * slope
        if H0 * math.sqrt(cg(h0) / cg(h)) / h >= 0.78:
            return x
        x += 0.01


def test_depth_limited_breaking_on_the_slope_is_found() -> None:
    d = tomllib.loads((CONFIGS / "coastal_protection.toml").read_text())
    d["waves"].update(kind="regular", height=0.1, period=1.5)
    d["obstacles"] = []
    d["bathymetry"]["points"] = [[0.0, -0.465], [10.5, -0.465], [18.0, 0.035]]   # 1/15
    d["sph"]["x1"] = 18.0
    p = make_plan(parse(d), margin_wavelengths=0.5, duration=14.0)
    x_analytic = _analytic_breaking_x(0.1, 1.5, 0.465, 10.5, 1 / 15)
    assert p.reasons["breaking onset"] is not None                  # the model saw it too
    assert abs(p.limit_x - x_analytic) < 0.5, (p.text(), x_analytic)
    assert p.interface_x < x_analytic - 0.25                        # seaward, with a margin


def test_calm_flat_flume_needs_sph_only_near_the_wall() -> None:
    p = make_plan(_scene("flat_bottom.toml"), margin_wavelengths=0.5, duration=4.0)
    assert p.limit == "wall at the SPH end" and p.limit_x == 2.5
    assert 0.0 < p.interface_x < 2.5 and p.cost_ratio < 0.2


def test_a_wave_far_from_breaking_against_a_wall_is_not_called_breaking() -> None:
    """Seed case A (valid variant): H/L = 0.06 on a flat bed, half the Miche limit, ends at
    a wall. The wall's standing wave (slopes up to 2 k a, past the progressive-wave limit
    the indicator uses) must not be reported as breaking: the pre-run absorbs at the end,
    and the interface is placed from the wall alone."""
    plan = make_plan(_scene("flat_bottom.toml"))
    assert plan.reasons["breaking onset"] is None
    assert plan.limit == "wall at the SPH end"
    assert 0.0 < plan.interface_x < 2.5


def test_auto_extent_keeps_the_users_dr_and_study_copies_fit_the_depth() -> None:
    """``sph.x0 = "auto"`` moves the interface only: a dr the depth does not divide (0.5 m
    / 0.03 m = 16.7 rows) stays as the user gave it (the level warning says so); the
    study's coarser copies fit it (0.5 / 17 m), except with obstacles (their faces are
    laid out on the scene's own lattice)."""
    from wavecouple.scene import load
    from wavecouple.study.variants import coupled

    sc = load(CONFIGS / "flat_bottom.toml", ["sph.x0=auto", "sph.dr=0.03",
                                             "scene.duration=4.0"])
    assert sc.sph.dr == 0.03
    base = load(CONFIGS / "flat_bottom.toml", ["sph.dr=0.03"])
    assert coupled(base, "one-way", -1.0, 0.03, "v").scene["sph"]["dr"] == 0.03
    assert coupled(base, "one-way", -1.0, 0.03, "v", fit_depth=True).scene["sph"]["dr"] \
        == 0.5 / 17
    b = load(CONFIGS / "coastal_protection.toml")
    assert coupled(b, "one-way", 10.0, 0.01, "v", fit_depth=True).scene["sph"]["dr"] == 0.01
