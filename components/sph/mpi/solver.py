"""The SPH solver on the ranks of an MPI communicator (slab decomposition along x).

Every rank builds the same initial particles, keeps those of its slab
(:class:`~.decomposition.SlabDecomposition`) and steps them with the serial solver's
kernels; per step, after the drift:

1. migration: rows whose x left the slab move to their owner (``halo.Migration``);
   every ``decomposition.CHECK_EVERY`` steps the load is checked and, above
   ``IMBALANCE_RATIO``, the slabs are re-balanced (then rows migrate again);
2. the locality sort of the owned rows (every ``sph.sort_every`` steps, local);
3. the ghost halo (``halo.MPIHalo``): rebuilt, then synced after the scheme's stages;
4. the next dt: each rank's limit and stability-guard verdict are reduced in one
   ``Allreduce`` (min dt; any failure stops every rank with the failing rank's message).

Global sums (fluid mass) are reductions too. The open boundary runs on the rank owning
each buffer (the slab bounds keep the inlet on the first rank and the outlet on the last,
``decomposition.SlabDecomposition.limits``); the damping zone acts on every rank's rows.
Not available on more than one rank (refused by :func:`check_supported`): periodic ends,
USAW walls, viscosity models other than artificial.
"""

from __future__ import annotations

import math

import numpy as np
from mpi4py import MPI

from ..guard import SPHInstabilityError
from ..open_boundary.config import rank_limits
from ..params import SPHParams
from ..solver import Solver
from ..store import WALL
from .decomposition import CHECK_EVERY, SlabDecomposition
from .halo import Migration, MPIHalo, SharesComm
from .support import unsupported


def check_supported(p: SPHParams, ranks: int) -> None:
    bad = unsupported(p) if ranks > 1 else []
    if bad:
        raise ValueError(f"sph.ranks = {ranks}: not available on more than one rank: "
                         + "; ".join(bad))


class MPISolver(SharesComm, Solver):
    def __init__(self, p: SPHParams, comm: MPI.Comm | None = None) -> None:
        self.comm = MPI.COMM_WORLD if comm is None else comm
        self.rank = self.comm.Get_rank()
        self.size = self.comm.Get_size()
        check_supported(p, self.size)
        self.decomp = SlabDecomposition(self.comm)
        self.migration = Migration(self.comm, self.decomp)
        self.n_global0 = 0
        self.pending_bounds: np.ndarray | None = None  # slab bounds for the next restore
        super().__init__(p)
        self.dt = self._reduce_dt(self.dt, None)

    # -- hooks -------------------------------------------------------------------------
    def _distribute(self) -> None:
        if self.p.ranks != self.size:
            raise ValueError(f"sph.ranks = {self.p.ranks}, but this MPI job has {self.size} "
                             f"ranks (mpiexec -n {self.p.ranks})")
        s = self.store
        n = s.n
        self.n_global0 = n
        x = s["x"][:n]
        if self.size > 1:
            self.decomp.limits = rank_limits(self.p)
        self.decomp.set_from_all(x)
        s.remove(~self.decomp.owns(x))
        # every rank holds ids 0..n-1 of the same initial set; new ones are unique over ranks
        s.next_id, s.id_stride = n + self.rank, self.size

    def owns_x(self, x: float) -> bool:
        return self.decomp.lo <= x < self.decomp.hi

    def _make_halo(self) -> MPIHalo:
        return MPIHalo(self.comm, self.search.cs)

    def _neighbours(self) -> None:
        s = self.store
        if self.scheme.on_permute:
            raise ValueError("MPI SPH: a model keeps per-row arrays (Scheme.on_permute), "
                             "which migration between ranks does not carry")
        if not self.halo.configured:
            self.halo.configure(self.scheme)
        s.n = s.n_owned
        s.n_halo = 0
        self.migration.migrate(s)
        if self.step_count % CHECK_EVERY == 0 and self.step_count > 0:
            if self.decomp.check_balance(s.n, s["x"][:s.n]):
                self.migration.migrate(s)
        if self.step_count % self.p.sort_every == 0:
            n_owned = s.n
            self.search.sort(n_owned, s["x"], s["z"])
            s.permute(self.search.order)
        self.halo.rebuild(s)
        self.search.build(s.n, s["x"], s["z"])

    def _next_dt(self) -> None:
        dt = self.integ.next_dt()
        err = None
        try:
            self.guard.check(self.store, self.t, self.step_count, dt)
        except SPHInstabilityError as e:
            err = e
        self.dt = self._reduce_dt(dt, err)

    def _reduce_dt(self, dt: float, err: SPHInstabilityError | None) -> float:
        """Collective: the smallest dt over the ranks; any rank's guard failure (or a
        non-finite dt) is raised on every rank with the first failing rank's message."""
        local = np.array([dt if math.isfinite(dt) else -1.0, -1.0 if err else 0.0])
        out = np.empty(2)
        self.comm.Allreduce(local, out, op=MPI.MIN)
        if out[1] < 0:
            msgs = self.comm.allgather(None if err is None else (str(err), err.cause))
            r, (msg, cause) = next((r, m) for r, m in enumerate(msgs) if m is not None)
            exc = SPHInstabilityError(f"rank {r}: {msg}", cause)
            self.guard.state.update(ok=False, cause=cause, message=str(exc))
            raise exc
        return float(out[0]) if out[0] >= 0 else math.nan

    def restore(self, state: dict) -> None:
        """Collective: load this rank's part of a checkpoint with the slab bounds set in
        ``pending_bounds`` (the service's restore); refused on every rank, unchanged, when
        any rank refused its part before getting here (its message, in the allgather the
        refusing rank joins from ``MPISPHService.restore``)."""
        bounds, self.pending_bounds = self.pending_bounds, None
        if self.size > 1:
            refusals = self.comm.allgather(None if bounds is not None else
                                           "restore: no slab bounds given")
            r, msg = next(((r, m) for r, m in enumerate(refusals) if m is not None),
                          (None, None))
            if msg is not None:
                raise ValueError(f"rank {r}: {msg}")
            self.decomp.bounds = bounds
        super().restore(state)

    # -- global quantities -------------------------------------------------------------
    def fluid_mass(self) -> float:
        return float(self.comm.allreduce(super().fluid_mass(), MPI.SUM))

    def n_global(self) -> int:
        return int(self.comm.allreduce(self.store.n_owned, MPI.SUM))

    def gather_owned(self, fields: tuple[str, ...], walls: bool) -> dict[str, np.ndarray]:
        """Collective: ``fields`` (and kind, ids) of every rank's owned rows, fluid or wall,
        on rank 0 in id order (None elsewhere)."""
        s = self.store
        n = s.n_owned
        sel = (s.kind[:n] == WALL) if walls else (s.kind[:n] != WALL)
        local = {f: s[f][:n][sel] for f in (*fields, "kind", "ids")}
        parts = self.comm.gather(local, root=0)
        if self.rank != 0:
            return None
        out = {f: np.concatenate([p[f] for p in parts]) for f in local}
        order = np.argsort(out["ids"], kind="stable")
        return {f: a[order] for f, a in out.items()}

    def exchange_stats(self) -> dict:
        """Collective: bytes and seconds of the halo and migration exchanges, summed over
        ranks, with the step count and the re-balance count."""
        h, m = self.halo.stats, self.migration.stats
        local = np.array([h.bytes, h.seconds, m.bytes, m.seconds, self.migration.moved],
                         dtype=np.float64)
        tot = np.empty_like(local)
        self.comm.Allreduce(local, tot, op=MPI.SUM)
        return {"halo_bytes": int(tot[0]), "halo_s": float(tot[1]),
                "migration_bytes": int(tot[2]), "migration_s": float(tot[3]),
                "migrated": int(tot[4]), "rebalances": self.decomp.rebalances,
                "imbalance": self.decomp.imbalance, "ranks": self.size,
                "exchange_s_by_rank": self.comm.allgather(h.seconds + m.seconds),
                "owned_by_rank": self.comm.allgather(
                    [int(np.count_nonzero(self.store.kind[:self.store.n_owned] == k))
                     for k in (0, 1)]),
                "bounds": self.decomp.bounds[1:-1].tolist()}
