"""Argument bundles of the open-boundary kernels (numba named tuples, as
``components/sph/bundles.py``; defined at module level for numba's on-disk cache).

The kernels copy the members they use into locals, one assignment each (``x = f.x``),
never by tuple unpacking (see ``components/sph/bundles.py``).
"""

from __future__ import annotations

from collections import namedtuple

# a buffer zone: inner edge x_in (the interface), side sgn (+1: buffer at x < x_in), its
# thickness D and the surface level it is filled to
ZoneGeom = namedtuple("ZoneGeom", ("x_in", "sgn", "D", "level"))
# a hydrostatic column: rho0, the Tait B and exponent xi, gravity g (> 0)
Column = namedtuple("Column", ("rho0", "B", "xi", "g"))
# the particle fields the buffer's density/pressure (and a passive zone's velocity) read
# and write
BufferFields = namedtuple("BufferFields", ("kind", "x", "z", "m", "rho", "p", "u", "w"))
# what a hole test reads: kind, positions, and the step's flags (DELETE rows do not count)
Occupancy = namedtuple("Occupancy", ("kind", "x", "z", "flags"))
# the bed polyline
Bed = namedtuple("Bed", ("bed_x", "bed_z"))
# points to place: translated candidates (the first n of cand_x, cand_z) and the zone's
# lattice sites
Candidates = namedtuple("Candidates", ("cand_x", "cand_z", "n"))
Sites = namedtuple("Sites", ("site_x", "site_z"))
# the hole test's thresholds: lowest height above the bed, squared radii for translated
# candidates (tau2_t) and lattice sites (tau2)
HoleRadii = namedtuple("HoleRadii", ("zmin_bed", "tau2_t", "tau2"))
# the positions of the rows a step creates (written from a given count on)
Created = namedtuple("Created", ("out_x", "out_z"))


def zone_geom(zone) -> ZoneGeom:
    """The ``ZoneGeom`` of an ``open_boundary.zone.Zone`` at its current level."""
    return ZoneGeom(zone.x_in, zone.sgn, zone.D, zone.level)
