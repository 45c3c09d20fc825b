"""MPI SPH: 2 ranks against 1 rank on the dam break and the hydrostatic tank.

Each case runs as ``mpiexec -n R python -m validation.sph.mpi_cases`` (the mpich wheel's
mpiexec in the venv; NUMBA_NUM_THREADS=1 per rank). Oracles: the serial run (1 rank is the
serial solver's arithmetic: no halo, no migration): surge front within 0.5 % at equal
times, bed pressure within 0.1 %, the particle count conserved exactly and the ids after
every migration exactly the initial ones, each once.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from components.sph.mpi.launch import cannot_start
from components.sph.mpi.support import unsupported
from components.sph.params import params_from_scene
from validation.sph.scenes import dam_break_scene

ROOT = Path(__file__).resolve().parents[3]
MPIEXEC = Path(sys.executable).parent / "mpiexec"


def _env() -> dict:
    return {**os.environ, "NUMBA_NUM_THREADS": "1", "PYTHONPATH": str(ROOT)}


@pytest.fixture(scope="module")
def mpiexec() -> Path:
    why = cannot_start(2, _env())
    if why is not None:
        pytest.skip(f"mpiexec cannot start 2 ranks here: {why}")
    return MPIEXEC


def _case(mpiexec: Path, ranks: int, *args: str) -> dict:
    r = subprocess.run([str(mpiexec), "-n", str(ranks), sys.executable, "-m",
                        "validation.sph.mpi_cases", *args],
                       capture_output=True, text=True, timeout=300, env=_env(), cwd=ROOT)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def _conserved(run: dict) -> None:
    assert run["n_global"] == [run["n_global0"]] * len(run["n_global"])
    assert run["n_ids"] == run["n_global0"]
    assert run["ids_unique"] and run["ids_initial"]
    assert run["mass_error_rel"] == 0.0   # masses travel with their rows, none is made


def test_dam_break_two_ranks_equals_one(mpiexec):
    args = ("dam", "--n-width", "15", "--t-end", "0.3")
    one = _case(mpiexec, 1, *args)
    two = _case(mpiexec, 2, *args)
    assert two["ranks"] == 2 and one["ranks"] == 1
    assert two["migrated"] > 100          # the surge crosses the slab boundary
    assert two["rebalances"] >= 1         # and moves the load: the slabs were re-balanced
    assert two["halo_bytes"] > 0
    for run in (one, two):
        _conserved(run)
    f1, f2 = np.array(one["front"]), np.array(two["front"])
    assert f1[-1] > 3.5 * 0.2             # the front has run out (L = 0.2)
    np.testing.assert_allclose(f2, f1, rtol=5e-3)


def test_tank_bed_pressure_two_ranks_equals_one(mpiexec):
    args = ("tank", "--n-depth", "15", "--t-end", "0.3", "--every", "0.1")
    one = _case(mpiexec, 1, *args)
    two = _case(mpiexec, 2, *args)
    for run in (one, two):
        _conserved(run)
    p1, p2 = np.array(one["p_bed"]), np.array(two["p_bed"])
    assert np.all(np.abs(p1 / (1000 * 9.81 * 0.2) - 1) < 0.05)   # hydrostatic at the bed
    np.testing.assert_allclose(p2, p1, rtol=1e-3)
    np.testing.assert_allclose(two["eta"], one["eta"], atol=1e-3 * 0.2)
    # a probe point right at the slab boundary is answered by its owner
    assert 0.1 < two["bounds"][0] < 0.3


def test_unsupported_combinations_are_named():
    scene = dam_break_scene(0.2, 10)
    assert unsupported(params_from_scene(scene)) == []
    scene["sph"]["viscosity"] = "laminar"
    scene["sph"]["nu"] = 1e-6
    bad = unsupported(params_from_scene(scene))
    assert len(bad) == 1 and "sph.viscosity='laminar'" in bad[0]
