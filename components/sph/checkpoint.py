"""A solver's checkpoint: what ``ParticleModel.checkpoint`` writes of one solver (the
service adds a refinement zone's as a second one, ``refine.nested``)."""

from __future__ import annotations

from typing import Any

CHECKPOINT_FORMAT = 4    # 2: the open boundary's state; 3: its flux ledgers; 4: its z_alpha_over_h


def solver_state(s: Any) -> dict[str, Any]:
    """The checkpoint of solver ``s``: clock, counters, particles and its open boundary."""
    return {"format": CHECKPOINT_FORMAT, "t": s.t, "step": s.step_count, "dt": s.dt,
            "mass0": s.mass0, "created": s.created, "deleted": s.deleted,
            "stats": dict(s.stats), "store": s.store.state(),
            "open_boundary": s.boundary.state() if s.boundary is not None else None}
