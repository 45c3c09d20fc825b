"""What the coupler feeds back from SPH to the wave model's coupled end (two-way, implicit).

SPH returns, per window, its interface state (eta, u_alpha) averaged over the window and
centred on the window's middle. This module turns those samples into the BoundaryState the
wave model gets for a window: the last sample, held over the window (in two-way, the wave
model's record of eta_in reaches a window's end with the sample centred 1.5 windows
earlier). Two choices (scene keys under [coupling]):

- ``feedback`` (BoundaryState.kind): ``"state"`` imposes (eta, u_alpha) as Dirichlet values
  (over-determines the hyperbolic end: whatever of the wave model's outgoing wave SPH does
  not match is reflected); ``"characteristic"`` lets the wave model impose only the
  incoming characteristic of SPH's state, its own outgoing wave leaving through the
  radiation condition (components/boussinesq/ends.py derives it).
- ``feedback_detrend`` (s, 0 = off): remove SPH's slow mean-level drift (the open boundary
  loses or gains mass, which is not physics the wave model should inherit) by subtracting
  a low-pass mean of the samples: two cascaded exponential running means of time constant
  tau each (a second-order low-pass; it passes 1/(1 + (omega tau)^2) of a wave of angular
  frequency omega, 0.4 % at T = 1.2 s, tau = 3 s, and lags a linear drift by 2 tau). The
  filter starts at the first sample, so SPH's still-water measuring offset goes too.
- ``feedback_delay`` (s, two-way): the wave model's end at a window's end t1 gets SPH's
  returned state of t1 - delay, interpolated between the window samples (each centred on
  its window). Held, the last sample is 1.5 windows old at t1; a delay below that changes
  nothing. SPH's state runs ahead of the wave model's at the interface by two offsets over
  the phase speed c: it is measured interface_column dr / 2 inside the fluid (delta), and
  the buffer is driven by the wave model's state at its centre, D/2 seaward
  (sph.buffer_drive_at = "centre", tau_b = D / 2c). Delayed by d, the echo reaching the
  wave model leads by tau_b + delta/c - d, and the wave model's echo reaching the buffer
  lags SPH's own by d - delta/c + tau_b: the two sum to 2 tau_b whatever d is. The mode
  default d = delta/c (scene_rules M-two-way-feedback-delay) splits them evenly (the
  measurements: docs/results.md, "Two-way across cases").
  Without a delay the hold was what offset the lead: 1.5 windows of 0.02 s did (seed case
  A, 7.1 %), 1.5 windows of 0.01 s did not (12.5 %).
Not done: predicting the sample linearly from the last two. SPH's interface state is mostly
an echo of the buffer state the wave model imposed, and the prediction amplifies that loop
at high frequencies (a gain of 1 + 2s at the Nyquist frequency for a prediction s windows
ahead): on seed case A with the characteristic end it diverged within 0.5 s, predicted
to the window's end (s = 1.5) and to its centre (s = 1) alike; held, it is stable.
The coupler itself computes no physics: the characteristic split needs the wave model's
dispersion, so it happens in the wave model.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from interfaces.wave_model import BoundaryState

FEEDBACK_KINDS = ("state", "characteristic")


@dataclass
class Feedback:
    kind: str = "characteristic"
    detrend: float = 0.0             # s, time constant of each low-pass stage (0: off)
    window: float = 0.02             # s, the exchange window (one sample per window)
    side: str = "right"
    delay: float = 0.0               # s, the fed state's age at the window's end (two-way)
    samples: list[tuple[float, float, float]] = field(default_factory=list)   # t, eta, u
    mean: np.ndarray | None = None   # (2 stages, eta/u)

    def __post_init__(self) -> None:
        if self.kind not in FEEDBACK_KINDS:
            raise ValueError(f"coupling.feedback = {self.kind!r}: expected one of "
                             f"{', '.join(FEEDBACK_KINDS)}")
        if not self.detrend >= 0:
            raise ValueError(f"coupling.feedback_detrend = {self.detrend!r}: expected a time "
                             "constant >= 0 s (0: keep the mean)")
        if not self.delay >= 0:
            raise ValueError(f"coupling.feedback_delay = {self.delay!r}: expected >= 0 s")

    # -- the filter --------------------------------------------------------------------
    def _mean_after(self, eta: float, u: float) -> np.ndarray | None:
        if self.detrend <= 0:
            return None
        x = np.array([eta, u])
        if self.mean is None:
            return np.vstack([x, x])
        a = min(1.0, self.window / self.detrend)
        m = self.mean.copy()
        m[0] += a * (x - m[0])
        m[1] += a * (m[0] - m[1])
        return m

    def _fed(self, eta: float, u: float, mean: np.ndarray | None) -> tuple[float, float]:
        if mean is None:
            return eta, u
        return eta - float(mean[1, 0]), u - float(mean[1, 1])

    def accept(self, t: float, eta: float, u: float) -> tuple[float, float]:
        """Record SPH's sample of a finished window; returns what is fed back from it."""
        self.mean = self._mean_after(eta, u)
        fe, fu = self._fed(eta, u, self.mean)
        self.samples = (self.samples + [(float(t), fe, fu)])[-self._kept():]
        return fe, fu

    def _kept(self) -> int:
        """Samples the delay needs: those within delay + 2 windows of the newest."""
        return max(2, math.ceil(self.delay / self.window) + 3)

    def _delayed(self, t: float) -> tuple[float, float]:
        """The fed state at time t (linear between samples; the oldest or newest beyond)."""
        ts = np.array([s[0] for s in self.samples])
        return (float(np.interp(t, ts, [s[1] for s in self.samples])),
                float(np.interp(t, ts, [s[2] for s in self.samples])))

    # -- what the wave model gets ------------------------------------------------------
    def boundary(self, t0: float, t1: float,
                 candidate: tuple[float, float] | None = None) -> BoundaryState | None:
        """The BoundaryState for the window [t0, t1]: the last accepted sample held, or
        (implicit) the current iterate ``candidate`` = (eta, u) of this window; None before
        any."""
        if candidate is not None:
            e, u = candidate
            eta, u = self._fed(e, u, self._mean_after(e, u))
        elif self.samples:
            eta, u = self._delayed(t1 - self.delay) if self.delay > 0 else self.samples[-1][1:]
        else:
            return None
        return BoundaryState(side=self.side, kind=self.kind, t=np.array([t0, t1]),
                             eta=np.full(2, eta), u_alpha=np.full(2, u))

    # -- restart -----------------------------------------------------------------------
    def state(self) -> dict:
        return {"samples": [list(s) for s in self.samples],
                "mean": None if self.mean is None else self.mean.tolist()}

    def restore(self, state: dict) -> None:
        self.samples = [tuple(float(v) for v in s) for s in state.get("samples", [])]
        m = state.get("mean")
        self.mean = None if m is None else np.array(m, dtype=float)
