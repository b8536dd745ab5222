"""The lockstep handshake on its own: no sockets, the wall time passed in.

Each test publishes states by hand (``published``), judges answers (``answer``) and asks what
is due at chosen wall times (``poll``), as the flight controller's main loop does.
"""

from __future__ import annotations

import pytest

from sitl.clock import SimClock
from sitl.flight_controller.lockstep import BOOT_RESEND_S, Answer, Due, Lockstep

pytestmark = pytest.mark.unit

RATE_HZ = 1000.0
RESEND_S = 0.05
TIMEOUT_S = 1.0
JUST = 1e-6  # s, "just after" a deadline, clear of floating-point rounding


def running(now: float = 0.0) -> Lockstep:
    """A handshake that has published the state of t = 0 at wall time ``now``."""
    ls = Lockstep(SimClock(RATE_HZ), RESEND_S, TIMEOUT_S)
    ls.start(now, 0)
    ls.published(0, read=0, now=now)
    return ls


def ticked(now: float, state_usec: int = 20_000) -> Lockstep:
    """A handshake whose first tick came at wall time ``now``, with the next state out."""
    ls = running()
    assert ls.answer(0, read=1) is Answer.TICK
    ls.tick(now)
    ls.published(state_usec, read=0, now=now)
    return ls


def test_the_answer_stamped_with_the_published_state_ticks() -> None:
    ls = ticked(now=0.5, state_usec=20_000)
    assert ls.answer(20_000, read=1) is Answer.TICK
    assert not ls.tick(0.51)
    assert (ls.ticks, ls.stale, ls.answered, ls.started) == (2, 0, True, True)


def test_an_answer_to_an_older_state_is_stale_and_the_right_one_still_ticks() -> None:
    ls = ticked(now=0.5, state_usec=40_000)
    assert ls.answer(20_000, read=1) is Answer.STALE
    assert (ls.stale, ls.answered) == (1, False)
    assert ls.answer(40_000, read=1) is Answer.TICK


def test_a_duplicate_after_the_tick_is_stale() -> None:
    ls = ticked(now=0.5, state_usec=20_000)
    assert ls.answer(20_000, read=1) is Answer.TICK
    ls.tick(0.51)
    assert ls.answer(20_000, read=1) is Answer.STALE
    assert ls.answer(0, read=1) is Answer.STALE  # unstamped: the state has had its answer
    assert (ls.ticks, ls.stale) == (2, 2)


def test_the_first_unstamped_answer_ticks_and_its_duplicate_is_stale() -> None:
    ls = running()
    assert ls.answer(0, read=1) is Answer.TICK
    ls.tick(0.01)
    assert ls.answer(0, read=1) is Answer.STALE
    ls.published(20_000, read=0, now=0.01)
    assert ls.answer(0, read=1) is Answer.TICK  # first since the next publication


def test_nothing_answers_before_a_state_is_published() -> None:
    ls = Lockstep(SimClock(RATE_HZ), RESEND_S, TIMEOUT_S)
    assert ls.answer(0, read=1) is Answer.STALE
    assert ls.stale == 1


def test_before_the_first_tick_the_boot_state_is_re_sent_and_never_falls_back() -> None:
    ls = running(now=10.0)
    assert ls.resend_wait(10.0) == pytest.approx(BOOT_RESEND_S)
    assert ls.poll(10.0 + BOOT_RESEND_S - JUST, 0) is Due.NOTHING
    assert ls.poll(10.0 + BOOT_RESEND_S + JUST, 0) is Due.BOOT_RESEND
    assert ls.poll(10.0 + 1.5 * BOOT_RESEND_S, 0) is Due.NOTHING  # counted from the re-send
    assert ls.poll(10.0 + 100 * TIMEOUT_S, 0) is Due.BOOT_RESEND
    assert not ls.fallback and ls.resends == 0  # boot re-sends are not lost states


def test_an_unanswered_state_is_re_sent_after_the_resend_interval() -> None:
    ls = ticked(now=1.0)
    assert ls.resend_wait(1.0 + 0.4 * RESEND_S) == pytest.approx(0.6 * RESEND_S)
    assert ls.poll(1.0 + RESEND_S - JUST, 20) is Due.NOTHING
    assert ls.poll(1.0 + RESEND_S + JUST, 20) is Due.RESEND
    assert ls.resends == 1
    assert ls.poll(1.0 + 1.5 * RESEND_S, 20) is Due.NOTHING  # the next one counts from here
    assert ls.poll(1.0 + 2.0 * RESEND_S + 2 * JUST, 20) is Due.RESEND
    assert ls.resends == 2


def test_the_wait_for_an_answer_starts_when_the_state_went_out() -> None:
    """A SITL descheduled between the tick and the publication it draws: the companion's
    time to answer (re-send, fallback) counts from the publication, not from the tick."""
    ls = running()
    assert ls.answer(0, read=1) is Answer.TICK
    ls.tick(1.0)
    ls.published(20_000, read=1, now=1.0 + 2 * TIMEOUT_S)  # the SITL stalled in between
    assert ls.poll(1.0 + 2 * TIMEOUT_S + JUST, 20) is Due.NOTHING
    assert ls.poll(1.0 + 2 * TIMEOUT_S + RESEND_S + JUST, 20) is Due.RESEND
    assert not ls.fallback


def test_an_answered_state_is_not_re_sent() -> None:
    ls = ticked(now=1.0, state_usec=20_000)
    ls.answer(20_000, read=1)
    ls.tick(1.0)
    assert ls.poll(1.0 + 0.9 * TIMEOUT_S, 40) is Due.NOTHING
    assert ls.resends == 0


def test_silence_beyond_the_timeout_falls_back_to_real_time_and_an_answer_resumes() -> None:
    ls = ticked(now=1.0, state_usec=20_000)
    assert ls.poll(1.0 + TIMEOUT_S - JUST, 20) is Due.RESEND  # not yet the fallback
    assert ls.poll(1.0 + TIMEOUT_S + JUST, 20) is Due.FALLBACK
    assert ls.realtime and ls.fallback
    assert ls.poll(5.0, 20) is Due.NOTHING  # real time: no re-sends
    assert ls.answer(20_000, read=1) is Answer.NONE  # answers the state from before the fallback
    ls.published(500_000, read=0, now=5.0)  # real-time pacing publishes the next state
    assert ls.answer(20_000, read=1) is Answer.NONE  # an old answer is obeyed but does not resume
    assert ls.answer(500_000, read=1) is Answer.TICK
    assert ls.tick(5.0)  # the tick ends the fallback
    assert not ls.realtime and ls.stale == 0


def test_real_time_pacing_follows_the_wall_clock_from_where_it_started() -> None:
    ls = ticked(now=1.0)
    ls.poll(3.0, 700)  # falls back at wall 3.0 s, step 700
    assert ls.pacing_step(3.25) == 700 + round(0.25 * RATE_HZ)
    assert ls.pacing_wait(3.0, 710) == pytest.approx(0.01)
    assert ls.pacing_wait(3.0, 700 + 10 * round(RATE_HZ)) == pytest.approx(0.05)  # capped
    assert ls.pacing_wait(4.0, 710) == 0.0  # overdue


def test_disabled_the_handshake_never_ticks_and_paces_in_real_time() -> None:
    ls = Lockstep(SimClock(RATE_HZ), RESEND_S, TIMEOUT_S, enabled=False)
    ls.start(2.0, 0)
    ls.published(0, read=0, now=2.0)
    assert ls.realtime
    assert ls.answer(0, read=1) is Answer.NONE
    assert ls.poll(100.0, 0) is Due.NOTHING
    assert ls.pacing_step(2.5) == round(0.5 * RATE_HZ)
    assert (ls.ticks, ls.stale, ls.resends) == (0, 0, 0)


def test_an_unstamped_command_read_with_the_one_that_drew_the_state_does_not_answer_it() -> None:
    """What one read brought was waiting before the state it drew went out: an unstamped
    command behind the answer (a duplicate, or a failsafe command the companion sent while
    the SITL was slow) cannot answer that state; one in a later read does."""
    ls = running()  # the boot state went out while read 0 was handled
    assert ls.answer(0, read=1) is Answer.TICK
    ls.tick(0.01)
    ls.published(20_000, read=1, now=0.01)  # drawn by the answer of read 1
    assert ls.answer(0, read=1) is Answer.STALE
    assert ls.answer(20_000, read=1) is Answer.TICK  # a stamp says which state it answers
    ls.tick(0.02)
    ls.published(40_000, read=1, now=0.02)
    assert ls.answer(0, read=2) is Answer.TICK
    assert ls.stale == 1
