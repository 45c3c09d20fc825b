"""A scene run at several resolutions through the CLI, and the `run` / `report` command
line the resolution studies share (validation/sph/impact.py, runup.py)."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path


def run_resolutions(scene: Path, out: Path, prefix: str, dr_of: Callable[[int], float],
                    ns: list[int], sets: list[str], tag: str = "") -> list[Path]:
    """`wavecouple run` of ``scene`` at sph.dr = dr_of(n) for each n, into
    out/<prefix><n><tag> (replaced if there), with the extra ``--set`` values; the folders."""
    dirs = []
    for n in ns:
        d = Path(out) / f"{prefix}{n}{tag}"
        cmd = [sys.executable, "-m", "wavecouple", "run", str(scene), "--out", str(d),
               "--overwrite", "--set", f"sph.dr={dr_of(n)!r}"]
        for s in sets:
            cmd += ["--set", s]
        subprocess.run(cmd, check=True, env=os.environ.copy())
        dirs.append(d)
    return dirs


def zone_of(scene: dict) -> tuple[float, int] | None:
    """(x0, ratio) of a resolved scene's [[sph.refine]] zone, or None."""
    zones = scene["sph"].get("refine") or []
    if not zones:
        return None
    from components.sph.options import RefineZone

    return float(zones[0]["x0"]), int(zones[0].get("ratio", RefineZone.default("ratio")))


def resolution_label(scene: dict, n: int) -> str:
    """A run's resolution as the tables write it: ``20``, or with a zone
    ``20 + zone 40 (x >= 2.8 m)``."""
    zone = zone_of(scene)
    return str(n) if zone is None else f"{n} + zone {n * zone[1]} (x >= {zone[0]:g} m)"


def zone_particles(summary: dict) -> int | None:
    """The zone's fluid and buffer particles at the end of a run (summary.json), or None."""
    zone = summary.get("diagnostics", {}).get("sph", {}).get("refine")
    return None if zone is None else int(zone["n_active"])


def study_parser(description: str, default_ns: list[int],
                 default_out: Path) -> tuple[argparse.ArgumentParser, argparse.ArgumentParser]:
    """The parser with its `run` (--n, --out, --set, --tag) and `report` (runs, --figure)
    subcommands; the report subparser is returned to take a study's own options."""
    ap = argparse.ArgumentParser(description=description)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--n", type=int, nargs="+", default=default_ns)
    r.add_argument("--out", type=Path, default=default_out)
    r.add_argument("--set", dest="sets", action="append", default=[])
    r.add_argument("--tag", default="")
    p = sub.add_parser("report")
    p.add_argument("runs", type=Path, nargs="+")
    p.add_argument("--figure", type=Path, default=None)
    return ap, p
