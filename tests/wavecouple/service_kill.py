"""Killing one service of a running ``wavecouple run``: the check the run tests share."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import psutil

from wavecouple import run as runmod


def kill_fails_the_run(proc: subprocess.Popen, service: psutil.Process, name: str, out: Path,
                       wait_s: float) -> None:
    """SIGKILL ``service``, a child of the run ``proc``: the run ends within 5 s, failed,
    and out/summary.json names the service that died."""
    t0 = time.monotonic()
    os.kill(service.pid, signal.SIGKILL)
    proc.wait(wait_s)
    assert time.monotonic() - t0 < 5.0
    assert proc.returncode == runmod.EXIT_FAILED
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "failed" and f"service '{name}' died" in s["reason"]
