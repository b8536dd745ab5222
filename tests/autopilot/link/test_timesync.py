"""The autopilot's view of the flight controller's clock (:mod:`autopilot.link.timesync`):
PX4's offset filter, TIMESYNC round trips, publication stamps and the age of a state, fed
hand-made messages (no sockets)."""

from __future__ import annotations

import math
import random
from typing import Any

import pytest

from autopilot.link.timesync import (
    CONVERGENCE_WINDOW,
    MAX_AGE_S,
    MAX_CONSECUTIVE_HIGH_DEVIATION,
    FcClock,
    OffsetFilter,
)
from autopilot.wire.dialect import mavlink
from sitl.clock import SimClock
from sitl.flight_controller.lockstep import Lockstep

M = mavlink
FC_AHEAD_NS = 5_000_000_000  # the FC's boot clock minus ours in these tests


def _from_fc(msg: Any, system: int = 1, component: int = 1) -> Any:
    """``msg`` as received from ``system``/``component`` (its header filled in)."""
    mav = M.MAVLink(None, srcSystem=system, srcComponent=component)
    msg.pack(mav)
    return msg


def _round_trip(clock: FcClock, sent_s: float, out_s: float, back_s: float) -> None:
    """One request at our ``sent_s``, answered by the FC after ``out_s``, back ``back_s``
    later: tc1 is the FC's clock when it answered."""
    request = clock.request(sent_s)
    tc1 = round((sent_s + out_s) * 1e9) + FC_AHEAD_NS
    clock.read([_from_fc(M.MAVLink_timesync_message(tc1, request.ts1))], sent_s + out_s + back_s)


# -- PX4's filter ---------------------------------------------------------------------------

def test_the_first_sample_sets_the_offset_and_noisy_ones_converge_to_it() -> None:
    f = OffsetFilter()
    assert not f.synced and f.update(1e6) and f.synced and f.offset_ns == 1e6
    rng = random.Random(1)
    for _ in range(2000):
        f.update(2e6 + rng.gauss(0.0, 2e5))  # the true offset moved to 2 ms: +-0.2 ms noise
    assert f.converged and f.offset_ns == pytest.approx(2e6, abs=5e4)  # a quarter of it


def test_after_convergence_far_samples_are_not_used_until_eleven_in_a_row_reset_it() -> None:
    f = OffsetFilter()
    for _ in range(CONVERGENCE_WINDOW):
        f.update(0.0)
    assert f.converged
    jump = 1e9  # 1 s: a time jump on the other side
    for _ in range(MAX_CONSECUTIVE_HIGH_DEVIATION):
        assert not f.update(jump)
    assert f.offset_ns == pytest.approx(0.0) and f.deviations == MAX_CONSECUTIVE_HIGH_DEVIATION
    assert not f.update(jump) and f.resets == 1 and not f.synced  # the eleventh resets
    assert f.update(jump) and f.offset_ns == jump  # and the new clock is taken at once


# -- round trips ------------------------------------------------------------------------------

def test_round_trips_give_the_fc_clock_and_a_state_its_age() -> None:
    clock = FcClock(lockstep=False)
    t = 100.0
    for _ in range(20):  # 1 ms out, 1 ms back
        _round_trip(clock, t, 0.001, 0.001)
        t += 0.1
    assert clock.filter.sequence == 20
    assert clock.filter.offset_ns == pytest.approx(FC_AHEAD_NS, abs=1e3)
    clock.read([], t)
    sample_ms = (round(t * 1e9) + FC_AHEAD_NS) // 1_000_000 - 8  # sampled 8 ms ago
    assert clock.age_s(sample_ms) == pytest.approx(0.008, abs=0.001)


def test_requests_go_out_at_10_hz_once_the_fc_is_heard_and_never_in_lockstep() -> None:
    sent: list[Any] = []
    clock = FcClock(lockstep=False)
    heartbeat = _from_fc(M.MAVLink_heartbeat_message(2, 12, 0, 0, 3, 3))
    clock.read([], 1.0, sent.append)  # nothing heard yet
    for t in (1.01, 1.05, 1.12, 1.15, 1.23):
        clock.read([heartbeat], t, sent.append)
    assert [(m.tc1, m.ts1) for m in sent] == [(0, 1_010_000_000), (0, 1_120_000_000),
                                             (0, 1_230_000_000)]
    lockstep = FcClock(lockstep=True)
    lockstep.read([heartbeat], 1.0, sent.append)
    assert len(sent) == 3 and lockstep.requests == 0


def test_slow_foreign_and_broken_answers_are_rejected_and_counted() -> None:
    clock = FcClock(lockstep=False)
    _round_trip(clock, 10.0, 0.008, 0.004)  # 12 ms round trip: PX4's 10 ms limit
    ours = clock.request(11.0)
    clock.read([_from_fc(M.MAVLink_timesync_message(123, 999)),  # answers nobody's request
                _from_fc(M.MAVLink_timesync_message(-5, ours.ts1))], 11.001)
    late = clock.request(12.0)
    broken = _from_fc(M.MAVLink_timesync_message(1, late.ts1))
    broken.tc1 = math.nan  # what a broken decoder could hand over
    clock.read([broken], 12.001)
    assert dict(clock.rejected) == {"rtt": 1, "foreign": 1, "bad": 2}
    assert not clock.filter.synced
    answer = _from_fc(M.MAVLink_timesync_message(7, late.ts1))
    clock.read([answer], 12.002)
    assert clock.filter.synced
    clock.read([answer], 12.003)
    assert clock.rejected["foreign"] == 2  # one answer per request: a second is not ours


def test_only_the_flight_controllers_messages_tell_its_clock() -> None:
    clock = FcClock(lockstep=True)
    gcs = _from_fc(M.MAVLink_servo_output_raw_message(5_000_000, 0, *[1500] * 16),
                   system=255, component=190)
    clock.read([gcs], 0.0)
    assert clock.age_s(4990) == 0.0 and clock.clamped["unknown"] == 1


# -- publication stamps: lockstep, and a real-time FC without TIMESYNC --------------------

def _servo(usec: int) -> Any:
    return _from_fc(M.MAVLink_servo_output_raw_message(usec & 0xFFFFFFFF, 0, *[1500] * 16))


def _feedback(usec: int) -> Any:
    return _from_fc(M.MAVLink_actuator_output_status_message(usec, 0, [0.0] * 32))


def test_lockstep_age_is_the_newest_publication_stamp_of_the_read_less_the_sample() -> None:
    clock = FcClock(lockstep=True)
    assert not clock.request_due(0.0)  # no round trips against a lockstep simulator
    clock.read([_feedback(1_000_000), _servo(1_004_000)], 0.0)  # the state's read
    assert clock.age_s(996) == pytest.approx(0.008)
    clock.read([], 1.0)  # a read without a stamp keeps the last age measured
    assert clock.age_s(1000) == pytest.approx(0.008)
    clock.read([_from_fc(M.MAVLink_timesync_message(0, 1_010_000_000))], 2.0)  # the FC's
    assert clock.age_s(1006) == pytest.approx(0.004)  # own request: ts1 [ns]


def test_a_real_time_fc_without_timesync_gives_the_age_from_its_publication_stamps() -> None:
    clock = FcClock(lockstep=False)
    clock.read([_servo(2_000_000)], 50.0)
    assert clock.age_s(1995) == pytest.approx(0.005)
    clock.read([], 50.010)  # 10 ms later by our clock: the FC's ran on as much
    assert clock.age_s(2002) == pytest.approx(0.008)


def test_the_wrapped_servo_clock_is_unwrapped_near_the_states() -> None:
    clock = FcClock(lockstep=True)
    wrap = 2 ** 32
    clock.read([_feedback(wrap - 2000)], 0.0)
    clock.age_s((wrap - 10_000) // 1000)
    clock.read([_servo(wrap + 4704)], 1.0)  # time_usec has wrapped to 4704
    assert clock.age_s((wrap + 4704) // 1000 - 8) == pytest.approx(0.008)


def test_ages_are_clamped_counted_and_implausible_stamps_refused() -> None:
    clock = FcClock(lockstep=True)
    clock.read([_feedback(10_000)], 0.0)
    assert clock.age_s(20) == 0.0 and clock.clamped["negative"] == 1  # sample after now
    clock.read([_feedback(3_000_000)], 1.0)
    assert clock.age_s(1000) == MAX_AGE_S and clock.clamped["max"] == 1
    unix_ns = 1_700_000_000 * 10 ** 9  # a ts1 of another clock
    clock.read([_from_fc(M.MAVLink_timesync_message(0, unix_ns)), _feedback(1_004_000)], 2.0)
    assert clock.rejected["implausible_stamp"] == 1
    assert clock.age_s(1000) == pytest.approx(0.004)


@pytest.mark.parametrize("lag_s, age_s", [(0.010, 0.008), (0.030, 0.038)])
def test_a_much_older_position_gives_the_state_its_age(lag_s: float, age_s: float) -> None:
    clock = FcClock(lockstep=True)
    clock.read([_feedback(1_000_000)], 0.0)
    assert clock.age_s(992, lag_s) == pytest.approx(age_s)


def test_real_time_tc1_follows_the_wall_clock_between_physics_events() -> None:
    lockstep = Lockstep(SimClock(1000.0), 0.05, 1.0, enabled=False)
    lockstep.start(10.0, 500)  # step 500 = 0.5 s of simulation at wall 10 s
    assert lockstep.pacing_usec(10.0123) == 500_000 + 12_300
