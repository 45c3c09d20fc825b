"""A refinement zone's parameters and the checks of ``[[sph.refine]]``.

The zone's solver is the coarse one's parameters with the zone's left end, a spacing
``dr / ratio`` and a driven buffer at its left end, held to the flux it is driven with (the
buffer's ledger): the coarse state it is driven with comes from a domain that has the
same walls, so, unlike the wave model's, its flux already knows the far wall
(``M-coupled-no-ledger`` does not apply) and the zone's mass follows the coarse mass through
x0. Its driving state is asked at the buffer's face, on the zone's x0: the coarse solution
there is the coarse interior, not the zone's own feedback.
"""

from __future__ import annotations

from typing import Any


def zone_params(p: Any, k: int = 0) -> Any:
    """The parameters of zone ``k`` of ``p.refine`` (an ``SPHParams``)."""
    x0, ratio, _ = p.refine[k]
    return p.with_options(x0=x0, dr=p.dr / ratio, left="open", refine=(),
                          buffer_flux_control="ledger", buffer_drive_at="face")


def window_of(p: Any, k: int = 0) -> float | None:
    """Zone ``k``'s exchange window (s) as given, or None: one window per coarse step (of
    the coarse solver's own variable dt)."""
    w = p.refine[k][2]
    return None if w is None else float(w)


def check_refine(p: Any) -> list[str]:
    """What ``[[sph.refine]]`` zones of ``p`` break: one zone, at a walled right end, on one
    process, its x0 at least the coarse kernel support 2h inside both ends, and the zone's
    own parameters (``params.check_params`` of ``zone_params``) with the zone named."""
    from ..params import check_params

    if not p.refine:
        return []
    e: list[str] = []
    if len(p.refine) > 1:
        e.append(f"sph.refine: {len(p.refine)} zones; one zone (at the right end, where the "
                 "structure is) is supported")
    if p.right != "wall":
        e.append(f"sph.refine[0]: the zone ends at sph.x1, which must be a wall (sph.right = "
                 f"'wall', got {p.right!r})")
    if p.ranks != 1:
        e.append(f"sph.refine with sph.ranks = {p.ranks}: a refined domain runs on one "
                 "process (set sph.ranks = 1 or remove [[sph.refine]])")
    x0 = p.refine[0][0]
    lo, hi = p.x0 + 2 * p.h, p.x1 - 4 * p.h
    if not lo <= x0 <= hi:
        e.append(f"sph.refine[0].x0 = {x0}: expected within [{lo:.6g}, {hi:.6g}] m (2h = "
                 f"{2 * p.h:.3g} m past sph.x0 = {p.x0}, where the coarse state is sampled, "
                 f"and 4h before sph.x1 = {p.x1})")
    if e:
        return e
    try:
        zp = zone_params(p)
    except ValueError as err:
        return [f"sph.refine[0]: {err}"]
    return [f"sph.refine[0] (its dr = {zp.dr:.6g} m): {m}" for m in check_params(zp)]
