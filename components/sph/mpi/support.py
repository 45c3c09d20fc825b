"""What the MPI SPH service runs on more than one rank (no MPI import: the scene rules
use it at validation time)."""

from __future__ import annotations

from typing import Any


def unsupported(p: Any) -> list[str]:
    """Settings of an [sph] table (``SPHOptions`` or ``SPHParams``) the MPI solver cannot
    run on more than one rank, one line each."""
    from ..open_boundary.config import rank_limits

    out = []
    lo, hi = rank_limits(p)
    if lo >= hi:
        out.append(f"sph.x0..x1 = {p.x0}..{p.x1}: too short to cut into slabs that keep each "
                   f"buffer and the fluid beside it on one rank (a cut must lie in "
                   f"{lo:.4g} < x < {hi:.4g})")
    if p.left == "periodic":
        out.append("periodic ends (sph.left = sph.right = 'periodic')")
    if p.walls != "dummy":
        out.append(f"sph.walls={p.walls!r} (only 'dummy')")
    if p.viscosity != "artificial":
        out.append(f"sph.viscosity={p.viscosity!r} (only 'artificial')")
    return out
