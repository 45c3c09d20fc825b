"""Scene reading and rejection of invalid combinations (each with a message naming the key)."""

import copy
import re

import numpy as np
import pytest

from components.sph.params import check_scene, params_from_scene
from validation.sph.scenes import tank_scene


def test_defaults_and_values():
    p = params_from_scene(tank_scene())
    assert p.walls == "dummy" and p.kernel == "wendland_c2"
    assert p.h == pytest.approx(1.5 * 0.02)
    assert p.B == pytest.approx(1000 * p.c0 ** 2 / 7)
    minimal = {"sph": {"fluid": [{"box": [0.0, -0.5, 1.0, 0.0]}]},
               "bathymetry": {"points": [[-1.0, -0.5], [3.0, -0.5]]}}
    q = params_from_scene(minimal)
    assert (q.dr, q.c0, q.h_over_dr, q.viscosity) == (0.01, 20.0, 2.0, "artificial")
    assert check_scene(minimal) == []


def scene_with(**sph):
    s = tank_scene()
    s["sph"].update(sph)
    return s


@pytest.mark.parametrize("change, key", [
    ({"c0": -5.0}, "sph.c0"),
    ({"c0": 2.0}, "sph.c0"),                      # Mach too high for a 0.5 m column
    ({"dr": 0.2}, "sph.x0"),                      # dr larger than the geometry
    ({"h_over_dr": 3.0}, "sph.h_over_dr"),
    ({"left": "outlet"}, "sph.left='outlet'"),
    ({"left": "periodic"}, "periodic"),
    ({"viscosity": "laminar", "nu": 0.0}, "sph.nu"),
    ({"cfl": 0.9}, "sph.cfl"),
    ({"z1": 0.01}, "sph.z1"),
    ({"fluid": [{"box": [0.0, 0.0, 0.01, 0.5]}]}, "sph.fluid[0]"),
])
def test_invalid_sph_values_are_listed(change, key):
    msgs = check_scene(scene_with(**change))
    assert any(key in m for m in msgs), msgs
    with pytest.raises(ValueError, match=key.replace("[", r"\[").replace("]", r"\]")
                       .replace("(", r"\(")):
        params_from_scene(scene_with(**change))


@pytest.mark.parametrize("change, key", [
    ({"walls": "mirror"}, "sph.walls"),
    ({"kernel": "cubic_spline"}, "sph.kernel"),    # neither wall model integrates it
    ({"viscosity": "sps"}, "sph.viscosity"),
    ({"body_force": [1.0]}, "sph.body_force"),
    ({"dr": "fine"}, "sph.dr"),
    ({"fluid": [{"box": [0, 0, 1]}]}, "sph.fluid[0].box"),
])
def test_malformed_values_name_the_key(change, key):
    with pytest.raises(ValueError, match=key.replace("[", r"\[").replace("]", r"\]")):
        params_from_scene(scene_with(**change))
    assert any(key in m for m in check_scene(scene_with(**change)))


def test_geometry_rejections():
    s = tank_scene()
    bow_tie = copy.deepcopy(s)
    bow_tie["obstacles"] = [{"polygon": [[0.4, 0.0], [0.6, 0.2], [0.6, 0.0], [0.4, 0.2]]}]
    assert any("self-intersecting" in m for m in check_scene(bow_tie))
    tiny = copy.deepcopy(s)
    tiny["obstacles"] = [{"polygon": [[0.5, 0.0], [0.52, 0.0], [0.52, 0.3], [0.5, 0.3]]}]
    assert any("obstacles[0]" in m and "2 dr" in m for m in check_scene(tiny))
    overhang = copy.deepcopy(s)
    overhang["bathymetry"]["points"] = [[-1.0, 0.0], [0.5, 0.0], [0.4, 0.1], [2.0, 0.1]]
    assert any("bathymetry.points" in m for m in check_scene(overhang))
    short = copy.deepcopy(s)
    short["bathymetry"]["points"] = [[0.2, 0.0], [2.0, 0.0]]
    assert any("cover" in m for m in check_scene(short))
    ok = copy.deepcopy(s)
    ok["obstacles"] = [{"polygon": [[0.4, 0.0], [0.6, 0.0], [0.6, 0.2], [0.4, 0.2]]}]
    assert check_scene(ok) == []


def _block(x: float, z: float, size: float = 0.1) -> dict:
    return {"polygon": [[x, z], [x + size, z], [x + size, z + size], [x, z + size]]}


def test_water_gaps_narrower_than_three_spacings_are_rejected():
    """Seed case B's blocks sit 0.05 m off the slope and from each other: at dr = 0.02
    (2.5 spacings) particles were squeezed into the walls within 0.06 s; at 5 they run."""
    s = tank_scene()
    dr = s["sph"]["dr"]
    assert dr == pytest.approx(0.02)
    bed = max(q[1] for q in s["bathymetry"]["points"])
    raised = copy.deepcopy(s)
    raised["obstacles"] = [_block(0.4, bed + 2.5 * dr)]
    msgs = check_scene(raised)
    assert any("obstacles[0]" in m and "water gap to the bed" in m and "3 particle" in m
               for m in msgs), msgs
    pair = copy.deepcopy(s)
    pair["obstacles"] = [_block(0.3, bed + 0.1), _block(0.3 + 0.1 + 2 * dr, bed + 0.1)]
    msgs = check_scene(pair)
    assert any("obstacles[0]" in m and "obstacles[1]" in m for m in msgs), msgs
    wide = copy.deepcopy(s)
    wide["obstacles"] = [_block(0.3, bed + 5 * dr), _block(0.3 + 0.1 + 5 * dr, bed + 5 * dr)]
    assert check_scene(wide) == []


def test_usaw_or_k_epsilon_plugins_resolve_or_say_why():
    # the plug-ins live in components/sph/usaw and components/sph/turbulence (another
    # helper); until they expose MODEL the scene is rejected with a reason, never silently
    for change in ({"walls": "usaw"}, {"viscosity": "k-epsilon"}):
        msgs = check_scene(scene_with(**change))
        assert msgs == [] or any("plug-in" in m or "usaw" in m or "epsilon" in m
                                 for m in msgs), msgs


MODEL_KEYS = {"usaw_max_segments": 24, "usaw_wall_dmin": 0.3, "usaw_continuity_wall": 1.0,
              "k_init": 2e-5, "eps_init": 3e-6, "wall_roughness": 1e-4, "k_min": 1e-11,
              "eps_min": 1e-13}


def keps_scene(**sph):
    return tank_scene(H=0.2, n_depth=10, width=0.4, h_over_dr=1.3, walls="usaw",
                      viscosity="k-epsilon", **sph)


def test_model_keys_reach_the_running_solver():
    """Scene file -> schema -> rules -> SPHService.setup -> the scheme's parameter table."""
    from components.sph.service import SPHService
    from wavecouple import scene_rules
    from wavecouple.scene import parse

    data = keps_scene(**MODEL_KEYS)
    data["scene"]["duration"] = 0.01
    scene = parse(data)
    assert scene_rules.validate(scene) == []
    svc = SPHService()
    svc.setup(scene.resolved())
    s = svc.solver
    q = s.scheme.params
    assert (q["usaw_max_segments"], q["usaw_dmin"], q["usaw_cwall"]) == (24, 0.3, 1.0)
    assert (q["keps_k0"], q["keps_eps0"], q["keps_ks"]) == (2e-5, 3e-6, 1e-4)
    assert (q["keps_k_min"], q["keps_eps_min"]) == (1e-11, 1e-13)
    assert s.scheme.arrays["usaw_pair_seg"].shape[1] == 24  # K columns of the pair arrays
    st = s.store
    fl = st.kind[:st.n] == 0
    np.testing.assert_array_equal(st["k"][:st.n][fl], 2e-5)
    np.testing.assert_array_equal(st["eps"][:st.n][fl], 3e-6)
    svc.advance(5 * s.dt)
    assert s.scheme.arrays["keps_stats"][2] > 0  # the k-epsilon units ran with them
    # without the keys the options' defaults apply (one place: components/sph/options.py)
    d = params_from_scene(keps_scene())
    assert d.model_params() == {"usaw_max_segments": 32, "usaw_dmin": 0.25, "usaw_cwall": 2.0,
                                "keps_k0": 1e-6, "keps_eps0": 1e-7, "keps_ks": 0.0,
                                "keps_k_min": 1e-12, "keps_eps_min": 1e-14}


@pytest.mark.parametrize("change, key", [
    ({"k_init": 1e-5}, "sph.k_init is read by sph.viscosity='k-epsilon' only"),
    ({"wall_roughness": 1e-3, "walls": "usaw", "viscosity": "laminar", "nu": 1e-6},
     "sph.wall_roughness is read by sph.viscosity='k-epsilon' only"),
    ({"usaw_continuity_wall": 1.0}, "sph.usaw_continuity_wall is read by sph.walls='usaw'"),
    ({"walls": "usaw", "usaw_continuity_wall": 3.0}, "sph.usaw_continuity_wall = 3.0"),
    ({"walls": "usaw", "usaw_wall_dmin": 0.0}, "sph.usaw_wall_dmin = 0.0"),
    ({"walls": "usaw", "usaw_max_segments": 2}, "sph.usaw_max_segments = 2"),
    ({"walls": "usaw", "viscosity": "k-epsilon", "k_min": 0.0}, "sph.k_min"),
    ({"walls": "usaw", "h_over_dr": 2.2}, "sph.h_over_dr=2.2: USAW"),  # usaw.MODEL.check
])
def test_model_key_and_model_check_problems_are_listed(change, key):
    msgs = check_scene(scene_with(**change))
    assert any(key in m for m in msgs), msgs
    with pytest.raises(ValueError, match=re.escape(key)):
        params_from_scene(scene_with(**change))


def test_model_key_type_is_named():
    with pytest.raises(ValueError, match=r"sph.usaw_max_segments = 24.5: Input should be a "
                                         r"valid integer"):
        params_from_scene(scene_with(walls="usaw", usaw_max_segments=24.5))


def test_wavecouple_validate_lists_model_checks(tmp_path):
    """`wavecouple validate` reaches usaw.MODEL.check (h/dr outside [1, 2])."""
    import subprocess
    import sys
    from pathlib import Path

    from wavecouple.scene import to_toml

    data = scene_with(walls="usaw", h_over_dr=2.2)
    data["scene"]["duration"] = 1.0
    path = tmp_path / "usaw.toml"
    path.write_text(to_toml(data))
    exe = Path(sys.executable).parent / "wavecouple"
    r = subprocess.run([str(exe), "validate", str(path)], capture_output=True, text=True,
                       timeout=300)
    out = " ".join((r.stdout + r.stderr).split())
    assert r.returncode == 2, out
    assert "sph.h_over_dr=2.2: USAW segments of length dr need 1 <= h/dr <= 2" in out


def test_a_water_level_off_the_particle_rows_is_reported_with_the_spacings_that_fit():
    """Each lattice row carries dr of depth, so the filled water ends on a row face: seed
    case B's 0.465 m at dr = 0.01 (46.5 rows) starts 5 mm low. A warning (not an error:
    obstacles laid out on the scene's lattice can need that dr) naming the box, the offset
    and the spacings that fit (0.465 / 46 and / 47)."""
    from components.sph.geometry import fitting_dr, level_offset
    from components.sph.params import warn_scene

    assert level_offset(0.0, -0.465, 0.01) == pytest.approx(-0.005)
    assert level_offset(0.0, -0.465, 0.005) == pytest.approx(0.0, abs=1e-15)
    assert level_offset(0.0, -0.465, 0.02) == pytest.approx(-0.005)       # 23.25 rows
    assert level_offset(0.3, 0.0, 0.04) == pytest.approx(-0.02)           # 7.5 rows: down
    assert level_offset(0.31, 0.0, 0.04) == pytest.approx(0.01)           # 7.75: up
    assert fitting_dr(0.465, 0.01) == pytest.approx((0.465 / 46, 0.465 / 47))
    s = tank_scene(H=0.465, n_depth=93)
    s["sph"]["dr"] = 0.01
    assert check_scene(s) == []
    msgs = warn_scene(s)
    assert len(msgs) == 1 and "sph.fluid[0] top z = 0.465" in msgs[0], msgs
    assert "-0.50 dr" in msgs[0] and "5 mm too low" in msgs[0], msgs
    assert "0.0101087 or 0.00989362" in msgs[0], msgs
    s["sph"]["dr"] = 0.465 / 46 * (1 + 0.09 / 46)        # 0.09 dr off: within tolerance
    assert warn_scene(s) == []


def test_the_level_warning_reaches_validate_and_the_run_summary():
    from pathlib import Path

    from components.sph.service import SPHService
    from wavecouple.scene import load
    from wavecouple.scene_rules import warnings

    ROOT = Path(__file__).resolve().parents[3]
    sc = load(ROOT / "configs" / "coastal_protection.toml", ["sph.dr=0.01"])
    assert any("5 mm too low" in w for w in warnings(sc))
    assert not any("too low" in w for w in warnings(load(ROOT / "configs" /
                                                             "coastal_protection.toml")))
    svc = SPHService()
    svc.setup(tank_scene(H=0.465, n_depth=93, width=0.2, dr=0.01))
    assert any("5 mm too low" in w for w in svc.diagnostics()["warnings"])
    import subprocess
    import sys

    exe = Path(sys.executable).parent / "wavecouple"
    r = subprocess.run([str(exe), "validate", str(ROOT / "configs" / "coastal_protection.toml"),
                        "--set", "sph.dr=0.01"], capture_output=True, text=True, timeout=300)
    out = " ".join((r.stdout + r.stderr).split())
    assert r.returncode == 0, out
    # the message reaches the terminal whole (rich markup would eat "[[sph.fluid]]")
    assert "without [[sph.fluid]] fill to the still-water level" in out, out
    assert "5 mm too low" in out, out


def test_a_fitted_spacing_fills_the_box_volume():
    """Oracle: the box's area. At dr = 0.465 / 47 a tank 100 dr wide holds 47 rows, i.e.
    n dr^2 = 0.465 m x 100 dr; at 0.01 it would hold 46 rows, 0.46 m."""
    from components.sph.geometry import build_geometry, fluid_particles

    dr = 0.465 / 47
    s = tank_scene(H=0.465, n_depth=47, width=100 * dr)
    p = params_from_scene(s)
    x, z, _ = fluid_particles(build_geometry(p), p)
    assert x.size * p.dr ** 2 == pytest.approx(0.465 * 100 * dr, rel=1e-9)
    assert z.max() + p.dr / 2 == pytest.approx(0.465, abs=1e-12)
