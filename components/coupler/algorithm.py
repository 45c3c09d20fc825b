"""Algorithm 2 of the seed and its strong-coupling extensions, over the generated clients.

Windows: window n spans [t_{n-1}, t_n], t_n = n dt_Bsq. Both models are advanced through the
same window; SPH sub-cycles inside it (Algorithm 2, steps 8-12). The driving profile for
SPH is sampled from the wave model at both ends of the window, so SPH interpolates it
linearly in time (step 10) with no extrapolation: the wave model is advanced first. (The
seed centres the SPH window on t_n, which needs the profile half a window ahead; aligning
the windows gives the same exchange rate without that extrapolation — see docs/coupling.md.)

Modes
- ``one-way`` (the paper): wave -> SPH only. With ``pipeline`` the wave model advances
  window n+1 while SPH works on window n (the two services run concurrently).
- ``two-way``: explicit staggered feedback: the wave model's coupled end is driven over
  window n by SPH's interface state of window n-1 (held: first order in dt).
- ``implicit``: per window, fixed-point iterations on the interface state (eta, u_alpha)
  with Aitken relaxation; both models are restored to the window start between
  iterations; stops when the residual is below ``tolerance`` (relative to the depth and
  sqrt(g h)) or after ``max_iterations`` (then the window is accepted and counted).
How the state is fed back (Dirichlet state or incoming characteristic, with or without
SPH's mean-level drift) is feedback.py's business, the same for two-way and implicit.
- ``none``: one model alone, advanced window by window.

SPH starts when the wave arrives: in the coupled modes, while the driving profile the wave
model gives at the buffer is still water (|eta| < ``still_eta`` and |u|, |w| < ``still_u``
at every profile point at the window's end), SPH is at rest by construction and is not
stepped; at the first window whose end is not still, its clock is moved to the window's
start (ParticleModel.start_at) and it runs from its initial state from then on. Tolerances
of 0 start it at t = 0.
The coupler touches the models only through their client stubs.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from interfaces.particle_model import BoundaryData, ParticleModelClient
from interfaces.wave_model import BoundaryState, WaveModelClient

from .feedback import Feedback
from .relaxation import Aitken

MODES = ("one-way", "two-way", "implicit", "none")


@dataclass(frozen=True)
class CouplingSettings:
    mode: str
    window: float                    # dt_Bsq, the exchange window (s)
    duration: float                  # s
    g: float = 9.81
    tolerance: float = 1e-3
    max_iterations: int = 5
    relaxation: float = 0.5
    pipeline: bool = True
    feedback: str = "characteristic"  # BoundaryState.kind: characteristic | state
    feedback_detrend: float = 0.0    # s, low-pass time constant of the removed mean (0: off)
    feedback_delay: float = 0.0      # s, two-way: age of the fed state at a window's end
    snapshot_every: float = 0.1      # s between field/particle snapshots
    checkpoint_every: int = 0        # windows between checkpoints (0: never)
    wave_gauges: tuple[tuple[str, float], ...] = ()
    sph_gauges: tuple[tuple[str, float], ...] = ()
    still_eta: float = 0.0           # m: the interface is still water below this |eta|
    still_u: float = 0.0             # m/s: ... and below this |u|, |w| (0, 0: SPH from t = 0)

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"coupling.mode = {self.mode!r}: expected one of {', '.join(MODES)}")
        if not self.window > 0 or not self.duration > 0:
            raise ValueError(f"window {self.window} s and duration {self.duration} s must be > 0")
        if not (self.still_eta >= 0 and self.still_u >= 0 and math.isfinite(self.still_eta)
                and math.isfinite(self.still_u)):
            raise ValueError(f"still-water tolerances {self.still_eta} m, {self.still_u} m/s: "
                             "expected finite values >= 0")

    @property
    def n_windows(self) -> int:
        return max(1, math.ceil(self.duration / self.window - 1e-9))

    def window_end(self, n: int) -> float:
        """t_n = n dt_Bsq: every window is whole (the wave model's multistep integrator
        needs a constant step), so a run ends at the first window end >= the duration."""
        return n * self.window

    def snapshot_due(self, n: int) -> bool:
        """A snapshot at window n's end when it crosses a multiple of snapshot_every."""
        if n == 0:
            return True
        k = lambda t: math.floor(t / self.snapshot_every + 1e-6)  # noqa: E731
        return k(self.window_end(n)) > k(self.window_end(n - 1)) or n == self.n_windows

    def checkpoint_due(self, n: int) -> bool:
        return self.checkpoint_every > 0 and n % self.checkpoint_every == 0


@dataclass
class Window:
    """What happened in one exchange window (passed to the observer)."""

    n: int
    t: float
    gauges: dict[str, float]
    bsq_steps: int = 0
    sph_steps: int = 0
    sph_particles: int = 0
    iterations: int = 1
    residual: float = 0.0
    converged: bool = True
    interface: dict[str, float] = field(default_factory=dict)
    fields: Any = None               # WaveModel Fields at t (when a snapshot is due)
    particles: Any = None            # ParticleModel Particles at t (when a snapshot is due)
    wall: dict[str, float] = field(default_factory=dict)   # s: bsq, sph, total


class Coupler:
    """Drives a wave model and/or a particle model through exchange windows."""

    def __init__(self, wave: WaveModelClient | None, sph: ParticleModelClient | None,
                 settings: CouplingSettings):
        if settings.mode != "none" and (wave is None or sph is None):
            raise ValueError(f"coupling.mode = {settings.mode!r} needs both models")
        if wave is None and sph is None:
            raise ValueError("nothing to run: neither a wave model nor a particle model")
        self.wave, self.sph, self.s = wave, sph, settings
        self.n = 0
        self.t = 0.0
        self.domain = None
        self.grid = None
        self._prev_profile: Any = None
        self._held: tuple[float, float] | None = None     # last SPH interface state (raw)
        self.feedback = Feedback(settings.feedback, settings.feedback_detrend, settings.window,
                                 delay=settings.feedback_delay)
        self._ahead: Future | None = None
        self.totals = {"bsq_wall_s": 0.0, "sph_wall_s": 0.0, "coupler_wall_s": 0.0,
                       "bsq_compute_s": 0.0, "sph_compute_s": 0.0,
                       "bsq_steps": 0, "sph_steps": 0, "iterations": 0,
                       "unconverged_windows": 0, "max_residual": 0.0,
                       "sph_particles_min": None, "sph_particles_max": None}
        self._pool: ThreadPoolExecutor | None = None
        # when SPH started stepping (s); None while it waits at rest for the wave
        waits = settings.mode != "none" and settings.still_eta > 0 and settings.still_u > 0
        self.sph_start: float | None = None if waits else 0.0
        self.totals["sph_start_s"] = self.sph_start

    # -- set-up --------------------------------------------------------------------------
    def setup(self, scene: dict, concurrent: bool = False) -> None:
        """Set both models up; ``concurrent`` (services in processes of their own) overlaps
        the two setups, where each service compiles its kernels on a first run."""
        if concurrent and self.wave is not None and self.sph is not None:
            pool = ThreadPoolExecutor(1, thread_name_prefix="wave-setup")
            try:
                grid = pool.submit(self.wave.setup, scene)
                self.domain = self.sph.setup(scene)   # an error here is the one reported
                self.grid = grid.result()
            finally:
                pool.shutdown(wait=False)             # on an error the run stops the service
        else:
            if self.wave is not None:
                self.grid = self.wave.setup(scene)
            if self.sph is not None:
                self.domain = self.sph.setup(scene)
        if self.s.mode != "none":
            self._prev_profile = self._sample_profile()

    def initial_window(self) -> Window:
        """Window 0: the initial state (gauges and a snapshot at t = 0)."""
        w = Window(0, 0.0, {**self._wave_gauges(), **self._sph_gauges()})
        if self.wave is not None:
            w.fields = self.wave.fields()
        if self.sph is not None:
            w.particles = self.sph.particles()
        return w

    # -- pieces --------------------------------------------------------------------------
    def _sample_profile(self) -> Any:
        assert self.wave is not None and self.domain is not None
        return self.wave.sample_profile(self.domain.boundary_x, self.domain.boundary_z)

    def _boundary_data(self, t0: float, t1: float, p0: Any, p1: Any) -> BoundaryData:
        assert self.grid is not None
        # the wave model's own reference level at its coupled (right) end
        ratio = float(self.grid.z_alpha[-1] / self.grid.depth[-1])
        return BoundaryData(t=np.array([t0, t1]),
                            eta=np.array([float(np.mean(p0.eta)), float(np.mean(p1.eta))]),
                            u=np.vstack([p0.u, p1.u]), w=np.vstack([p0.w, p1.w]),
                            z_alpha_over_h=ratio)

    @staticmethod
    def _sample(model: Any, gauges: tuple[tuple[str, float], ...]) -> dict[str, float]:
        if model is None or not gauges:
            return {}
        vals = model.sample_eta(np.array([x for _, x in gauges], dtype=float))
        return {name: float(v) for (name, _), v in zip(gauges, vals, strict=True)}

    def _wave_gauges(self) -> dict[str, float]:
        return self._sample(self.wave, self.s.wave_gauges)

    def _sph_gauges(self) -> dict[str, float]:
        return self._sample(self.sph, self.s.sph_gauges)

    def _wave_window(self, n: int, state: BoundaryState | None) -> dict[str, Any]:
        """Advance the wave model through window n and take what is measured at its end.

        Runs on the pipeline thread in one-way mode, so everything that reads the wave
        model at t_n (profile, gauges, fields) is taken here.
        """
        assert self.wave is not None
        t0 = time.perf_counter()
        if state is not None:
            self.wave.impose_boundary(state)
        rep = self.wave.advance(self.s.window_end(n))
        out = {"rep": rep, "profile": self._sample_profile() if self.sph is not None else None,
               "gauges": self._wave_gauges(),
               "fields": self.wave.fields() if self.s.snapshot_due(n) else None}
        out["wall"] = time.perf_counter() - t0
        return out

    def _still(self, p: Any) -> bool:
        """Is the driving profile ``p`` still water within the tolerances?"""
        return bool(np.max(np.abs(p.eta)) < self.s.still_eta
                    and max(np.max(np.abs(p.u)), np.max(np.abs(p.w))) < self.s.still_u)

    def _sph_window(self, t0: float, t1: float, p0: Any, p1: Any) -> tuple[Any, float]:
        """SPH through [t0, t1] driven by p0 -> p1; (None, 0) while it waits at rest."""
        assert self.sph is not None
        if self.sph_start is None:
            if self._still(p1):
                return None, 0.0
            self._start_sph(t0)
        w0 = time.perf_counter()
        if p0 is not None:
            self.sph.impose_boundary(self._boundary_data(t0, t1, p0, p1))
        rep = self.sph.advance(t1)
        return rep, time.perf_counter() - w0

    def _start_sph(self, t0: float) -> None:
        assert self.sph is not None
        self.sph.start_at(t0)
        self.sph_start = t0
        self.totals["sph_start_s"] = t0

    def _interface(self) -> tuple[float, float]:
        return self._interface_t()[1:]

    def _interface_t(self) -> tuple[float, float, float]:
        """SPH's (t, eta, u_alpha) at the interface, averaged over its last window."""
        assert self.sph is not None
        st = self.sph.interface_state()
        return float(st.t), float(st.eta), float(st.u_alpha)

    def _scales(self) -> np.ndarray:
        h = float(self.grid.depth[-1]) if self.grid is not None else 1.0
        return np.array([h, math.sqrt(self.s.g * h)])

    # -- one window ------------------------------------------------------------------------
    def step(self) -> Window:
        """Advance every model through the next window and return its record."""
        n = self.n + 1
        t0, t1 = self.t, self.s.window_end(n)
        wall0 = time.perf_counter()
        w = Window(n, t1, {})
        _MODE_STEPS[self.s.mode](self, w, t0, t1)
        self.n, self.t = n, t1
        w.gauges.update(self._sph_gauges())
        if self.sph is not None and self.s.snapshot_due(n):
            p = self.sph.particles()
            # at rest, the state of t = 0 is the state at t1
            w.particles = p if self.sph_start is not None else dataclasses.replace(p, t=t1)
        w.wall["total"] = time.perf_counter() - wall0
        self._account(w)
        return w

    def _take_wave(self, w: Window, wv: dict[str, Any]) -> None:
        w.bsq_steps = wv["rep"].steps
        w.wall["bsq"] = w.wall.get("bsq", 0.0) + wv["wall"]
        w.wall["bsq_compute"] = w.wall.get("bsq_compute", 0.0) + wv["rep"].wall_s
        w.gauges.update(wv["gauges"])
        w.fields = wv["fields"]

    def _take_sph(self, w: Window, rep: Any, wall: float) -> None:
        if rep is None:                       # at rest, waiting for the wave
            w.sph_particles = int(self.domain.n_particles)
            return
        w.sph_steps, w.sph_particles = rep.steps, rep.n_particles
        w.wall["sph"] = w.wall.get("sph", 0.0) + wall
        w.wall["sph_compute"] = w.wall.get("sph_compute", 0.0) + rep.wall_s

    # -- the modes: one function each, chosen by _MODE_STEPS --------------------------------
    def _alone(self, w: Window, t0: float, t1: float) -> None:
        """``none``: each model present advances through the window on its own."""
        if self.wave is not None:
            self._take_wave(w, self._wave_window(w.n, None))
        if self.sph is not None:
            self._take_sph(w, *self._sph_window(t0, t1, None, None))

    def _one_way(self, w: Window, t0: float, t1: float) -> None:
        """``one-way``: the wave model drives SPH; with ``pipeline`` it runs a window ahead."""
        if self._ahead is not None:
            wv = self._ahead.result()
            self._ahead = None
        else:
            wv = self._wave_window(w.n, None)
        self._take_wave(w, wv)
        if (self.s.pipeline and w.n < self.s.n_windows
                and not self.s.checkpoint_due(w.n)):          # checkpoints need both at t_n
            if self._pool is None:
                self._pool = ThreadPoolExecutor(1, thread_name_prefix="wave-ahead")
            self._ahead = self._pool.submit(self._wave_window, w.n + 1, None)
        self._take_sph(w, *self._sph_window(t0, t1, self._prev_profile, wv["profile"]))
        self._prev_profile = wv["profile"]
        eta, u = self._interface()
        w.interface = {"eta": eta, "u_alpha": u}

    def _two_way(self, w: Window, t0: float, t1: float) -> None:
        """``two-way``: the wave model is driven by SPH's interface state of the last window."""
        wv = self._wave_window(w.n, self.feedback.boundary(t0, t1))
        self._take_wave(w, wv)
        self._take_sph(w, *self._sph_window(t0, t1, self._prev_profile, wv["profile"]))
        self._prev_profile = wv["profile"]
        tc, eta, u = self._interface_t()
        self._held = (eta, u)
        fe, fu = self.feedback.accept(tc, eta, u)
        w.interface = {"eta": eta, "u_alpha": u, "eta_fed": fe, "u_alpha_fed": fu}

    def _implicit(self, w: Window, t0: float, t1: float) -> None:
        """``implicit``: fixed-point iterations on the interface state within the window."""
        assert self.wave is not None and self.sph is not None
        wave_ck, sph_ck = self.wave.checkpoint(), self.sph.checkpoint()
        x = np.array(self._held if self._held is not None else self._interface(), dtype=float)
        aitken = Aitken(self.s.relaxation)
        scales = self._scales()
        tc = 0.5 * (t0 + t1)                 # SPH's window averages are centred here
        res = math.inf
        for k in range(1, self.s.max_iterations + 1):
            if k > 1:
                self.wave.restore(wave_ck)
                self.sph.restore(sph_ck)
                if self.sph_start == t0:          # started in this window: start again
                    self.sph.start_at(t0)
                w.wall["bsq"], w.wall["sph"] = w.wall.get("bsq", 0.0), w.wall.get("sph", 0.0)
            wv = self._wave_window(w.n, self.feedback.boundary(t0, t1, (float(x[0]), float(x[1]))))
            self._take_wave(w, wv)
            self._take_sph(w, *self._sph_window(t0, t1, self._prev_profile, wv["profile"]))
            fx = np.array(self._interface())
            res = float(np.max(np.abs(fx - x) / scales))
            w.iterations = k
            if res < self.s.tolerance:
                x = fx
                break
            if k < self.s.max_iterations:
                x = aitken.update(x, fx)
        w.residual, w.converged = res, res < self.s.tolerance
        self._prev_profile = wv["profile"]
        self._held = (float(x[0]), float(x[1]))
        fe, fu = self.feedback.accept(tc, *self._held)
        w.interface = {"eta": self._held[0], "u_alpha": self._held[1], "eta_fed": fe,
                       "u_alpha_fed": fu}

    def _account(self, w: Window) -> None:
        t = self.totals
        t["bsq_wall_s"] += w.wall.get("bsq", 0.0)
        t["sph_wall_s"] += w.wall.get("sph", 0.0)
        t["bsq_compute_s"] += w.wall.get("bsq_compute", 0.0)
        t["sph_compute_s"] += w.wall.get("sph_compute", 0.0)
        t["coupler_wall_s"] += w.wall["total"]
        t["bsq_steps"] += w.bsq_steps
        t["sph_steps"] += w.sph_steps
        t["iterations"] += w.iterations
        t["unconverged_windows"] += 0 if w.converged else 1
        t["max_residual"] = max(t["max_residual"], w.residual)
        if self.sph is not None:
            lo, hi = t["sph_particles_min"], t["sph_particles_max"]
            t["sph_particles_min"] = w.sph_particles if lo is None else min(lo, w.sph_particles)
            t["sph_particles_max"] = w.sph_particles if hi is None else max(hi, w.sph_particles)

    def run(self, observer: Callable[[Window], None] | None = None,
            on_checkpoint: Callable[[dict], None] | None = None) -> None:
        """Run the remaining windows, calling ``observer`` after each one and
        ``on_checkpoint`` with the full state every ``checkpoint_every`` windows."""
        try:
            while self.n < self.s.n_windows:
                w = self.step()
                if observer is not None:
                    observer(w)
                if on_checkpoint is not None and self.s.checkpoint_due(w.n):
                    on_checkpoint(self.checkpoint())
        finally:
            self.close()

    # -- restart ---------------------------------------------------------------------------
    def checkpoint(self) -> dict:
        self._drain()
        state: dict[str, Any] = {"n": self.n, "t": self.t,
                                 "held": list(self._held) if self._held is not None else None,
                                 "feedback": self.feedback.state(), "sph_start": self.sph_start}
        if self._prev_profile is not None:
            p = self._prev_profile
            state["prev_profile"] = {"eta": p.eta, "depth": p.depth, "u": p.u, "w": p.w}
        if self.wave is not None:
            state["wave"] = self.wave.checkpoint()
        if self.sph is not None:
            state["sph"] = self.sph.checkpoint()
        return state

    def restore(self, state: dict) -> None:
        from interfaces.wave_model import Profile

        self._drain()
        self.n, self.t = int(state["n"]), float(state["t"])
        self._held = tuple(state["held"]) if state.get("held") is not None else None
        self.feedback.restore(state.get("feedback") or {})
        self.sph_start = state.get("sph_start", 0.0)   # older checkpoints: SPH from t = 0
        self.totals["sph_start_s"] = self.sph_start
        if "prev_profile" in state:
            self._prev_profile = Profile(**state["prev_profile"])
        if self.wave is not None:
            self.wave.restore(state["wave"])
        if self.sph is not None:
            self.sph.restore(state["sph"])

    def _drain(self) -> None:
        """Checkpoints need both models at t_n: no wave window may be in flight."""
        if self._ahead is not None:
            raise RuntimeError("checkpoint while a pipelined wave window is in flight; "
                               "checkpoints are taken only at checkpoint_every windows")

    def close(self) -> None:
        if self._ahead is not None:
            self._ahead.cancel()
            self._ahead = None
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


# how Coupler.step advances one window in each coupling mode (MODES)
_MODE_STEPS: dict[str, Callable[[Coupler, Window, float, float], None]] = {
    "none": Coupler._alone, "one-way": Coupler._one_way, "two-way": Coupler._two_way,
    "implicit": Coupler._implicit}
