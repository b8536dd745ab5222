"""Child processes of ``dualduct sim``: start them, stop them, and make them die with us.

Both ends of that contract live here: the parent (:mod:`harness.sim`) spawns, the children
(``python -m sitl``, ``dualduct proxy``) call :func:`die_with_parent`; so the simulator may
import this module (it is part of the vocabulary shared with :mod:`sitl`).

The parent passes its pid in :data:`PARENT_PID_ENV`; a child started with ``--exit-with-parent``
calls :func:`die_with_parent` first thing, so no SITL or proxy outlives a killed ``dualduct``.
"""

from __future__ import annotations

import ctypes
import os
import signal
import subprocess
import sys
from pathlib import Path

PARENT_PID_ENV = "DUALDUCT_PARENT_PID"  # the pid of the parent that spawned us


def spawn(cmd: list[str], out: Path) -> subprocess.Popen:
    """A child process writing to ``out``; it learns our pid to die with us (--exit-with-parent)."""
    env = {**os.environ, "PYTHONUNBUFFERED": "1", PARENT_PID_ENV: str(os.getpid())}
    with open(out, "w") as f:  # the child has its own copy of the descriptor
        return subprocess.Popen(cmd, stdout=f, stderr=subprocess.STDOUT, env=env)


def stop_child(child: subprocess.Popen) -> None:
    """Stop a child: SIGINT (it writes its summary to its .out file), then harder."""
    if child.poll() is None:
        child.send_signal(signal.SIGINT)
        try:
            child.wait(timeout=5)
        except subprocess.TimeoutExpired:
            child.kill()
            child.wait()


def die_with_parent() -> None:
    """Linux: get SIGTERM when the parent process dies (child processes of ``dualduct sim``).

    The parent may already have died while we were starting (before prctl): then exit now.
    """
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    expected = os.environ.get(PARENT_PID_ENV)
    if expected and expected.isdigit() and os.getppid() != int(expected):
        sys.exit("parent process gone before start-up finished")
