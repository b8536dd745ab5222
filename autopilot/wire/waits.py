"""Waiting for datagrams: a bounded spin before blocking, when there are cores to spin on.

In lockstep the two processes take turns: each waits for the other's datagram, then works. A
blocking ``select`` puts the waiter to sleep, and waking it on another core costs more than the
wait itself (a cross-core UDP round trip is several times a same-core one). Polling for a short,
bounded time before blocking keeps the waiter awake for the answer, which in lockstep comes
within a control step. It only pays when each process has a core of its own: with one core
the spinner steals the time of the process it waits for, and under ``pytest -n N`` the workers
already fill the cores. The spin changes when a process notices data, never what it reads, so
results are the same with it on or off.

:func:`spin_seconds` decides whether to spin at all (``DUALDUCT_SPIN_WAIT``: ``on``/``off``/
``auto``, which child processes inherit); :class:`SpinWait` is the one wait both
:class:`~autopilot.wire.endpoint.MavLink` and the SITL's main loop use, and it stops spinning
by itself where spinning does not catch the data (an overloaded machine, a slow peer).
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
MIN_SPIN_S = 50e-6  # s wall, a shorter spin is not worth it: stop spinning, probe now and then
PAYS_WITHIN_S = 0.0005  # s wall, data caught later than this does not count as a spin that paid
PROBE_EVERY = 100  # waits without a spin after the spin stopped paying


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


class SpinWait:
    """The adaptive spin-before-block wait of one process.

    A wait polls for up to the current spin, then blocks. The spin adapts to whether it pays:
    data that arrives within :data:`PAYS_WITHIN_S` of spinning keeps (or restores) the full
    spin; a spin that ends without data, or catches it only later, halves it, down to nothing
    below :data:`MIN_SPIN_S`. Then only every :data:`PROBE_EVERY`-th wait spins again, in full,
    to probe. So spinning stops where the answer is slow to come: a machine whose other work
    keeps the partner process waiting for a core, a peer paced in real time, the long waits
    between re-sends.

    Parameters
    ----------
    spin_s : float
        Longest spin [s] (:func:`spin_seconds`); 0 never spins.
    """

    def __init__(self, spin_s: float) -> None:
        self.spin_s = spin_s
        self.current = spin_s  # s, the spin of the next wait
        self._probe_in = 0  # waits left before a spin is tried again
        self.caught = 0  # waits whose data came while spinning
        self.missed = 0  # spins that ended without data

    def wait(self, fds: Sequence[int], timeout: float) -> list[int]:
        """The descriptors of ``fds`` with data to read, waiting up to ``timeout`` [s].

        Returns
        -------
        list of int
            The ready descriptors; empty on timeout or when a descriptor is closed.
        """
        spin = self.current if self._probe_in == 0 else 0.0
        if self._probe_in:
            self._probe_in -= 1
        try:
            if spin > 0.0 and timeout > 0.0:
                start = time.perf_counter()
                ready = self._spin(fds, min(spin, timeout))
                took = time.perf_counter() - start
                if ready and took <= PAYS_WITHIN_S:
                    self.caught += 1
                    self.current = self.spin_s
                else:  # nothing, or late: the partner waited for a core we spun on
                    self.missed += 1
                    self._back_off()
                if ready:
                    return ready
                timeout = max(0.0, timeout - took)
            return select.select(fds, [], [], max(0.0, timeout))[0]
        except (OSError, ValueError):
            return []

    @staticmethod
    def _spin(fds: Sequence[int], spin: float) -> list[int]:
        end = time.perf_counter() + spin
        while True:
            ready = select.select(fds, [], [], 0.0)[0]
            if ready or time.perf_counter() >= end:
                return ready

    def _back_off(self) -> None:
        self.current /= 2.0
        if self.current < MIN_SPIN_S:  # the probe spins in full: a slow answer may still come
            self.current = self.spin_s
            self._probe_in = PROBE_EVERY
