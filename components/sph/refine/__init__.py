"""Finer particles where they pay: ``[[sph.refine]]`` zones nested in the coarse SPH
solution (:mod:`.nested`), their parameters and checks (:mod:`.zone`), and the coarse state
that drives them (:mod:`.drive`)."""

from .nested import NestedSolver
from .zone import check_refine, zone_params

__all__ = ["NestedSolver", "check_refine", "zone_params"]
