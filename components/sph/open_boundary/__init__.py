"""SPH open boundary: driven inlet/outlet buffer, passive outlet, damping zone.

Seed section IV.C (eqs. 9-11) and Algorithm 2 steps 7-13. ``OpenBoundary`` attaches to a
solver and is called before and after every step; ``OpenSolver`` is the core solver with
those calls. Options: ``components.sph.options.OpenBoundaryOptions`` (keys of [sph]),
their relations checked by ``config.check_config``.
"""

from .boundary import OpenBoundary
from .config import check_config
from .drive import Drive
from .solver import OpenSolver, attach, needs_boundary

__all__ = ["Drive", "OpenBoundary", "OpenSolver", "attach", "check_config", "needs_boundary"]
