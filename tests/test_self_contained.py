"""The repository stands alone: nothing in it points to files outside it, and every measured
data set in data/ says where it comes from (data/README.md)."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"

# written in pieces so that this file does not match them itself
OUTSIDE = ("DESIGN" + ".md", "REFERENCES" + ".md", ".." + "/shared", "/work" + "/shared",
           "shared" + "/")
SKIP_DIRS = {".git", ".venv", ".venv-peers", "out", "__pycache__", ".pytest_cache",
             ".ruff_cache", ".hypothesis", "build"}


def repository_files() -> list[Path]:
    """The tracked files (git ls-files); without git, the tree minus caches and outputs."""
    if shutil.which("git") and (ROOT / ".git").exists():
        out = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True,
                             check=True).stdout
        return [ROOT / p for p in out.decode().split("\0") if p]
    return [p for p in ROOT.rglob("*") if p.is_file()
            and not any(part in SKIP_DIRS or part.endswith(".egg-info")
                        for part in p.relative_to(ROOT).parts)]


def test_no_reference_outside_the_repository() -> None:
    found = []
    files = repository_files()
    assert len(files) > 50, files                       # the listing itself worked
    for path in files:
        if not path.is_file():                          # deleted in the working tree
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:                      # binary (figures)
            continue
        for n, line in enumerate(text.splitlines(), 1):
            for pattern in OUTSIDE:
                if pattern in line:
                    found.append(f"{path.relative_to(ROOT)}:{n}: {pattern!r}")
    assert not found, "references outside the repository:\n" + "\n".join(found)


def test_no_reference_to_the_issue_tracker() -> None:
    """A user's clone has no issue tracker: code, tests and docs name what they mean, not
    an issue number (the CHANGELOG's story may)."""
    import re

    tracker = re.compile(r"\bissues? #?\d+", re.IGNORECASE)
    found = []
    for path in repository_files():
        if not path.is_file() or path.name == "CHANGELOG.md":
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue
        found += [f"{path.relative_to(ROOT)}:{n}" for n, line in
                  enumerate(text.splitlines(), 1) if tracker.search(line)]
    assert not found, "issue numbers in:\n" + "\n".join(found)


def test_every_data_set_has_a_source() -> None:
    sets = sorted(p for p in DATA.iterdir() if p.is_dir())
    assert sets, f"no data sets in {DATA}"
    readme = (DATA / "README.md").read_text(encoding="utf-8")
    for d in sets:
        source = d / "SOURCE.md"
        assert source.is_file(), f"{d.relative_to(ROOT)} has no SOURCE.md"
        text = source.read_text(encoding="utf-8")
        assert "## Origin" in text and "## Licence" in text, f"{source}: origin and licence"
        assert f"`{d.name}/`" in readme, f"data/README.md does not list {d.name}/"
        assert any(f.suffix == ".csv" for f in d.iterdir()), f"{d} holds no data file"
