"""The peer benchmarks' background load (PEERS_BG_SPIN=1), imported by the scripts beside
it; like them it needs nothing from the project."""

from __future__ import annotations

import os
import subprocess
import sys


def start_bg_spin() -> subprocess.Popen | None:
    """PEERS_BG_SPIN=1: run a nice-19 busy loop (self-terminating after 900 s) so
    the 2 vCPUs never enter haltpoll idle; shows the VM idle-wakeup cost."""
    if os.environ.get("PEERS_BG_SPIN", "0") != "1":
        return None
    code = "import os,time\nos.nice(19)\nt=time.time()+900\nwhile time.time()<t: pass"
    return subprocess.Popen([sys.executable, "-c", code])
