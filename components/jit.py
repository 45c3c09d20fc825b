"""Calling a numba kernel without numba's per-call argument typing.

On every call a numba dispatcher types each argument to pick the compiled
specialisation. Arrays and scalars are typed in C, but a named tuple (the kernels' argument
bundles, ``components/sph/bundles.py``) is typed in Python, member by member: measured
15 us per call for a kernel taking four bundles of 18 members in all, against 1 us for the
same kernel taking the 18 arguments one by one and 1 us for the compiled specialisation
called directly. :func:`specialise` types a sample call once and returns that
specialisation (from numba's on-disk cache, or compiled as a first call would be).

The specialisation does not check its arguments: a wrong dtype raises, but an array of
another dimension or memory layout would be read wrongly. Callers therefore use it only
where the argument types are fixed by construction (the same bundle objects; arrays that
:func:`c_float64` accepts), and call the kernel itself otherwise.
"""

from __future__ import annotations

import weakref

import numpy as np
from numba.core.registry import CPUDispatcher


def specialise(kernel, *sample):
    """``kernel``'s compiled specialisation for the types of ``sample`` (the arguments of
    one call), or ``kernel`` itself when it is not a numba CPU dispatcher."""
    if not isinstance(kernel, CPUDispatcher):
        return kernel
    return kernel.compile(tuple(kernel.typeof_pyval(a) for a in sample))


def c_float64(*arrays: np.ndarray) -> bool:
    """Whether every array is a writeable C-contiguous float64 array (so that its rows and
    the array itself always have the same numba types)."""
    for a in arrays:
        f = a.flags
        if a.dtype != np.float64 or not f.c_contiguous or not f.writeable:
            return False
    return True


class Specialised:
    """``kernel`` called through its specialisation for callers whose only arguments of
    varying type are the arrays they name in ``checked``: a call goes through the
    specialisation when each of them is one already seen to pass :func:`c_float64`
    (``seen`` maps its id to a weak reference, so a new array at a reused id is checked
    again), else through ``kernel`` (numba types and dispatches it as usual). The other
    arguments must be of fixed types (the caller's own arrays, scalars and bundles)."""

    MAX_SEEN = 32

    def __init__(self, kernel) -> None:
        self.kernel = kernel
        self.fn = None
        self.seen: dict[int, weakref.ref] = {}

    def __call__(self, checked: tuple, args: tuple):
        seen = self.seen
        for a in checked:
            r = seen.get(id(a))
            if r is None or r() is not a:
                if not c_float64(a):
                    return self.kernel(*args)
                if len(seen) >= self.MAX_SEEN:
                    seen.clear()
                seen[id(a)] = weakref.ref(a)
        if self.fn is None:
            self.fn = specialise(self.kernel, *args)
        return self.fn(*args)
