"""The SPH package's threading layer: TBB with more than one numba thread, OpenMP on one,
the user's NUMBA_THREADING_LAYER kept, and (slow) the same particles bit for bit on
either layer.

Each case is a fresh interpreter: the layer is fixed at a process's first parallel kernel.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from components.sph.threading_layer import tbb_library

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.dirname(__file__))))

LAYER_PROGRAM = r"""
import json
import components.sph
import numba
import numpy as np
from numba import njit, prange

@njit(parallel=True)
def total(a):
    s = 0.0
    for i in prange(a.size):
        s += a[i]
    return s

assert total(np.ones(1000)) == 1000.0
print(json.dumps({"layer": numba.threading_layer(), "threads": numba.get_num_threads()}))
"""

PROGRAM = r"""
import hashlib, json, sys
import components.sph
import numba
from components.sph.params import params_from_scene
from components.sph.solver import Solver
scene = {"scene": {"g": 9.81}, "bathymetry": {"points": [[-1.0, 0.0], [3.0, 0.0]]},
         "sph": {"x0": 0.0, "x1": 2.0, "dr": 0.05, "c0": 20.0, "z1": 1.5, "left": "wall",
                 "right": "wall", "fluid": [{"box": [0.0, 0.0, 0.5, 1.0]}]}}
s = Solver(params_from_scene(scene))
s.advance(0.05)
st = s.store
h = hashlib.sha256()
for k in ("x", "z", "u", "w", "rho", "p"):
    h.update(st[k][:st.n].tobytes())
print(json.dumps({"layer": numba.threading_layer(), "threads": numba.get_num_threads(),
                  "steps": s.step_count, "digest": h.hexdigest()}))
"""


def run(env_over: dict, program: str = PROGRAM) -> dict:
    env = {k: v for k, v in os.environ.items()
           if k not in ("NUMBA_THREADING_LAYER", "NUMBA_NUM_THREADS")}
    env.update(env_over)
    r = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True,
                       cwd=ROOT, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


needs_tbb = pytest.mark.skipif(tbb_library() is None,
                               reason="the tbb wheel is not installed (not x86-64)")


@needs_tbb
def test_two_threads_run_on_tbb_one_on_openmp_and_the_users_layer_is_kept():
    two = run({"NUMBA_NUM_THREADS": "2"}, LAYER_PROGRAM)
    omp = run({"NUMBA_NUM_THREADS": "2", "NUMBA_THREADING_LAYER": "omp"}, LAYER_PROGRAM)
    one = run({"NUMBA_NUM_THREADS": "1"}, LAYER_PROGRAM)
    assert (two["layer"], two["threads"]) == ("tbb", 2)
    assert (omp["layer"], omp["threads"]) == ("omp", 2)
    assert (one["layer"], one["threads"]) == ("omp", 1)


@needs_tbb
@pytest.mark.slow
def test_the_same_particles_on_tbb_and_openmp():
    """Slow only because each child loads (in a fresh clone: compiles) every SPH kernel."""
    two_tbb = run({"NUMBA_NUM_THREADS": "2"})
    two_omp = run({"NUMBA_NUM_THREADS": "2", "NUMBA_THREADING_LAYER": "omp"})
    assert (two_tbb["layer"], two_omp["layer"]) == ("tbb", "omp")
    # numba gives each thread the same chunks on either layer, so every reduction (the
    # time step's maxima, the sums) runs in the same order: the same bits
    assert two_tbb["steps"] == two_omp["steps"] > 10
    assert two_tbb["digest"] == two_omp["digest"]
