"""Simulation time of the SITL as an integer count of physics steps, and the lockstep frames.

Keeping time as a step count makes every schedule (stream publication, failsafe deadline,
control period) exact and the lockstep run bit-for-bit repeatable; floats only appear when a
time is reported (``time_boot_ms``, ``time_usec``) or compared with the wall clock.

:class:`Frames` is the one owner of lockstep's counting, as the frame counter of ArduPilot's
JSON SITL backend is: the state the SITL publishes opens a frame, only the command that
answers that frame lets the plant run, and it runs one control period. The MAVLink lockstep
(:mod:`sitl.flight_controller.lockstep`, which adds the wall-clock re-sends and fallback) and
the in-process engine (:mod:`harness.inprocess`) both count with it, so the two step the plant
through the same periods.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

DEFAULT_CONTROL_PERIOD_S = 0.02  # s, the lockstep period while the companion's state stream is off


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


def period_steps(clock: SimClock, state_interval: int | None) -> int:
    """Physics steps of the next control period: the interval [steps] of the state stream the
    companion answers, or :data:`DEFAULT_CONTROL_PERIOD_S` while that stream is off (None or
    0)."""
    return state_interval if state_interval else clock.steps(DEFAULT_CONTROL_PERIOD_S)


class Frames:
    """The lockstep frame and period counter on a :class:`SimClock`.

    A frame is one published companion state, named by its stamp (the ``time_usec`` an
    answering command carries). The cycle, for both engines:

    1. :meth:`published` opens the frame of a new state;
    2. :meth:`answers` says whether a command answers it (a stamped command by its stamp; an
       unstamped one when it came in a later read of the companion link than the one being
       handled when the state went out), and says so once: after :meth:`tick` the frame is
       answered and any further command is a duplicate or late;
    3. :meth:`tick` records the answer, :meth:`next_period` starts a period of
       :func:`period_steps` physics steps and returns the step at which it is
       :attr:`complete`;
    4. a period that ends on a slot publishing no new state (the sample went out already,
       docs/firmware/px4.md PX4-ST-3) runs on with :meth:`next_period` and no frame: one answer
       can cover several periods.

    Parameters
    ----------
    clock : SimClock
        The simulation time the periods are counted on (the caller steps it).
    """

    def __init__(self, clock: SimClock) -> None:
        self.clock = clock
        self.ticks = 0  # frames answered
        self.periods = 0  # control periods started (a tick's, and those over held slots)
        self.stamp_usec = 0  # us, stamp of the last published frame's state
        self.answered = True  # the last published frame has had its answer
        self.end_step = clock.step  # the step at which the current period is complete
        self._published_read = 0  # the companion link's read being handled at publication

    def published(self, stamp_usec: int, read: int = 0) -> None:
        """A new state of stamp ``stamp_usec`` [us] went out while the companion link's read
        number ``read`` was being handled: a frame waiting for its answer."""
        self.answered = False
        self.stamp_usec = stamp_usec
        self._published_read = read

    def answers(self, stamp: int, read: int = 0) -> bool:
        """True when a command of ``time_usec`` ``stamp`` [us] (0: unstamped), brought by read
        number ``read``, answers the published frame, which has not had its answer."""
        if self.answered:
            return False
        return stamp == self.stamp_usec if stamp else read > self._published_read

    def release(self) -> None:
        """Give up waiting for the published frame: only a frame published from now on can be
        answered (the real-time fallback)."""
        self.answered = True

    def tick(self) -> None:
        """The published frame was answered."""
        self.answered = True
        self.ticks += 1

    def next_period(self, steps: int) -> int:
        """Start a control period of ``steps`` physics steps from now; returns the step at
        which it is complete."""
        self.periods += 1
        self.end_step = self.clock.step + steps
        return self.end_step

    @property
    def complete(self) -> bool:
        """True once the clock has reached the end of the current period."""
        return self.clock.step >= self.end_step
