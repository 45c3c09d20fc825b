"""2-D weakly compressible SPH: kernels, neighbour search, equations, walls, open boundary.

Importing the package chooses the threading layer of its parallel kernels before any of
them runs: TBB where the ``tbb`` wheel is installed, else OpenMP with passive waiting
(``threading_layer.py`` says why, with the measurements).
"""

from .threading_layer import configure as _configure_threads

_configure_threads()
