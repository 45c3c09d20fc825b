"""SPH tests run their numba kernels on one thread (restored afterwards).

The suite shares 2 cores with other processes; fork-join parallel regions then wait for
descheduled threads and a step can take 10x longer with 2 threads than with 1. The kernels
are the same code for any thread count; test_threads_bit_identical checks that 1 and 2
threads give identical results.
"""

import os

import numba
import pytest


@pytest.fixture(autouse=True)
def _one_numba_thread():
    before = numba.get_num_threads()
    numba.set_num_threads(1)
    yield
    numba.set_num_threads(before)


@pytest.fixture(scope="module")
def mpiexec_fixture() -> None:
    """Skips where the venv's mpiexec cannot start 2 ranks (it can wherever the mpich
    wheel installs, which `make test` does)."""
    from components.sph.mpi.launch import cannot_start

    why = cannot_start(2, {**os.environ, "NUMBA_NUM_THREADS": "1"})
    if why is not None:
        pytest.skip(f"mpiexec cannot start 2 ranks here: {why}")


@pytest.fixture
def start_two_ranks(mpiexec_fixture):
    """start(launcher): the MPI SPH service on 2 ranks, as `wavecouple run` starts it."""
    from components.sph.mpi.launch import DEFAULT_TARGET, sph_launch
    from interfaces.particle_model import ParticleModelClient

    def start(launcher):
        kw = sph_launch(2, DEFAULT_TARGET, "ipc", None)
        return launcher.start(ParticleModelClient, name="sph", transport_name="ipc",
                              env={"NUMBA_NUM_THREADS": "1"}, **kw)

    return start
