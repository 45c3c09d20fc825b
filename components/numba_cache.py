"""Numba's on-disk cache, dropped when any source file of the components has changed.

numba keys a cached kernel on its own source file only (the file's time stamp and size):
a kernel that calls or inlines a function of another file (``kernel.pair_t`` in the force
loop, ``eos.density_of`` in the dummy walls) keeps the machine code compiled from the old
version of that file after it changes, and computes with it, silently. A ``git pull``
that changes only ``kernel.py`` would do exactly that. So, once per process, before any
kernel loads: the digest of every ``.py`` file under ``components/`` is compared with the
one stored beside the cache (``components/__pycache__/numba_sources.sha256``); when they
differ, every ``*.nbi`` / ``*.nbc`` file of numba under the package's ``__pycache__``
folders is deleted and the new digest stored, so the kernels compile again from the
current sources. An unchanged tree keeps its cache. A read-only tree (an installed
package whose folders the user cannot write; numba then caches elsewhere) is left alone.

Not covered: a cache numba keeps elsewhere (``NUMBA_CACHE_DIR``, or its per-user folder
for a read-only tree), and a process that imported the old sources and compiles a new
specialisation after another process stamped the new ones (it saves old code under the
new stamp; a service left running across an update). Keeping the digest in the cache
folder's name (numba's ``CACHE_DIR``) would cover both.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from pathlib import Path

STAMP = "numba_sources.sha256"


def source_digest(root: Path) -> str:
    """SHA-256 over the relative paths and contents of every ``.py`` file under root."""
    h = hashlib.sha256()
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode())
        h.update(b"\0")
        h.update(p.read_bytes())
        h.update(b"\0")
    return h.hexdigest()


def drop_stale(root: Path) -> bool:
    """Delete numba's cache files under root when its sources differ from the stored
    digest; True when it did. Concurrent processes may both delete: a deleted file only
    means one more compilation. A file it cannot delete, or a stamp it cannot write (a
    full disk, a folder of another user), leaves the stamp as it was, so the next process
    tries again; the import itself never fails on it."""
    stamp = root / "__pycache__" / STAMP
    digest = source_digest(root)
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    if not os.access(root, os.W_OK):
        return False
    tmp = stamp.with_suffix(f".{os.getpid()}.tmp")
    try:
        for pattern in ("*.nbi", "*.nbc"):
            for f in root.rglob(f"__pycache__/{pattern}"):
                f.unlink(missing_ok=True)
        stamp.parent.mkdir(exist_ok=True)
        tmp.write_text(digest)
        os.replace(tmp, stamp)
    except OSError as e:
        tmp.unlink(missing_ok=True)
        warnings.warn(f"{root}: numba's cache of the changed sources could not be dropped "
                      f"({e}); kernels may run code compiled from the old sources",
                      RuntimeWarning, stacklevel=2)
        return False
    return True
