"""Suite-wide settings.

`make test` runs the suite on two pytest-xdist workers (one per core of a 2-core box). Each
worker, and every service it spawns, then runs numba on one thread unless NUMBA_NUM_THREADS
is given: two workers already keep both cores busy (on the idle box the warm suite took
419-457 s this way and 432-469 s with two threads per worker). Set NUMBA_NUM_THREADS=2 to
run every kernel on two threads (the suite's other thread count).
Numba reads the variable at its first import, which comes after this file.

Scheduling (`make test` passes ``--dist loadgroup``): the modules of :data:`FIRST` run
before the rest, longest first, and each on one worker (an xdist group per module), so
that their module-scoped fixtures are built once and no long module starts last while the
other worker idles. The rest are dealt one test at a time.
"""

from __future__ import annotations

import os

import pytest

# the longest modules, longest first (warm suite, `pytest -n 2 -v --durations=0`): their
# module fixtures are minutes of simulated flow or a study, built twice when split
FIRST = ("tests/wavecouple/test_study.py", "tests/components/sph/test_open_boundary_ledger.py",
         "tests/components/sph/test_open_boundary_waves.py",
         "tests/wavecouple/test_study_dask.py", "tests/components/sph/test_open_boundary.py",
         "tests/components/sph/test_kepsilon_channel.py",
         "tests/components/sph/test_kepsilon_solver.py", "tests/components/sph/test_refine.py")

if os.environ.get("PYTEST_XDIST_WORKER") and "NUMBA_NUM_THREADS" not in os.environ:
    os.environ["NUMBA_NUM_THREADS"] = "1"


def pytest_collection_modifyitems(config, items) -> None:
    rank = {m: k for k, m in enumerate(FIRST)}

    def module_of(item) -> str:
        return item.nodeid.split("::", 1)[0]

    for item in items:
        if module_of(item) in rank:
            item.add_marker(pytest.mark.xdist_group(module_of(item)))
    items.sort(key=lambda item: rank.get(module_of(item), len(FIRST)))   # stable
