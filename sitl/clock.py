"""Simulation time of the SITL as an integer count of physics steps.

Keeping time as a step count makes every schedule (stream publication, failsafe deadline,
control period) exact and the lockstep run bit-for-bit repeatable; floats only appear when a
time is reported (``time_boot_ms``, ``time_usec``) or compared with the wall clock.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass
class SimClock:
    """Step counter of a fixed-rate plant.

    Parameters
    ----------
    rate_hz : float
        Physics rate (1 kHz by default in the scenarios).
    """

    rate_hz: float
    step: int = 0

    @property
    def dt(self) -> float:
        """Physics step [s]."""
        return 1.0 / self.rate_hz

    @property
    def seconds(self) -> float:
        """Simulation time [s]."""
        return self.step / self.rate_hz

    @property
    def time_boot_ms(self) -> int:
        """Simulation time as MAVLink ``time_boot_ms`` (uint32, wraps after 49 days)."""
        return (self.time_usec // 1000) & 0xFFFFFFFF

    @property
    def time_usec(self) -> int:
        """Simulation time as MAVLink ``time_usec``."""
        if float(self.rate_hz).is_integer():
            return self.step * 1_000_000 // round(self.rate_hz)
        return int(self.step * 1e6 / self.rate_hz)

    def steps(self, seconds: float) -> int:
        """Whole steps nearest to a duration, at least one."""
        return max(1, round(seconds * self.rate_hz))

    def steps_ceil(self, seconds: float) -> int:
        """Smallest whole number of steps covering a duration (0 for 0)."""
        return max(0, math.ceil(seconds * self.rate_hz - 1e-9))
