"""The WaveModel service (interfaces/wave_model.ci): adapts a simulation to the interface.

One class serves all four implementations; ``[boussinesq] model`` in the scene
picks nwogu | fnl | nlsw | linear at setup. Over the broker:
``wavecouple serve components.boussinesq:BoussinesqService --bind ADDR``; in-process
(the library transport) the object is called directly.
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

import numpy as np

from interfaces.wave_model import (
    BoundaryState,
    Fields,
    GridInfo,
    Profile,
    StepReport,
    WaveModelService,
)

from .budget import setup_problems
from .config import read_settings
from .errors import CorrectorNotConverged, SceneError, UnstableRun
from .options import BoussinesqOptions
from .simulation import build

if TYPE_CHECKING:
    from components.restore_check import Check

_JIT = {"seconds": None}


def compile_kernels() -> float:
    """Compile (or load from numba's cache) every kernel once per process; returns seconds."""
    if _JIT["seconds"] is None:
        t0 = time.perf_counter()
        for model in ("nwogu", "fnl", "nlsw"):
            scene = _TINY | {"boussinesq": _TINY["boussinesq"] | {"model": model}}
            sim = build(read_settings(scene))
            sim.advance(3 * sim.settings.dt)
            sim.profile(np.array([0.5]), np.array([-0.2]))
        _JIT["seconds"] = time.perf_counter() - t0
    return _JIT["seconds"]


_TINY = {
    "scene": {"g": 9.81},
    "bathymetry": {"points": [[0.0, -0.5], [4.0, -0.4]]},
    "waves": {"kind": "regular", "height": 0.01, "period": 1.5, "x": 1.5},
    "boussinesq": {"x0": 0.0, "x1": 4.0, "nx": 41, "dt": 0.01, "left": "sponge",
                   "right": "coupled", "sponge": {"left": 1.0}},
    "gauges": [{"name": "g", "x": 2.0}],
}


def _pack(obj):
    """Checkpoint data as plain msgpack-able values (arrays -> bytes, bit-exact)."""
    if isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        return {"$array": a.tobytes(), "dtype": a.dtype.str, "shape": list(a.shape)}
    if isinstance(obj, dict):
        return {k: _pack(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_pack(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def _unpack(obj):
    if isinstance(obj, dict):
        if "$array" in obj:
            return np.frombuffer(obj["$array"], dtype=obj["dtype"]).reshape(obj["shape"]).copy()
        return {k: _unpack(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_unpack(v) for v in obj]
    return obj


def _field(state, name):
    return state[name] if isinstance(state, dict) else getattr(state, name)


class BoussinesqService(WaveModelService):
    """WaveModel: created -> setup -> (advance | impose_boundary | sample_* | ...)* -> finalize."""

    options_model: type[BoussinesqOptions] = BoussinesqOptions  # validates [boussinesq]

    def __init__(self):
        self._sim = None
        self._phase = "created"
        self._setup_s = 0.0
        self._advance_s = 0.0
        self._guard = "ok"

    def _require(self, method: str):
        if self._phase != "ready":
            raise RuntimeError(f"{method} called before setup (state: {self._phase})"
                               if self._phase == "created" else
                               f"{method} called after finalize (state: {self._phase})")
        return self._sim

    # -- interface methods --------------------------------------------------------
    def setup(self, scene: dict) -> GridInfo:
        if self._phase == "finalized":
            raise RuntimeError("setup called after finalize (state: finalized)")
        too_large = setup_problems(scene, self.options_model)   # before the grid exists
        if too_large:
            raise SceneError(too_large)
        jit = compile_kernels()
        t0 = time.perf_counter()
        settings = read_settings(scene, self.options_model)
        self._sim = build(settings)
        self._setup_s = time.perf_counter() - t0
        self._jit_s = jit
        self._phase = "ready"
        g = settings.grid
        return GridInfo(model=settings.model, x=g.x.copy(), depth=g.h.copy(), dt=settings.dt,
                        z_alpha=g.z_alpha.copy(), left=g.left.kind, right=g.right.kind)

    # advance refuses a t_end more than this many steps of dt ahead of the model time: one
    # call stays bounded (the coupler asks for one exchange window, a few steps; a whole
    # uncoupled case is a few thousand, e.g. Beji-Battjes 52 s at T/160 is 4 120).
    MAX_ADVANCE_STEPS = 100_000

    def advance(self, t_end: float) -> StepReport:
        import math

        sim = self._require("advance")
        t_end = float(t_end)
        dt = sim.settings.dt
        if not math.isfinite(t_end):
            raise ValueError(f"advance: t_end = {t_end!r} is not a finite time")
        if (t_end - sim.t) / dt > self.MAX_ADVANCE_STEPS:
            raise ValueError(f"advance: t_end = {t_end!r} is {(t_end - sim.t) / dt:.3g} steps "
                             f"of dt = {dt!r} ahead of the model time {sim.t!r}; one call "
                             f"advances at most MAX_ADVANCE_STEPS = {self.MAX_ADVANCE_STEPS} "
                             "steps (call it again for longer)")
        try:
            rep = sim.advance(t_end)
        except (UnstableRun, CorrectorNotConverged) as e:
            self._guard = f"stopped: {e}"      # diagnostics() still answers, with the reason
            raise
        self._advance_s += rep["wall_s"]
        return StepReport(**rep)

    def impose_boundary(self, state: BoundaryState) -> None:
        sim = self._require("impose_boundary")
        sim.impose(str(_field(state, "side")), _field(state, "t"), _field(state, "eta"),
                   _field(state, "u_alpha"), str(_field(state, "kind")))

    def sample_profile(self, x: np.ndarray, z: np.ndarray) -> Profile:
        sim = self._require("sample_profile")
        x, z = np.asarray(x, dtype=float), np.asarray(z, dtype=float)
        if x.shape != z.shape:
            raise ValueError(f"x and z must have one shape, got {x.shape} and {z.shape}")
        eta, h, u, w = sim.profile(x, z)
        return Profile(eta=eta, depth=h, u=u, w=w)

    def sample_eta(self, x: np.ndarray) -> np.ndarray:
        return self._require("sample_eta").sample_eta(np.asarray(x, dtype=float))

    def fields(self) -> Fields:
        sim = self._require("fields")
        return Fields(t=sim.t, x=sim.settings.grid.x.copy(), eta=sim.eta.copy(), u=sim.u.copy())

    def diagnostics(self) -> dict:
        sim = self._require("diagnostics")
        d = sim.diagnostics()
        d.update(model=sim.settings.model, t=sim.t, warnings=list(sim.settings.warnings),
                 jit_compile_s=self._jit_s, setup_s=self._setup_s, advance_s=self._advance_s,
                 guard=self._guard)
        return d

    def checkpoint(self) -> dict:
        sim = self._require("checkpoint")
        s = sim.settings
        return _pack({"model": s.model, "nx": s.grid.n, "dt": s.dt, "state": sim.checkpoint()})

    def restore(self, state: dict) -> None:
        """Every part of ``state`` is checked against the current model (keys, array shapes
        and dtypes on this grid, finite model fields, the ends' histories) before anything
        is changed: a refused checkpoint leaves the model as it was."""
        from components.restore_check import Check, all_finite

        sim = self._require("restore")
        s = sim.settings
        try:
            st = _unpack(state)
            theirs = (st["model"], st["nx"], st["dt"])
            inner = st["state"]
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            raise ValueError(f"restore: not a wave-model checkpoint ({type(e).__name__}: {e}); "
                             "nothing was changed") from None
        mine = (s.model, s.grid.n, s.dt)
        if mine != theirs:
            raise ValueError(f"checkpoint of (model, nx, dt) = {theirs} cannot restore into "
                             f"{mine}: set up the same scene first")
        n_gauges = len(s.gauges)
        coupled = {"left": s.grid.left.kind == "coupled", "right": s.grid.right.kind == "coupled"}

        def special(path, ref, got):
            if path == "state.ends":
                _check_ends(check, got, path, coupled)
                return True
            if path.startswith("state.monitor.breaking.") and (ref is None or got is None):
                # where and when of the breaking indicator: none until a step sees a wave,
                # so a checkpoint of still water restores into a model that has seen one
                if not (got is None or isinstance(got, bool | int | float | str)):
                    check.add(f"{path} = {got!r}: expected a number, a text or none")
                return True
            return False

        def array(path, ref, got):
            name = path.rsplit(".", 1)[-1]
            if name in ("gauge_t", "iterations"):       # as long as the run so far
                return None if got.ndim == 1 else f"{path}: expected a 1-D array"
            if name == "gauge_eta":
                return None if not got.size or (got.ndim == 2 and got.shape[1] == n_gauges) \
                    else f"{path}: shape {got.shape}, expected (records, {n_gauges} gauges)"
            if got.shape != ref.shape:
                return f"{path}: shape {got.shape}, this grid needs {ref.shape}"
            if ".integrator." in path and not all_finite(got):
                return f"{path}: not finite"
            return None

        check = Check(special=special, array=array)
        check.like(sim.checkpoint(), inner, "state")
        if not check.problems:
            mon = inner["monitor"]
            k = len(mon["gauge_t"])
            if n_gauges and mon["gauge_eta"].size and mon["gauge_eta"].shape[0] != k:
                check.add(f"state.monitor.gauge_eta: {mon['gauge_eta'].shape[0]} records, "
                          f"gauge_t has {k}")
        check.raise_if_any()
        sim.restore(inner)

    def finalize(self) -> None:
        self._sim = None
        self._phase = "finalized"


NwoguService = BoussinesqService   # the name of the serve examples (broker/service.py)


def _check_ends(check: Check, got: object, path: str, coupled: dict[str, bool]) -> None:
    """Into ``check``: what is wrong with a checkpoint's imposed end data ``got`` (per end,
    None or a state / characteristic history of 1-D float arrays with increasing times, only
    at a coupled end)."""
    from components.restore_check import all_finite

    if not isinstance(got, dict) or set(got) != {"left", "right"}:
        check.add(f"{path}: expected a map of left, right")
        return
    for side, d in got.items():
        if d is None:
            continue
        keys = {"state": {"kind", "t", "eta", "u"}, "characteristic": {"kind", "t", "e"}}
        want = keys.get(d.get("kind")) if isinstance(d, dict) else None
        if want is None or set(d) != want:
            check.add(f"{path}.{side}: expected kind state (t, eta, u) or "
                      "characteristic (t, e)")
            continue
        if not coupled[side]:
            check.add(f"{path}.{side}: imposed data, but that end is not coupled")
        arrs = [d[k] for k in sorted(want - {"kind"})]
        if not all(isinstance(a, np.ndarray) and a.ndim == 1 and a.dtype.kind == "f"
                   for a in arrs) or len({a.size for a in arrs}) != 1 or \
                arrs[0].size < 1:
            check.add(f"{path}.{side}: expected 1-D float arrays of one length")
        elif not all_finite(*arrs) or np.any(np.diff(d["t"]) <= 0):
            check.add(f"{path}.{side}: not finite, or times not increasing")
