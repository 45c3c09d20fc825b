"""numba's cache is dropped when a source file under components/ changes
(components/numba_cache.py): numba itself checks only a kernel's own file."""

from __future__ import annotations

import subprocess
import sys
import textwrap

from components.numba_cache import STAMP, drop_stale


def _tree(root):
    (root / "pkg").mkdir()
    (root / "pkg" / "a.py").write_text("X = 1\n")
    (root / "pkg" / "__pycache__").mkdir()
    cached = [root / "pkg" / "__pycache__" / n for n in ("a.f-1.py311.nbi",
                                                         "a.f-1.py311.1.nbc")]
    for f in cached:
        f.write_bytes(b"machine code")
    keep = root / "pkg" / "__pycache__" / "a.cpython-311.pyc"
    keep.write_bytes(b"bytecode")
    return root / "pkg", cached, keep


def test_the_cache_goes_when_a_source_changes_and_stays_when_none_does(tmp_path):
    pkg, cached, keep = _tree(tmp_path)
    assert drop_stale(pkg)                       # no digest yet: dropped, digest stored
    assert not any(f.exists() for f in cached) and keep.exists()
    assert (pkg / "__pycache__" / STAMP).exists()
    for f in cached:
        f.write_bytes(b"machine code")
    assert not drop_stale(pkg)                   # the same sources: kept
    assert all(f.exists() for f in cached)
    (pkg / "b.py").write_text("Y = 2\n")         # a new or changed dependency: dropped
    assert drop_stale(pkg)
    assert not any(f.exists() for f in cached) and keep.exists()


def test_a_kernel_inlining_another_files_function_follows_its_change(tmp_path):
    """The failure itself: a cached kernel of f.py inlining g() of dep.py, then dep.py
    changed. Without the digest numba would return the old value from its cache."""
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(textwrap.dedent("""
        from pathlib import Path
        from components.numba_cache import drop_stale
        drop_stale(Path(__file__).resolve().parent)
    """))
    (pkg / "dep.py").write_text(textwrap.dedent("""
        from numba import njit
        @njit(cache=True, inline="always")
        def g():
            return 1.0
    """))
    (pkg / "f.py").write_text(textwrap.dedent("""
        from numba import njit
        from .dep import g
        @njit(cache=True)
        def f():
            return g()
    """))
    run = [sys.executable, "-c", "from pkg.f import f; print(f())"]

    def value() -> str:
        return subprocess.run(run, cwd=tmp_path, capture_output=True, text=True,
                              check=True).stdout.strip()

    assert value() == "1.0"
    assert list(pkg.rglob("__pycache__/*.nbi"))  # cached
    (pkg / "dep.py").write_text((pkg / "dep.py").read_text().replace("1.0", "2.0"))
    assert value() == "2.0"


def test_a_stamp_that_cannot_be_written_warns_and_keeps_the_old_one(tmp_path, monkeypatch):
    """A full disk (or a folder of another user) while dropping: the import goes on with a
    warning, no temporary file is left and the old stamp stays, so the next process tries
    again."""
    import errno
    import os

    import pytest

    pkg, cached, _ = _tree(tmp_path)
    assert drop_stale(pkg)
    old = (pkg / "__pycache__" / STAMP).read_text()
    (pkg / "a.py").write_text("X = 2\n")

    def full(src, dst):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "replace", full)
    with pytest.warns(RuntimeWarning, match="could not be dropped"):
        assert not drop_stale(pkg)
    assert (pkg / "__pycache__" / STAMP).read_text() == old
    assert not list((pkg / "__pycache__").glob("*.tmp"))
