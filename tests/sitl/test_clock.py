"""The lockstep frame and period counter (:class:`sitl.clock.Frames`) on its own.

Each test drives the counter as the two engines do: publish a frame, judge commands, tick,
run periods of :func:`~sitl.clock.period_steps` on a :class:`~sitl.clock.SimClock`.
"""

from __future__ import annotations

import pytest

from sitl.clock import DEFAULT_CONTROL_PERIOD_S, Frames, SimClock, period_steps

pytestmark = pytest.mark.unit

RATE_HZ = 1000.0


def test_the_period_is_the_state_streams_interval_or_the_default_while_it_is_off() -> None:
    clock = SimClock(RATE_HZ)
    assert period_steps(clock, 4) == 4
    assert period_steps(clock, None) == period_steps(clock, 0) == 20
    assert period_steps(clock, None) == clock.steps(DEFAULT_CONTROL_PERIOD_S)


def test_only_the_published_frames_stamp_answers_it_and_only_once() -> None:
    frames = Frames(SimClock(RATE_HZ))
    assert not frames.answers(0, read=1)  # nothing published yet
    frames.published(4_000, read=3)
    assert not frames.answers(8_000) and not frames.answers(0, read=3)  # other frame, same read
    assert frames.answers(4_000) and frames.answers(0, read=4)
    frames.tick()
    assert not frames.answers(4_000) and not frames.answers(0, read=4)  # duplicates
    assert (frames.ticks, frames.answered) == (1, True)


def test_a_released_frame_is_answered_by_none() -> None:
    frames = Frames(SimClock(RATE_HZ))
    frames.published(4_000)
    frames.release()
    assert not frames.answers(4_000)
    assert frames.ticks == 0


def test_a_period_is_complete_after_exactly_its_steps() -> None:
    clock = SimClock(RATE_HZ, step=100)
    frames = Frames(clock)
    assert frames.next_period(4) == 104
    for step in range(100, 104):
        clock.step = step
        assert not frames.complete, step
    clock.step = 104
    assert frames.complete


def test_periods_over_held_slots_count_as_periods_not_as_frames() -> None:
    """Ten frames, every third period on a slot with no new state (PX4-ST-3): the counter
    tells ticks from periods, and the clock ends where the periods add up."""
    clock = SimClock(RATE_HZ, step=1000)  # stamps from 1 s: none is 0, "unstamped"
    frames = Frames(clock)
    held = 0
    for frame in range(10):
        frames.published(clock.time_usec)
        assert frames.answers(clock.time_usec)
        frames.tick()
        for _ in range(2 if frame % 3 == 2 else 1):  # the answer covers a held slot too
            frames.next_period(period_steps(clock, 4))
            while not frames.complete:
                clock.step += 1
        held += frame % 3 == 2
    assert (frames.ticks, frames.periods, held) == (10, 13, 3)
    assert clock.step == 1000 + 13 * 4 and frames.end_step == clock.step
