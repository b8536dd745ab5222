"""Waiting for datagrams: a bounded spin before blocking, when there are cores to spin on.

In lockstep the two processes take turns: each waits for the other's datagram, then works. A
blocking ``select`` puts the waiter to sleep, and waking it on another core costs more than the
wait itself (a cross-core UDP round trip is several times a same-core one). Polling for a short,
bounded time before blocking keeps the waiter awake for the answer, which in lockstep comes
within a control step. It only pays when each process has a core of its own: with one core
the spinner steals the time of the process it waits for, and under ``pytest -n N`` the workers
already fill the cores. The spin changes when a process notices data, never what it reads, so
results are the same with it on or off.

:func:`spin_seconds` decides (``DUALDUCT_SPIN_WAIT``: ``on``/``off``/``auto``, which child
processes inherit); :func:`wait_readable` is the one wait both :class:`~autopilot.link.endpoint
.MavLink` and the SITL's main loop use.
"""

from __future__ import annotations

import os
import select
import time
from collections.abc import Mapping, Sequence

from autopilot.config import env_choice

SPIN_ENV = "DUALDUCT_SPIN_WAIT"
"""Environment variable forcing the spin: ``on``, ``off`` or ``auto`` (the default)."""
SPIN_CHOICES = ("auto", "on", "off")
DEFAULT_SPIN_S = 0.002  # s wall, longest spin before blocking (a 250 Hz step is well under it)


def spin_seconds(env: Mapping[str, str] | None = None, cpus: int | None = None) -> float:
    """How long a wait spins before it blocks [s]; 0 for no spin.

    Parameters
    ----------
    env : mapping, optional
        The environment (default ``os.environ``): :data:`SPIN_ENV` forces the choice;
        ``PYTEST_XDIST_WORKER`` (a pytest-xdist worker) turns ``auto`` off.
    cpus : int, optional
        Cores this process may run on (default: its CPU affinity).

    Returns
    -------
    float
        :data:`DEFAULT_SPIN_S` when forced on, or on ``auto`` with at least two cores and no
        xdist worker; else 0.

    Raises
    ------
    ValueError
        :data:`SPIN_ENV` holds something other than :data:`SPIN_CHOICES`.
    """
    env = os.environ if env is None else env
    choice = env_choice(SPIN_ENV, SPIN_CHOICES, env)
    if choice != "auto":
        return DEFAULT_SPIN_S if choice == "on" else 0.0
    if "PYTEST_XDIST_WORKER" in env:
        return 0.0
    if cpus is None:
        cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (
            os.cpu_count() or 1)
    return DEFAULT_SPIN_S if cpus >= 2 else 0.0


def force_spin(choice: str | None) -> None:
    """Set the spin for this process and the children it starts (the ``--spin-wait`` flag).

    Parameters
    ----------
    choice : str or None
        One of :data:`SPIN_CHOICES`; None leaves the environment as it is.
    """
    if choice is None:
        return
    if choice not in SPIN_CHOICES:
        raise ValueError(f"spin wait {choice!r}: expected one of {', '.join(SPIN_CHOICES)}")
    os.environ[SPIN_ENV] = choice


SPIN_HELP = ("spin briefly before blocking on the link: auto (default: on with two or more "
             "cores, off under pytest-xdist), on or off; child processes follow")


def wait_readable(fds: Sequence[int], timeout: float, spin_s: float = 0.0) -> list[int]:
    """The descriptors of ``fds`` with data to read, waiting up to ``timeout`` [s].

    Parameters
    ----------
    fds : sequence of int
        Descriptors (sockets) to watch.
    timeout : float
        Longest wait [s]; 0 polls.
    spin_s : float
        Poll without sleeping for up to this long [s] (bounded by ``timeout``) before a
        blocking wait; 0 blocks at once.

    Returns
    -------
    list of int
        The ready descriptors; empty on timeout or when a descriptor is closed.
    """
    timeout = max(0.0, timeout)
    try:
        if spin_s > 0.0 and timeout > 0.0:
            start = time.perf_counter()
            end = start + min(spin_s, timeout)
            while True:
                ready = select.select(fds, [], [], 0.0)[0]
                now = time.perf_counter()
                if ready or now >= end:
                    break
            if ready:
                return ready
            timeout = max(0.0, timeout - (now - start))
        return select.select(fds, [], [], timeout)[0]
    except (OSError, ValueError):
        return []
