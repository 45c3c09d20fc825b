"""The ParticleModel service on the ranks of an MPI job (``sph.ranks = N``).

    mpiexec -n N python -m broker.service components.sph.mpi.service:MPISPHService ...

Rank 0 is the service the coupler talks to; it does not know (nor does the wave model)
that SPH is parallel. Ranks 1..N-1 serve nothing: ``serve_as_worker`` (called by
``broker.service`` before it binds) runs their command loop. Every interface call on rank
0 first sends ``(method, args)`` to each worker, then runs the method itself; every rank
executes the same method of :class:`~components.sph.service.SPHService` on its own
:class:`~.solver.MPISolver`, whose collectives keep the ranks in step. Queries are
answered on rank 0 from reductions (counts, sums, extrema), gathers (the particles, in id
order) and owner-rank point sums (``probe.MPIProbe``). A method that raises raises on
every rank alike (the arguments are the same), so the workers carry on with the next
command and rank 0 reports the error.

The workers wait for a command with a non-blocking receive polled every ``POLL_S``
(a blocking MPI receive busy-waits and would take a core while the coupler waits for
the wave model). Rank 0's exit sends the workers ``exit``; any rank dying ends the job
(mpiexec stops the others), which the launcher sees as the service's death.

Checkpoints hold every rank's rows, the slab bounds, each rank's next particle id and the
open boundary's zones (each from the rank holding it); they restore on as many ranks.
Not available on more than one rank (one-line refusals): the scene features
``support.unsupported`` lists.
"""

from __future__ import annotations

import atexit
import functools
import os
import sys
import time
from typing import Any

import numpy as np
from mpi4py import MPI

from interfaces.particle_model import Particles

from ..service import EXTRA_FIELDS, SPHService
from ..store import BUFFER, FLUID, WALL
from .probe import MPIProbe
from .solver import MPISolver

TAG = 22          # message tag of the commands from rank 0
POLL_S = 0.001    # workers poll for the next command this often
EXIT_GRACE_S = 2.0   # a stopped worker waits this long for rank 0's exit before aborting


def _exit_told_within(comm, seconds: float) -> bool:
    """Whether rank 0's "exit" arrives within ``seconds`` (commands before it dropped)."""
    t_end = time.monotonic() + seconds
    try:
        while time.monotonic() < t_end:
            if comm.iprobe(source=0, tag=TAG):
                if comm.recv(source=0, tag=TAG)[0] == "exit":
                    return True
            else:
                time.sleep(POLL_S)
    except KeyboardInterrupt:     # a second signal: stop waiting
        pass
    return False


def collective(fn):
    """An interface method every rank runs: rank 0 first sends the call to the workers
    (unless it is made from inside another such call, which every rank is running)."""

    @functools.wraps(fn)
    def method(self, *args):
        if self._depth == 0:
            self._tell(fn.__name__, args)
        self._depth += 1
        try:
            return fn(self, *args)
        finally:
            self._depth -= 1

    method.on_every_rank = True
    return method


class MPISPHService(SPHService):
    solver_class = MPISolver

    def __init__(self) -> None:
        super().__init__()
        self.comm = MPI.COMM_WORLD
        self.rank = self.comm.Get_rank()
        self.size = self.comm.Get_size()
        self._told_exit = False
        self._depth = 0  # collective calls in progress (nested ones are not sent again)
        if self.rank == 0 and self.size > 1:
            atexit.register(self._tell_exit)

    # -- rank 0 -> workers -------------------------------------------------------------
    def _tell(self, name: str, args: tuple) -> None:
        if self.rank == 0:
            for r in range(1, self.size):
                self.comm.send((name, args), dest=r, tag=TAG)

    def _tell_exit(self) -> None:
        if not self._told_exit:
            self._told_exit = True
            self._tell("exit", ())

    @classmethod
    def serve_as_worker(cls) -> bool:
        """On ranks > 0: follow rank 0's commands until it exits, then True (nothing to
        serve). On rank 0: False (serve)."""
        comm = MPI.COMM_WORLD
        if comm.Get_rank() == 0:
            return False
        try:
            svc = cls()
            while True:
                while not comm.iprobe(source=0, tag=TAG):
                    time.sleep(POLL_S)
                name, args = comm.recv(source=0, tag=TAG)   # any size (probed)
                if name == "exit":
                    return True
                try:
                    getattr(svc, name)(*args)
                except Exception:  # noqa: BLE001 - raised on rank 0 alike, which reports it
                    continue
        except KeyboardInterrupt as e:
            # SIGTERM: the launcher stops the job, and rank 0, stopped alike, tells every
            # rank to exit as it goes; a job that ends so, not by MPI_Abort, lets mpiexec's
            # proxies remove their temporary files
            if _exit_told_within(comm, EXIT_GRACE_S):
                return True
            print(f"SPH rank {comm.Get_rank()}: {type(e).__name__}: {e}; no exit from rank 0 "
                  f"within {EXIT_GRACE_S:g} s: aborting the MPI job", file=sys.stderr,
                  flush=True)
            comm.Abort(1)
            raise
        except BaseException as e:
            # the loop itself failed: a rank that just exited would leave the others
            # waiting in their next collective; end the whole job instead
            print(f"SPH rank {comm.Get_rank()}: {type(e).__name__}: {e}; aborting the MPI "
                  "job", file=sys.stderr, flush=True)
            comm.Abort(1)
            raise

    # -- the interface -----------------------------------------------------------------
    setup = collective(SPHService.setup)
    finalize = collective(SPHService.finalize)
    advance = collective(SPHService.advance)
    start_at = collective(SPHService.start_at)
    impose_boundary = collective(SPHService.impose_boundary)
    interface_state = collective(SPHService.interface_state)
    walls = collective(SPHService.walls)

    @collective
    def sample_eta(self, x):
        return MPIProbe(self._s()).eta(np.asarray(x, dtype=np.float64))

    @collective
    def sample_pressure(self, x, z):
        x = np.asarray(x, dtype=np.float64)
        z = np.asarray(z, dtype=np.float64)
        if x.shape != z.shape:
            raise ValueError(f"sample_pressure: x and z differ in shape {x.shape} vs "
                             f"{z.shape}")
        return MPIProbe(self._s()).pressure(x, z)

    @collective
    def velocity_at(self, x, z):
        """(u, w) by SPH interpolation at points, each from the rank owning its x."""
        pr = MPIProbe(self._s())
        return pr.values(x, z, "u"), pr.values(x, z, "w")

    @collective
    def particles(self):
        return self._gathered(walls=False)

    @collective
    def wall_particles(self):
        return self._gathered(walls=True)

    @collective
    def diagnostics(self) -> dict[str, Any]:
        d = SPHService.diagnostics(self)       # mass and counts are global already
        s = self._s()
        st = s.store
        n = st.n_owned
        d["energy"] = {k: self._sum(v) for k, v in d["energy"].items()}
        for key, kind in (("n_fluid", FLUID), ("n_buffer", BUFFER), ("n_wall", WALL)):
            d[key] = int(self._sum(int(np.count_nonzero(st.kind[:n] == kind))))
        g = dict(d["guard"])
        g["rho_min_ratio"] = self._sum(g["rho_min_ratio"], MPI.MIN)
        g["rho_max_ratio"] = self._sum(g["rho_max_ratio"], MPI.MAX)
        g["escaped"] = int(self._sum(g["escaped"]))
        d["guard"] = g
        d["created"] = int(self._sum(s.created))
        d["deleted"] = int(self._sum(s.deleted))
        d["lone_droplets"] = int(self._sum(d["lone_droplets"]))
        if s.boundary is not None:
            d["open_boundary"] = self._merged_boundary(s.boundary.diagnostics())
        d["mpi"] = {**s.exchange_stats(), "pids": self.comm.allgather(os.getpid())}
        return d

    def _merged_boundary(self, local: dict) -> dict:
        """Collective: each zone's entry from the rank holding it (the scene's zone order),
        the timing of the slowest rank."""
        parts = self.comm.allgather(local)
        names = self._s().boundary.zone_names
        out = {k: next(p[k] for p in parts if k in p) for k in names}
        out["timing"] = {k: max(p["timing"][k] for p in parts) for k in local["timing"]}
        return out

    @collective
    def checkpoint(self) -> dict[str, Any]:
        """The serial checkpoint with every rank's rows, rank after rank in their row order,
        and ``mpi``: the rank count, the rows per rank and the slab bounds (a restore on as
        many ranks continues bit-identically). Inside ``restore``: this rank's part only."""
        local = SPHService.checkpoint(self)
        if self.size == 1 or self._depth > 1:
            return local
        s = self._s()
        created, deleted = int(self._sum(s.created)), int(self._sum(s.deleted))
        zones = self.comm.gather(None if s.boundary is None else local["open_boundary"]
                                 ["zones"], root=0)
        parts = self.comm.gather(local["store"], root=0)
        if self.rank != 0:
            return None
        store = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]
                 if isinstance(parts[0][k], np.ndarray)}
        store["n"] = int(sum(p["n"] for p in parts))
        store["next_id"] = int(max(p["next_id"] for p in parts))
        counts = [int(p["n"]) for p in parts]
        bounds = s.decomp.bounds[1:-1].tolist()
        out = {**local, "store": store, "created": created, "deleted": deleted,
               "mpi": {"ranks": self.size, "counts": counts, "bounds": bounds,
                       "next_ids": [int(p["next_id"]) for p in parts]}}
        if s.boundary is not None:   # every rank's zones, in the scene's order
            by_name = {z["name"]: z for zs in zones for z in zs}
            out["open_boundary"] = {**local["open_boundary"],
                                    "zones": [by_name[k] for k in s.boundary.zone_names]}
        return out

    @collective
    def restore(self, state: dict[str, Any]) -> None:
        """A checkpoint of as many ranks: each takes its rows and the slab bounds. Every
        rank checks its part as the serial restore does; a part refused on any rank leaves
        every rank as it was."""
        if self.size == 1:
            return SPHService.restore(self, state)
        s = self._s()
        mpi = state.get("mpi") if isinstance(state, dict) else None
        st = state.get("store") if isinstance(state, dict) else None
        ok = (isinstance(mpi, dict) and set(mpi) == {"ranks", "counts", "bounds", "next_ids"}
              and isinstance(st, dict) and isinstance(mpi["counts"], list)
              and isinstance(mpi["bounds"], list) and isinstance(mpi["next_ids"], list))
        if not ok or mpi["ranks"] != self.size:
            made = f"{mpi['ranks']} ranks" if ok else "one process"
            raise ValueError(f"restore: the checkpoint was made on {made}, this service runs "
                             f"on {self.size} (sph.ranks); restore it on as many")
        counts, next_ids = mpi["counts"], mpi["next_ids"]
        if len(counts) != self.size or len(mpi["bounds"]) != self.size - 1 or any(
                type(c) is not int or c < 0 for c in counts) or sum(counts) != st.get("n"):
            raise ValueError(f"restore: mpi.counts {counts!r} / mpi.bounds do not split "
                             f"store.n = {st.get('n')!r} over {self.size} ranks")
        if len(next_ids) != self.size or any(type(k) is not int or k < 0 for k in next_ids):
            raise ValueError(f"restore: mpi.next_ids {next_ids!r}: expected {self.size} "
                             "non-negative integers")
        self._check_next_ids(next_ids, st.get("ids"))
        s.pending_bounds = np.array([-np.inf, *map(float, mpi["bounds"]), np.inf])
        try:
            SPHService.restore(self, self._part(state, s))
        except Exception as e:
            if s.pending_bounds is not None:   # refused here: the others wait for a verdict
                s.pending_bounds = None
                self.comm.allgather(str(e))
            raise
        # the counters' totals live on rank 0; each rank continues its own id sequence
        if self.rank != 0:
            s.created = s.deleted = 0
        s.store.next_id = next_ids[self.rank]

    def _check_next_ids(self, next_ids: list[int], ids) -> None:
        """Rank r makes ids next_ids[r] + k R: the ranks' sequences must lie in distinct
        classes mod R, each above every id of its class already held (no id made twice)."""
        R = self.size
        if len({k % R for k in next_ids}) != R:
            raise ValueError(f"restore: mpi.next_ids {next_ids!r}: not one per class mod {R}")
        if isinstance(ids, np.ndarray) and ids.size:
            for k in next_ids:
                same = ids[ids % R == k % R]
                if same.size and k <= int(same.max()):
                    raise ValueError(f"restore: mpi.next_ids {next_ids!r}: {k} is not above "
                                     f"the held id {int(same.max())} of its class mod {R}")

    def _part(self, state: dict[str, Any], s: MPISolver) -> dict[str, Any]:
        """This rank's share of a checkpoint (its rows, its open-boundary zones), in the
        serial checkpoint's form."""
        mpi, st = state["mpi"], state["store"]
        off = sum(mpi["counts"][:self.rank])
        cnt = mpi["counts"][self.rank]
        part = {k: (v[off:off + cnt] if isinstance(v, np.ndarray) else v) for k, v in st.items()}
        part["n"] = cnt
        local = {k: v for k, v in state.items() if k != "mpi"}
        local["store"] = part
        ob = state.get("open_boundary")
        if s.boundary is not None and isinstance(ob, dict) and isinstance(ob.get("zones"), list):
            names = [z.name for z in s.boundary.zones]
            local["open_boundary"] = {**ob, "zones": [z for z in ob["zones"] if
                                                      isinstance(z, dict) and
                                                      z.get("name") in names]}
        return local

    # -- parallel answers --------------------------------------------------------------
    def _n_active(self) -> int:
        st = self._s().store
        n = st.n_owned
        local = int(np.count_nonzero(st.kind[:n] != WALL))
        return int(self.comm.allreduce(local, MPI.SUM))

    def _sum(self, v: float, op=MPI.SUM) -> float:
        return float(self.comm.allreduce(v, op))

    def _gathered(self, walls: bool) -> Particles | None:
        s = self._s()
        st = s.store
        extra_names = tuple(k for k in EXTRA_FIELDS if k in st.f)
        g = s.gather_owned(("x", "z", "u", "w", "p", "rho", "m", *extra_names), walls)
        if g is None:
            return None
        return Particles(t=s.t, x=g["x"], z=g["z"], u=g["u"], w=g["w"], pressure=g["p"],
                         density=g["rho"], kind=g["kind"].astype(np.int32), id=g["ids"],
                         mass=g["m"], extra={k: g[k] for k in extra_names})
