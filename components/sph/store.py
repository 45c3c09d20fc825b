"""Particle store: structure of arrays with a capacity and an active count.

All per-particle arrays have the same length ``capacity``; particles ``[0, n)`` are active.
Creating particles writes into the free tail ``[n, n + k)`` (the capacity doubles, with one
copy of every array, only when the tail is full); deleting particles compacts the active
range in place, keeping the survivors' order (:func:`compact_kernel`, O(n), one pass per
field). Nothing is reallocated in a normal step. ``version`` increments whenever the arrays
are reallocated, so bound kernel arguments know when to re-bind.

Designed for the open boundary: buffer particles are kind 2; the boundary
``add``\\s rows and ``remove``\\s by mask each step. For a future MPI halo, ghost rows
would be appended after ``n`` the same way and dropped by resetting ``n``.

``ids`` are unique, never reused (``next_id``), and survive compaction and sorting, so a
particle can be followed through an output series.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np
from numba import njit

FLUID, WALL, BUFFER = 0, 1, 2
KINDS = {"fluid": FLUID, "wall": WALL, "buffer": BUFFER}

CORE_FIELDS: tuple[tuple[str, float], ...] = (
    ("x", 0.0), ("z", 0.0), ("u", 0.0), ("w", 0.0), ("rho", 1000.0), ("p", 0.0),
    ("m", 0.0), ("au", 0.0), ("aw", 0.0), ("drho", 0.0), ("ut", 0.0), ("wt", 0.0),
)


@njit(cache=True)
def compact_kernel(keep: np.ndarray, n: int, a: np.ndarray) -> int:
    """Move rows with ``keep[i]`` to the front of ``a[:n]`` in order; return the count."""
    j = 0
    for i in range(n):
        if keep[i]:
            if j != i:
                a[j] = a[i]
            j += 1
    return j


@njit(cache=True)
def permute_kernel(order: np.ndarray, n: int, a: np.ndarray, scratch: np.ndarray) -> None:
    """``a[:n] = a[order]`` through ``scratch`` (no allocation)."""
    for i in range(n):
        scratch[i] = a[order[i]]
    for i in range(n):
        a[i] = scratch[i]


class ParticleStore:
    """Structure of arrays (float64 fields + int32 ``kind`` + int64 ``ids``)."""

    def __init__(self, capacity: int = 1024, extra: Iterable[tuple[str, float]] = ()) -> None:
        self.capacity = max(int(capacity), 16)
        self.n = 0
        self.n_halo = 0  # ghost rows at the end of [0, n) (periodic/MPI halo); not owned
        self.version = 0
        self.next_id = 0
        self.id_stride = 1  # an MPI rank r of R makes ids r, r + R, ... (unique over ranks)
        self.defaults: dict[str, float] = {}
        self.f: dict[str, np.ndarray] = {}
        self.kind = np.zeros(self.capacity, dtype=np.int32)
        self.ids = np.zeros(self.capacity, dtype=np.int64)
        self._scratch_f = np.zeros(self.capacity)
        self._scratch_i = np.zeros(self.capacity, dtype=np.int64)
        self._keep = np.zeros(self.capacity, dtype=np.bool_)
        for name, value in (*CORE_FIELDS, *extra):
            self.add_field(name, value)

    # ---- fields -----------------------------------------------------------------------
    def add_field(self, name: str, default: float = 0.0) -> np.ndarray:
        """Register a float64 field (idempotent); inactive and new rows hold ``default``."""
        if name in ("kind", "ids"):
            raise ValueError(f"field name {name!r} is reserved")
        if name not in self.f:
            self.f[name] = np.full(self.capacity, float(default))
            self.defaults[name] = float(default)
        return self.f[name]

    def __getitem__(self, name: str) -> np.ndarray:
        if name == "kind":
            return self.kind
        if name == "ids":
            return self.ids
        return self.f[name]

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array by name (full capacity), for binding kernel arguments."""
        out: dict[str, np.ndarray] = dict(self.f)
        out["kind"] = self.kind
        out["ids"] = self.ids
        return out

    def active(self, name: str) -> np.ndarray:
        """A view of the active rows of one field."""
        return self[name][: self.n]

    # ---- capacity ---------------------------------------------------------------------
    def reserve(self, capacity: int) -> None:
        """Grow every array to at least ``capacity`` rows (doubling); one copy each."""
        if capacity <= self.capacity:
            return
        new = max(capacity, 2 * self.capacity)
        for name, a in self.f.items():
            b = np.full(new, self.defaults[name])
            b[: self.n] = a[: self.n]
            self.f[name] = b
        for attr in ("kind", "ids"):
            a = getattr(self, attr)
            b = np.zeros(new, dtype=a.dtype)
            b[: self.n] = a[: self.n]
            setattr(self, attr, b)
        self._scratch_f = np.zeros(new)
        self._scratch_i = np.zeros(new, dtype=np.int64)
        self._keep = np.zeros(new, dtype=np.bool_)
        self.capacity = new
        self.version += 1

    # ---- create / delete --------------------------------------------------------------
    def add(self, kind: int | np.ndarray, **values: np.ndarray | float) -> slice:
        """Append particles; ``values`` give fields (arrays or scalars); returns their rows.

        The number of new particles is the length of the first array argument (``x``).
        Fields not given get their default value.
        """
        if "x" not in values:
            raise ValueError("ParticleStore.add needs x")
        k = int(np.size(values["x"]))
        unknown = set(values) - set(self.f)
        if unknown:
            raise KeyError(f"unknown particle fields {sorted(unknown)}")
        self.reserve(self.n + k)
        sl = slice(self.n, self.n + k)
        for name, a in self.f.items():
            a[sl] = values.get(name, self.defaults[name])
        self.kind[sl] = kind
        self.ids[sl] = self.next_id + self.id_stride * np.arange(k)
        self.next_id += self.id_stride * k
        self.n += k
        return sl

    def remove(self, mask: np.ndarray) -> int:
        """Delete the active particles where ``mask`` is True (order kept); return count."""
        n = self.n
        keep = self._keep
        np.logical_not(mask[:n], out=keep[:n])
        m = 0
        for a in self.f.values():
            m = compact_kernel(keep, n, a)
        compact_kernel(keep, n, self.kind)
        m = compact_kernel(keep, n, self.ids)
        for name, a in self.f.items():
            a[m:n] = self.defaults[name]
        self.kind[m:n] = 0
        self.n = m
        return n - m

    def permute(self, order: np.ndarray) -> None:
        """Reorder the active rows: row ``i`` becomes old row ``order[i]`` (locality sort)."""
        n = self.n
        for a in self.f.values():
            permute_kernel(order, n, a, self._scratch_f)
        permute_kernel(order, n, self.ids, self._scratch_i)
        _permute_kind(order, n, self.kind, self._scratch_i)

    # ---- state ------------------------------------------------------------------------
    def state(self) -> dict[str, np.ndarray | int]:
        """Copies of the active rows of every array, plus counters (for checkpoints)."""
        n = self.n_owned
        out: dict[str, np.ndarray | int] = {k: v[:n].copy() for k, v in self.f.items()}
        out["kind"] = self.kind[:n].copy()
        out["ids"] = self.ids[:n].copy()
        out["n"] = n
        out["next_id"] = self.next_id
        return out

    def load(self, state: Mapping[str, np.ndarray | int]) -> None:
        """Restore from :meth:`state` (fields absent in ``state`` get their default)."""
        n = int(state["n"])
        self.reserve(n)
        for name, a in self.f.items():
            a[:] = self.defaults[name]
            if name in state:
                a[:n] = np.asarray(state[name], dtype=np.float64)
        self.kind[:] = 0
        self.kind[:n] = np.asarray(state["kind"], dtype=np.int32)
        self.ids[:n] = np.asarray(state["ids"], dtype=np.int64)
        self.n = n
        self.n_halo = 0
        self.next_id = int(state["next_id"])

    @property
    def n_owned(self) -> int:
        return self.n - self.n_halo

    def count(self, kind: int) -> int:
        return int(np.count_nonzero(self.kind[: self.n] == kind))


@njit(cache=True)
def _permute_kind(order: np.ndarray, n: int, kind: np.ndarray, scratch: np.ndarray) -> None:
    for i in range(n):
        scratch[i] = kind[order[i]]
    for i in range(n):
        kind[i] = scratch[i]
