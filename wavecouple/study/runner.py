"""Run a matrix of scene variants as separate `wavecouple run` processes.

Each variant gets ``DIR/runs/<name>/`` (its scene, outputs, summary). A variant whose
summary says ``completed`` is not run again, so an interrupted study resumes where it
stopped. Up to ``jobs`` runs go at once. Wall time, CPU time (the run and its services,
from wait4) and peak memory (the largest process's RSS, sampled over the whole tree) are
measured from outside.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
import os
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import psutil

from wavecouple.scene import SceneError, parse, to_toml
from wavecouple.scene_rules import validate
from wavecouple.study.variants import Variant


@dataclass
class Outcome:
    variant: Variant
    status: str                     # completed | failed | interrupted | invalid
    reason: str = ""
    wall_s: float = math.nan
    cpu_s: float = math.nan
    peak_rss_mb: float = math.nan
    summary: dict[str, Any] = field(default_factory=dict)

    @property
    def out(self) -> Path:
        return Path(self.summary.get("_out", ""))


def _check(v: Variant) -> str:
    try:
        problems = validate(parse(v.scene, v.name))
    except SceneError as e:
        problems = e.problems
    return "; ".join(problems)


def scene_hash(v: Variant) -> str:
    """What a completed run is checked against before it is reused: the scene it ran."""
    return hashlib.sha256(to_toml(v.scene).encode()).hexdigest()


def _completed(v: Variant, root: Path) -> dict | None:
    """The summary of a completed run of exactly this variant's scene, else None (a run of
    an older version of the scene is run again, not reused; runs recorded before the hash
    was kept are reused)."""
    path = root / "runs" / v.name / "summary.json"
    if not path.exists():
        return None
    s = json.loads(path.read_text())
    st = s.get("_study")
    if s.get("status") != "completed" or st is None:
        return None
    if st.get("scene_sha256", scene_hash(v)) != scene_hash(v):
        return None
    return s


def is_done(v: Variant, root: Path) -> bool:
    """Whether the study folder holds a completed run of this variant."""
    return _completed(v, root) is not None


def run_one(v: Variant, root: Path, extra_args: Sequence[str] = ()) -> Outcome:
    out = root / "runs" / v.name
    out.mkdir(parents=True, exist_ok=True)
    summary_path = out / "summary.json"
    s = _completed(v, root)
    if s is not None:
        return Outcome(v, "completed", "", s["_study"]["wall_s"], s["_study"]["cpu_s"],
                       s["_study"]["peak_rss_mb"], {**s, "_out": str(out)})
    problems = _check(v)
    if problems:
        return Outcome(v, "invalid", problems, summary={"_out": str(out)})
    (out / "scene.toml").write_text(to_toml(v.scene))
    cmd = [sys.executable, "-m", "wavecouple", "run", str(out / "scene.toml"), "--out",
           str(out), *extra_args]
    t0 = time.perf_counter()
    with open(out / "run.log", "w") as log:
        proc = psutil.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        peak = 0
        while True:
            try:
                pid, status, ru = os.wait4(proc.pid, os.WNOHANG)
            except ChildProcessError:
                break
            if pid:
                break
            try:
                tree = [proc, *proc.children(recursive=True)]
                peak = max([peak] + [p.memory_info().rss for p in tree if p.is_running()])
            except psutil.Error:
                pass
            time.sleep(0.2)
    wall = time.perf_counter() - t0
    cpu = ru.ru_utime + ru.ru_stime
    peak = max(peak, ru.ru_maxrss * 1024)
    s = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    s["_study"] = {"wall_s": wall, "cpu_s": cpu, "peak_rss_mb": peak / 2**20,
                   "scene_sha256": scene_hash(v)}
    summary_path.write_text(json.dumps(s, indent=1))
    return Outcome(v, s.get("status", "failed"), s.get("reason", f"exit {status}"), wall, cpu,
                   peak / 2**20, {**s, "_out": str(out)})


def run_all(variants: Sequence[Variant], root: Path, jobs: int,
            progress: Callable[[Outcome], None] | None = None,
            extra_args: Sequence[str] = ()) -> list[Outcome]:
    """Run every variant (at most ``jobs`` at once); results in the variants' order."""
    root.mkdir(parents=True, exist_ok=True)
    start = getattr(progress, "start", None)
    if start is not None:
        start(len(variants))                          # a progress bar learns the total
    results: dict[str, Outcome] = {}
    with ThreadPoolExecutor(max(1, jobs)) as pool:
        futures = {pool.submit(run_one, v, root, extra_args): v.name for v in variants}
        for f in futures:
            o = f.result()
            results[futures[f]] = o
            if progress is not None:
                progress(o)
    return [results[v.name] for v in variants]


def write_csv(path: Path, rows: list[dict[str, Any]]) -> None:
    if not rows:
        path.write_text("")
        return
    keys = list(rows[0])
    with path.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
