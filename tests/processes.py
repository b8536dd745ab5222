"""What the process-level tests share: the repository, the environment children run in, the
``dualduct`` command, tlog reading and stopping children."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path
from typing import Any

from pymavlink import mavutil

ROOT = Path(__file__).resolve().parents[1]
ENV = dict(os.environ, PYTHONPATH=str(ROOT))


def dualduct(*args: str, timeout: float = 300.0) -> subprocess.CompletedProcess:
    """Run ``python -m autopilot ARGS`` from the repository root, capturing its output."""
    return subprocess.run([sys.executable, "-m", "autopilot", *args], capture_output=True,
                          text=True, timeout=timeout, env=ENV, cwd=ROOT)


def read_tlog(path: Path) -> list[Any]:
    """Every message of a tlog, read by pymavlink's own reader."""
    log = mavutil.mavlink_connection(str(path))
    out = []
    while (m := log.recv_match()) is not None:
        out.append(m)
    return out


def stop(*procs: subprocess.Popen) -> None:
    """Kill whichever of the children still run, and reap them."""
    for p in procs:
        if p.poll() is None:
            p.kill()
            p.wait()
