"""PX4 rules in process: which SET_POSITION_TARGET_LOCAL_NED is an offboard signal, the
remedies the autopilot gives for PX4's refusal texts, and the keepalive's schedule."""

from __future__ import annotations

import math

import pytest

from autopilot.link.command_client import CommandError, CommandResult, remedy
from autopilot.vehicle.airframe import load_airframe
from autopilot.wire.endpoint import mavlink
from autopilot.wire.output_profiles import Px4ActuatorSet
from sitl.flight_controller.px4_outputs import setpoint_keepalive
from sitl.flight_controller.reporting import statustext_chunks

pytestmark = pytest.mark.unit
M = mavlink
MAV = M.MAVLink(None, srcSystem=1, srcComponent=M.MAV_COMP_ID_ONBOARD_COMPUTER)
ALL_IGNORED = 0b0000_1111_1111_1111 & ~M.POSITION_TARGET_TYPEMASK_FORCE_SET


def target(mask: int, frame: int = M.MAV_FRAME_LOCAL_NED, value: float = 0.0):
    return MAV.set_position_target_local_ned_encode(0, 1, 1, frame, mask, *([value] * 11))


def test_the_profiles_keepalive_is_an_offboard_signal_and_goes_out_at_10_hz() -> None:
    profile = Px4ActuatorSet(load_airframe("default"))
    sent = [t for t in range(0, 1_000_000, 4000) if profile.keepalive(MAV, t)]
    assert sent == list(range(0, 1_000_000, 100_000))  # every 0.1 s of state time
    assert setpoint_keepalive(profile.keepalive(MAV, 2_000_000)[0]) is None
    stuck = [bool(profile.keepalive(MAV, 2_000_000)) for _ in range(50)]  # time stands still
    assert stuck.count(True) == 2  # still every 25 answers


@pytest.mark.parametrize(("mask", "frame", "value", "why"), [
    (ALL_IGNORED, M.MAV_FRAME_LOCAL_NED, 0.0, "SET_POSITION_TARGET_LOCAL_NED invalid"),
    (ALL_IGNORED & ~M.POSITION_TARGET_TYPEMASK_VX_IGNORE, M.MAV_FRAME_LOCAL_NED, math.nan,
     "SET_POSITION_TARGET_LOCAL_NED invalid"),  # a used field must be finite
    (ALL_IGNORED & ~M.POSITION_TARGET_TYPEMASK_X_IGNORE, M.MAV_FRAME_BODY_NED, 0.0,
     "SET_POSITION_TARGET_LOCAL_NED invalid"),  # BODY_NED takes no position
    (0, M.MAV_FRAME_GLOBAL, 0.0, "SET_POSITION_TARGET_LOCAL_NED coordinate frame 0 unsupported"),
    (ALL_IGNORED & ~M.POSITION_TARGET_TYPEMASK_AX_IGNORE | M.POSITION_TARGET_TYPEMASK_FORCE_SET,
     M.MAV_FRAME_LOCAL_NED, 0.0, "SET_POSITION_TARGET_LOCAL_NED force not supported"),
    (ALL_IGNORED & ~M.POSITION_TARGET_TYPEMASK_Z_IGNORE, M.MAV_FRAME_LOCAL_NED, 0.0, None),
    (ALL_IGNORED & ~M.POSITION_TARGET_TYPEMASK_VZ_IGNORE, M.MAV_FRAME_BODY_NED, 0.0, None),
])
def test_which_position_targets_publish_offboard_control_mode(mask, frame, value, why) -> None:
    assert setpoint_keepalive(target(mask, frame, value)) == why


def test_px4s_long_texts_are_chunked_and_the_refusal_names_what_to_change() -> None:
    text = "Preflight Fail: No connection to the ground control station"
    chunks = statustext_chunks(M.MAV_SEVERITY_CRITICAL, text, 7)
    assert [(c.id, c.chunk_seq) for c in chunks] == [(7, 0), (7, 1)]
    assert "".join(c.text for c in chunks) == text
    err = CommandError(CommandResult.TEMPORARILY_REJECTED, M.MAV_CMD_COMPONENT_ARM_DISARM,
                       f"{text}; Arming denied: Resolve system health failures first",
                       "arming refused")
    assert err.remedy == remedy(text) and "COM_RC_IN_MODE=4" in str(err)
    assert remedy("Arming denied! vehicle not level (25 deg)") is None
