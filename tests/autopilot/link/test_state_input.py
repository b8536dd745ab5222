"""autopilot.link.state_input: the latest ATTITUDE with the latest LOCAL_POSITION_NED.

Messages are built with pymavlink's dialect and packed by a flight controller's MAVLink
instance (system 1, component 1), as the link would hand them over.
"""

from __future__ import annotations

import math

import pytest

from autopilot.link.state_input import MAX_POSITION_AGE_S, REBOOT_BACKSTEP_S, StateAssembler
from autopilot.types import VehicleState
from autopilot.wire.endpoint import mavlink

pytestmark = pytest.mark.unit

M = mavlink
FC = M.MAVLink(None, srcSystem=1, srcComponent=1)
VELOCITY = (1.0, -2.0, 0.5)  # m/s NED


def attitude(ms: int, yaw: float = 0.3, sender: M.MAVLink = FC) -> M.MAVLink_message:
    msg = M.MAVLink_attitude_message(ms, 0.1, -0.2, yaw, 0.01, 0.02, 0.03)
    msg.pack(sender)
    return msg


def position(ms: int, x: float = 10.0) -> M.MAVLink_message:
    msg = M.MAVLink_local_position_ned_message(ms, x, 5.0, -2.0, *VELOCITY)
    msg.pack(FC)
    return msg


def feed(assembler: StateAssembler, *msgs: M.MAVLink_message) -> list[VehicleState]:
    return [s for m in msgs if (s := assembler.add(m)) is not None]


def test_a_position_stamped_apart_is_extrapolated_to_the_attitudes_stamp() -> None:
    a = StateAssembler()
    (state,) = feed(a, position(997), attitude(1000))
    assert state.t == 1.0  # stamped by the attitude
    assert state.position == pytest.approx((10.0 + 0.003, 5.0 - 0.006, -2.0 + 0.0015))
    assert state.velocity == VELOCITY
    assert state.attitude == (0.1, -0.2, 0.3) and state.rates == (0.01, 0.02, 0.03)
    assert a.position_age_s == pytest.approx(0.003)
    # a position newer than the attitude goes back to the attitude's stamp
    (state,) = feed(a, position(1010), attitude(1004))
    assert state.position[0] == pytest.approx(10.0 - 0.006)
    assert a.position_age_s == pytest.approx(-0.006)


def test_one_state_per_new_attitude_with_position_at_half_the_rate() -> None:
    a = StateAssembler()
    msgs = []
    for k in range(20):  # attitude every 4 ms, position every 8 ms stamped 3 ms earlier
        if k % 2 == 0:
            msgs.append(position(4 * k - 3 if k else 0))
        msgs.append(attitude(4 * k))
    states = feed(a, *msgs)
    assert [round(s.t * 1000) for s in states] == [4 * k for k in range(20)]
    ages = [round(age * 1000) for age in _ages(msgs)]
    assert ages[:2] == [0, 4] and set(ages[2:]) == {3, 7}  # with a new position, the next
    assert a.rejected == {} and a.repeats == 0


def _ages(msgs: list[M.MAVLink_message]) -> list[float]:
    a = StateAssembler()
    out = []
    for m in msgs:
        if a.add(m) is not None:
            out.append(a.position_age_s)
    return out


def test_no_state_before_a_position_or_with_a_stale_one_and_both_are_counted() -> None:
    a = StateAssembler()
    assert feed(a, attitude(1000)) == []
    assert a.rejected == {"no_position": 1}
    limit_ms = round(MAX_POSITION_AGE_S * 1000)
    assert len(feed(a, position(1000), attitude(1000 + limit_ms))) == 1  # at the limit: fine
    assert feed(a, attitude(1001 + limit_ms)) == []
    assert a.rejected["stale_position"] == 1
    assert len(feed(a, position(1100), attitude(1102))) == 1  # fresh again
    tight = StateAssembler(max_position_age_s=0.002)
    assert feed(tight, position(1000), attitude(1003)) == []
    assert tight.rejected == {"stale_position": 1}


def test_a_re_sent_attitude_is_a_repeat_whatever_the_position_does() -> None:
    a = StateAssembler()
    assert len(feed(a, position(996), attitude(1000))) == 1
    # lockstep re-sends the state it waits for: ATTITUDE and LOCAL_POSITION_NED again
    assert feed(a, attitude(1000), position(996), position(1000), attitude(1000)) == []
    assert a.repeats == 2 and a.rejected == {}
    (state,) = feed(a, attitude(1004))
    assert state.t == 1.004 and a.position_age_s == pytest.approx(0.004)


def test_an_attitude_before_any_state_is_not_a_repeat_when_re_sent() -> None:
    """The lockstep boot state: ATTITUDE first, no position yet; its re-send makes the state."""
    a = StateAssembler()
    assert feed(a, attitude(0), position(0)) == []
    (state,) = feed(a, attitude(0))
    assert state.t == 0.0 and a.repeats == 0 and a.rejected == {"no_position": 1}


def test_an_older_attitude_is_old_and_a_restarted_clock_is_a_reboot() -> None:
    a = StateAssembler()
    feed(a, position(600_000), attitude(600_000))
    assert feed(a, attitude(599_990)) == []  # reordered
    assert a.rejected == {"old": 1} and a.reboots == 0
    older_position = position(599_995, x=99.0)
    assert feed(a, older_position, attitude(600_004))[0].position[0] == pytest.approx(10.004)
    assert a.rejected["old_position"] == 1  # the older position was not taken
    # a step back of the reboot threshold is still reordering
    assert feed(a, attitude(600_004 - round(REBOOT_BACKSTEP_S * 1000))) == []
    assert a.rejected["old"] == 2 and a.reboots == 0
    # reboot: time_boot_ms starts again; the old clock's position is no use
    back = 5_000
    assert feed(a, attitude(back)) == []
    assert a.reboots == 1 and a.rejected["stale_position"] == 1
    (state,) = feed(a, position(back + 2), attitude(back + 4))
    assert state.t == pytest.approx((back + 4) / 1000)
    assert a.last_time_ms == back + 4


def test_foreign_and_non_finite_messages_never_make_a_state() -> None:
    a = StateAssembler()
    gcs = M.MAVLink(None, srcSystem=255, srcComponent=190)
    feed(a, position(1000))
    assert feed(a, attitude(1004, sender=gcs), attitude(1008, yaw=math.nan)) == []
    assert a.rejected == {"source": 1, "non_finite": 1}
    assert len(feed(a, attitude(1012))) == 1
