"""The validation reports' figure plumbing: pyplot without a display, and saving a figure
into docs/figures/ (where the results pages link them).

pyplot is imported on first use, so that importing a report's cases (the tests do) does
not load matplotlib.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

FIGURE_DIR = Path(__file__).resolve().parents[1] / "docs" / "figures"
DPI = 110


def pyplot() -> Any:
    """matplotlib.pyplot on the Agg backend (files only, no display)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save(fig: Any, path: Path, dpi: int = DPI) -> None:
    """Lay ``fig`` out tightly, write it to ``path`` (making its folder) and close it."""
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    pyplot().close(fig)
