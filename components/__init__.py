"""Solver components. A component never imports another component."""

from pathlib import Path as _Path

from .numba_cache import drop_stale as _drop_stale

# numba's cache does not see a change in a file a kernel depends on: numba_cache.py
_drop_stale(_Path(__file__).resolve().parent)
