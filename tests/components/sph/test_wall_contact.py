"""The wall contact force (components/sph/wall_contact.py) against its closed forms.

Oracles: the force law itself, a head-on approach that must turn at the radius where the
potential U(r) = K r_c / 3 (1 - r/r_c)^3 equals the kinetic energy and leave with the
speed it came in (a conservative force), the barrier midway between two wall particles,
and a film sliding off a block: without the force the dummy wall lets it through at the
corner, with it the film stays out of the block.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from components.sph import wall_contact
from components.sph.params import check_scene, params_from_scene
from components.sph.scheme import derive_params, models_for
from components.sph.solver import Solver
from components.sph.store import FLUID
from components.sph.units import call_unit
from validation.sph.scenes import tank_scene

DR, C0 = 0.005, 20.0


def _params(range_: float = 0.75) -> dict[str, float]:
    return wall_contact.derive({"dr": DR, "c0": C0, "contact_range": range_})


def _accel(px: float, pz: float, walls: np.ndarray, q: dict[str, float]):
    """au, aw of one fluid particle at (px, pz) among wall particles ``walls`` (k x 2)."""
    x = np.concatenate([[px], walls[:, 0]])
    z = np.concatenate([[pz], walls[:, 1]])
    n = x.size
    kind = np.ones(n, dtype=np.int32)
    kind[0] = FLUID
    # neighbour list: every particle sees every other (the unit filters by distance)
    nbr_j = np.array([j for i in range(n) for j in range(n) if j != i], dtype=np.int64)
    nbr_start = np.arange(0, n * (n - 1) + 1, n - 1, dtype=np.int64)
    zeros = np.zeros(nbr_j.size)
    arrays = {"kind": kind, "x": x, "z": z, "au": np.zeros(n), "aw": np.zeros(n)}
    call_unit(wall_contact.CONTACT, n, arrays, q, pairs=(nbr_start, nbr_j, zeros, zeros))
    return arrays["au"][0], arrays["aw"][0], arrays["au"][1:]


def test_force_law_and_reach():
    q = _params()
    rc, K = q["contact_rc"], q["contact_k"]
    assert rc == pytest.approx(0.75 * DR)
    # the barrier midway between two wall particles (dr/2 from each) is v_c^2 / 2
    u_mid = 2.0 * K * rc / 3.0 * (1.0 - 0.5 * DR / rc) ** 3
    assert u_mid == pytest.approx(0.5 * (0.1 * C0) ** 2, rel=1e-12)
    wall = np.array([[0.0, 0.0]])
    for r in (0.05 * rc, 0.3 * rc, 0.7 * rc, 0.99 * rc):
        au, aw, a_wall = _accel(r * 0.6, r * 0.8, wall, q)
        mag = K * (1.0 - r / rc) ** 2
        assert au == pytest.approx(0.6 * mag, rel=1e-12)
        assert aw == pytest.approx(0.8 * mag, rel=1e-12)
        assert a_wall[0] == 0.0            # walls are never pushed
    for r in (rc, 1.2 * rc, DR):           # the lattice spacing and beyond: no force
        assert _accel(r, 0.0, wall, q)[:2] == (0.0, 0.0)
    # range 0 switches the force off
    assert _accel(0.1 * rc, 0.0, wall, _params(0.0))[:2] == (0.0, 0.0)


def test_midway_between_two_wall_particles_the_barrier_stops_vc():
    """Straight down between two wall particles dr apart: a particle slower than v_c turns
    above the row, one faster passes (the energy the barrier was set for)."""
    q = _params()
    vc = 0.1 * C0
    wall = np.array([[-0.5 * DR, 0.0], [0.5 * DR, 0.0]])
    for v0, passes in ((0.97 * vc, False), (1.03 * vc, True)):
        z, v = 0.8 * DR, -v0
        dt = 1e-3 * DR / v0
        a = _accel(0.0, z, wall, q)[1]
        while -0.8 * DR < z < 0.8 * DR + 1e-12:
            v += 0.5 * dt * a
            z += dt * v
            a = _accel(0.0, z, wall, q)[1]
            v += 0.5 * dt * a
        assert (z < 0.0) == passes, (v0 / vc, z)
        assert abs(v) == pytest.approx(v0, rel=1e-3)


def test_head_on_approach_turns_where_energy_says_and_leaves_at_its_speed():
    q = _params()
    rc, K = q["contact_rc"], q["contact_k"]
    v0 = 0.5 * 0.1 * C0                     # half the speed the barrier stops
    wall = np.array([[0.0, 0.0], [DR, 0.0], [-DR, 0.0]])
    x, v = 1.05 * rc, -v0                    # above the middle wall particle, moving down
    dt = 1e-3 * rc / v0
    a = _accel(0.0, x, wall, q)[1]
    xmin = x
    for _ in range(200_000):                # leapfrog (the solver's kick-drift-kick)
        v += 0.5 * dt * a
        x += dt * v
        a = _accel(0.0, x, wall, q)[1]
        v += 0.5 * dt * a
        xmin = min(xmin, x)
        if x > 1.05 * rc:
            break
    # only the middle particle is within reach on the way (the others are at >= dr)
    r_turn = rc * (1.0 - (3.0 * 0.5 * v0 ** 2 / (K * rc)) ** (1.0 / 3.0))
    assert xmin == pytest.approx(r_turn, rel=1e-3)
    assert v == pytest.approx(v0, rel=1e-4)


def _film_over_block(range_: float | None, speed: float):
    """A film three rows thick on a block in a tank, sliding off it at ``speed``."""
    sc = tank_scene(H=0.2, n_depth=40, width=0.2, h_over_dr=2.0, c0=20.0)
    dr = sc["sph"]["dr"]
    sc["obstacles"] = [{"polygon": [[0.05, 0.05], [0.12, 0.05], [0.12, 0.1], [0.05, 0.1]]}]
    sc["sph"]["fluid"] = [{"box": [0.05, 0.1, 0.12, 0.1 + 3 * dr]}]
    if range_ is not None:
        sc["sph"]["wall_contact_range"] = range_
    s = Solver(params_from_scene(sc))
    st = s.store
    st["u"][:st.n][st.kind[:st.n] == FLUID] = speed
    s.scheme.evaluate()
    return s


def _closest_to_wall(s: Solver) -> float:
    st = s.store
    k = st.kind[:st.n]
    x, z = st["x"][:st.n], st["z"][:st.n]
    fx, fz = x[k == FLUID], z[k == FLUID]
    wx, wz = x[k == 1], z[k == 1]
    near = wz > -3.0 * s.p.dr                     # the block and the bed's first rows
    d2 = (fx[:, None] - wx[near][None, :]) ** 2 + (fz[:, None] - wz[near][None, :]) ** 2
    return float(np.sqrt(d2.min()))


@pytest.mark.parametrize("speed", [0.1, 0.3])
def test_film_over_a_corner_stays_out_of_the_block(speed):
    """Seed case B's failure in small: a thin film leaving a block's top over its corner
    is in tension (-150 .. -2 500 Pa), the dummy wall (p_w >= 0) lets a particle through
    between two first-row wall particles within 0.25 s; with the contact force the film
    never reaches the way through a wall row (midway between two of its particles, at
    0.5 dr from both) over 0.6 s: on the block's corner, or on the bed where it lands."""
    s = _film_over_block(0.0, speed)
    with pytest.raises(RuntimeError, match="inside a wall"):
        while s.t < 0.25:
            s.step(s.dt)
    s = _film_over_block(None, speed)
    closest = math.inf
    while s.t < 0.6:
        s.step(s.dt)
        closest = min(closest, _closest_to_wall(s))
    assert closest > 0.52 * s.p.dr, closest / s.p.dr


def test_range_checked_and_read_only_by_dummy_walls():
    sc = tank_scene()
    for bad in (0.5, 0.2):                                  # the hole (0, 0.5]
        sc["sph"]["wall_contact_range"] = bad
        errs = check_scene(sc)
        assert any(f"sph.wall_contact_range={bad:g}: expected" in e for e in errs), errs
    sc["sph"]["wall_contact_range"] = 0.9                   # the option's bound
    errs = check_scene(sc)
    assert any("sph.wall_contact_range = 0.9: Input should be less than or equal to 0.8" in e
               for e in errs), errs
    sc = tank_scene(walls="usaw", h_over_dr=1.5)
    sc["sph"]["wall_contact_range"] = 0.8
    errs = check_scene(sc)
    assert any("sph.wall_contact_range is read by sph.walls='dummy'" in e for e in errs), errs
    p = params_from_scene(tank_scene(wall_contact_range=0.6))
    q = derive_params(p, models_for(p))
    assert q["contact_rc"] == pytest.approx(0.6 * p.dr)


def test_key_reaches_the_running_solver_and_usaw_has_no_contact():
    """Scene file -> schema -> rules -> SPHService.setup -> the scheme's stages and table."""
    from components.sph.service import SPHService
    from wavecouple import scene_rules
    from wavecouple.scene import parse

    data = tank_scene(H=0.2, n_depth=10, width=0.4, wall_contact_range=0.6)
    data["scene"]["duration"] = 0.01
    scene = parse(data)
    assert scene_rules.validate(scene) == []
    svc = SPHService()
    svc.setup(scene.resolved())
    sch = svc.solver.scheme
    assert "wall_contact" in [u.name for u in sch.stages["post"]]
    assert sch.params["contact_rc"] == pytest.approx(0.6 * svc.solver.p.dr)
    usaw = Solver(params_from_scene(tank_scene(H=0.2, n_depth=10, width=0.4, walls="usaw",
                                               h_over_dr=1.5)))
    assert "wall_contact" not in [u.name for u in usaw.scheme.units()]
    assert "contact_rc" not in usaw.scheme.params
