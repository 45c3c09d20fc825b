"""Open-boundary checks: the relations between its options that their bounds cannot say.

The options themselves (buffer, outlet, damping zone; defaults, bounds, meaning) are
``components.sph.options.OpenBoundaryOptions``, part of the [sph] table. ``sph.left =
"open"`` puts the driven buffer on [x0 - D, x0] (the interface is x0); ``sph.right =
"outlet"`` a passive outlet buffer on [x1, x1 + D_out]; an absorbing far end is ``sph.right
= "wall"`` (or "outlet") with ``damping_length > 0``.
"""

from __future__ import annotations

import math

from ..options import OpenBoundaryOptions

DENSITY_MODES = {"hydrostatic": 0, "extrapolated": 1}   # the kernels' codes


def check_config(c: OpenBoundaryOptions, h_over_dr: float, dr: float, x0: float, x1: float,
                 left: str, right: str) -> list[str]:
    """Violations (messages naming the key) of an open-boundary configuration."""
    e: list[str] = []
    support = 2.0 * h_over_dr  # kernel support in dr
    if left == "open" and c.buffer_layers < support:
        e.append(f"sph.buffer_layers={c.buffer_layers}: the buffer must be at least the kernel "
                 f"support 2h = {support:.2f} dr thick (the paper and Tafuni et al. use 6-8)")
    if right == "outlet" and c.outlet_layers < support:
        e.append(f"sph.outlet_layers={c.outlet_layers}: the outlet buffer must be at least the "
                 f"kernel support 2h = {support:.2f} dr thick")
    if c.outlet_mode == "driven" and left != "open":
        e.append("sph.outlet_mode='driven': needs sph.left='open' (the inlet's data drive it)")
    if not c.buffer_min_spacing < c.buffer_hole:
        e.append(f"sph.buffer_min_spacing={c.buffer_min_spacing}: expected 0 < value < "
                 f"sph.buffer_hole={c.buffer_hole}")
    if not c.buffer_min_spacing <= c.translation_hole <= c.buffer_hole:
        e.append(f"sph.translation_hole={c.translation_hole}: expected sph.buffer_min_spacing"
                 f" <= value <= sph.buffer_hole")
    if c.damping_length > 0.8 * (x1 - x0):
        e.append(f"sph.damping_length={c.damping_length}: longer than 80 % of the domain")
    used = (c.buffer_layers if left == "open" else 0) + (
        c.outlet_layers if right == "outlet" else 0)
    if (x1 - x0) < (used + 4) * dr:
        e.append(f"sph.x0..x1 = {x0}..{x1}: the fluid domain must be longer than the "
                 "buffers plus 4 dr")
    return e


def rank_limits(p) -> tuple[float, float]:
    """(lo, hi): an MPI run's slab bounds stay inside lo < x < hi, so that each buffer zone,
    the fluid its particles' mirror points read and the column measured next to it belong
    to one rank (the first rank holds the inlet at x0, the last the outlet at x1).

    ``p``: the [sph] options or parameters; lo > hi means no cut can do that."""
    h = p.h_over_dr * p.dr
    column = p.interface_column * p.dr
    lo, hi = -math.inf, math.inf
    if p.left == "open":
        lo = p.x0 + max(p.buffer_layers * p.dr, column) + 2.0 * h
    if p.right == "outlet":
        hi = p.x1 - max(p.outlet_layers * p.dr, column) - 2.0 * h
    return lo, hi
