"""ArduPilot's rules one module at a time, in process: RC input, servo outputs, modes, the
``ardupilot-rc-override`` encoding and the refusal advice (the personality over MAVLink:
tests/sitl/flight_controller/test_ardupilot_personality.py)."""

from __future__ import annotations

from typing import Any

import pytest

from autopilot.link.command_client import remedy
from autopilot.vehicle.airframe import load_airframe
from autopilot.wire.endpoint import mavlink
from autopilot.wire.output_profiles import output_profile
from sitl.flight_controller.ardupilot_modes import decode_mode_request
from sitl.flight_controller.ardupilot_params import COPTER_PARAMETERS
from sitl.flight_controller.rc_input import RcInputs, override_values
from sitl.flight_controller.servos import ServoOutputs, servo_controls

M = mavlink
DEFAULTS = {name: value for name, value, _ in COPTER_PARAMETERS}


def params(**changes: float) -> dict[str, float]:
    out = dict(DEFAULTS)
    out.update(changes)
    return out


def override(sysid: int, chans: list[int]) -> Any:
    """An RC_CHANNELS_OVERRIDE from ``sysid`` with chan1..18 = ``chans``."""
    mav = M.MAVLink(None, srcSystem=sysid)
    msg = mav.rc_channels_override_encode(1, 1, *chans)
    msg._header = M.MAVLink_header(msg.id, srcSystem=sysid)  # as received from sysid
    return msg


IGNORE_LOW, IGNORE_HIGH = [65535] * 8, [0] * 10


def test_override_values_follow_ardupilots_per_range_semantics() -> None:
    # chan1..8: UINT16_MAX ignore, 0 releases; chan9..16: 0 and UINT16_MAX ignore,
    # UINT16_MAX-1 releases; chan17/18 never read
    chans = [65535, 0, 1500, 65534, 65535, 65535, 65535, 65535,
             0, 65535, 65534, 1600, 0, 0, 0, 0, 1700, 1800]
    assert override_values(override(255, chans)) == {1: 0, 2: 1500, 3: 65534, 10: 0, 11: 1600}


def test_overrides_are_dropped_unless_from_sysid_mygcs() -> None:
    p = params()
    rc = RcInputs(p.__getitem__)
    assert not rc.handle_override(override(1, IGNORE_LOW + [1700] + [0] * 9), 0)
    assert rc.radio_in[8] == 0 and rc.rejected_sysid == 1 and not rc.has_had_rc_override
    p["SYSID_MYGCS"] = 1
    assert rc.handle_override(override(1, IGNORE_LOW + [1700] + [0] * 9), 0)
    assert rc.radio_in[8] == 1700 and rc.gcs_seen_ms == 0


def test_without_a_receiver_the_last_override_persists_past_the_timeout_and_a_release() -> None:
    rc = RcInputs(params().__getitem__)
    rc.handle_override(override(255, [1200] + [65535] * 7 + [1700] + [0] * 9), 0)
    rc.refresh(10_000)  # 10 s > RC_OVERRIDE_TIME 3 s: nothing is read again
    assert not rc.has_override(8, 10_000)
    assert rc.radio_in[0] == 1200 and rc.radio_in[8] == 1700
    rc.handle_override(override(255, [0] + [65535] * 7 + [65534] + [0] * 9), 10_000)
    assert rc.override_value[0] == 0 and rc.override_value[8] == 0  # released...
    assert rc.radio_in[0] == 1200 and rc.radio_in[8] == 1700  # ... and still there


def test_with_a_receiver_an_override_holds_rc_override_time_then_the_receiver_is_back() -> None:
    rc = RcInputs(params().__getitem__)
    rc.receiver_frame({8: 1100}, 0)
    rc.handle_override(override(255, IGNORE_LOW + [1700] + [0] * 9), 1_000)
    assert rc.radio_in[8] == 1700 and rc.override_expiry_ms() == 4_000
    rc.refresh(3_999)
    assert rc.radio_in[8] == 1700
    rc.refresh(4_000)
    assert rc.radio_in[8] == 1100
    rc.handle_override(override(255, IGNORE_LOW + [1800] + [0] * 9), 5_000)
    rc.handle_override(override(255, IGNORE_LOW + [65534] + [0] * 9), 5_100)  # release
    assert rc.radio_in[8] == 1100


@pytest.mark.parametrize(("timeout_s", "held_at_60s"), [(-1.0, True), (0.0, False)])
def test_rc_override_time_minus_one_never_times_out_and_zero_disables(
        timeout_s: float, held_at_60s: bool) -> None:
    rc = RcInputs(params(RC_OVERRIDE_TIME=timeout_s).__getitem__)
    rc.receiver_frame({8: 1100}, 0)
    rc.handle_override(override(255, IGNORE_LOW + [1700] + [0] * 9), 0)
    rc.refresh(60_000)
    assert rc.radio_in[8] == (1700 if held_at_60s else 1100)


def test_an_output_follows_an_input_only_where_its_function_says_so_armed_or_not() -> None:
    radio = [1000 + 10 * i for i in range(16)]
    p = params(SERVO1_FUNCTION=59, SERVO2_FUNCTION=51, SERVO3_FUNCTION=1)
    servos = ServoOutputs(p.__getitem__, lambda c: radio[c])
    for armed in (False, True):
        servos.armed = armed
        pwm = servos.all_pwm(0)
        assert pwm[:4] == [radio[8], radio[0], radio[2], 0]  # RCIN9, RCIN1, manual, none


def test_script_outputs_hold_for_their_timeout_and_keep_the_last_pwm() -> None:
    p = params(SERVO7_FUNCTION=94, SERVO8_FUNCTION=33, FRAME_CLASS=1)
    servos = ServoOutputs(p.__getitem__, lambda c: 0, lambda: 4)
    assert servos.find_channel(94) == 6 and servos.find_channel(95) is None
    servos.set_output_pwm_chan_timeout(6, 1234, 10, now_ms=0)  # 4 loops of 2.5 ms
    servos.main_loops(7)
    assert servos.pwm(6, 7) == 1234 and servos.overridden(6)
    servos.main_loops(20)
    assert not servos.overridden(6) and servos.pwm(6, 20) == 1234  # kept: nothing else
    servos.set_output_pwm_chan_timeout(7, 1900, 10, now_ms=20)  # a motor: the mixer is back
    assert servos.pwm(7, 20) == 1900
    servos.main_loops(40)
    assert servos.pwm(7, 40) == 1100


def test_motors_take_their_default_outputs_unless_those_have_another_function() -> None:
    p = params(FRAME_CLASS=1)
    servos = ServoOutputs(p.__getitem__, lambda c: 0, lambda: 4)
    assert [servos.function(c) for c in range(4)] == [33, 34, 35, 36]
    assert servos.missing_motor() is None
    for n, function in enumerate((59, 60, 61, 62), 1):
        p[f"SERVO{n}_FUNCTION"] = function
    assert servos.missing_motor() == 1
    for n, function in enumerate((33, 34, 35, 36), 9):
        p[f"SERVO{n}_FUNCTION"] = function
    assert servos.missing_motor() is None


def test_servo_pwm_drives_the_airframe_outputs_saturating_and_no_pulse_safe() -> None:
    airframe = load_airframe("default")
    assert servo_controls([2000, 1000, 1500, 2000, 1000, 1500] + [0] * 10, airframe) == \
        (1.0, 0.0, 0.0, 1.0, -1.0, 0.0)
    assert servo_controls([2500, 900] + [0] * 14, airframe) == (1.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize(("base", "custom", "result", "name"), [
    (M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4, M.MAV_RESULT_ACCEPTED, "GUIDED"),
    (M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_SAFETY_ARMED, 0,
     M.MAV_RESULT_ACCEPTED, "STABILIZE"),
    (0, 4, M.MAV_RESULT_DENIED, None),  # no CUSTOM_MODE_ENABLED: "Command is invalid"
    (M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 8, M.MAV_RESULT_FAILED, None),  # no mode 8
    (M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, float("nan"), M.MAV_RESULT_DENIED, None),
])
def test_mode_requests_decode_as_arducopter_answers_them(base: float, custom: float,
                                                         result: int, name: str | None) -> None:
    mode, got = decode_mode_request(base, custom)
    assert got == result
    assert (mode.name if mode else None) == name


def test_rc_override_profile_sends_rcin9_to_14_and_ignores_the_sticks() -> None:
    airframe = load_airframe("default")
    profile = output_profile("ardupilot-rc-override", airframe)
    msg = profile.encode(M.MAVLink(None), (0.25, 0.75, -0.5, 0.125, 1.0, -1.0), 0)
    chans = [getattr(msg, f"chan{ch}_raw") for ch in range(1, 19)]
    assert chans == [65535] * 8 + [1250, 1750, 1250, 1562, 2000, 1000] + [0] * 4
    assert override_values(msg) == {8: 1250, 9: 1750, 10: 1250, 11: 1562, 12: 2000, 13: 1000}
    assert profile.servo_functions() == {1: 59, 2: 60, 3: 61, 4: 62, 5: 63, 6: 64}


@pytest.mark.parametrize(("text", "key"), [
    ("Arm: Motors: Check frame class and type", "FRAME_CLASS"),
    ("Arm: Motors: no SERVOx_FUNCTION set to Motor1", "Motor1..4"),
    ("Arm: RC not found", "FS_THR_ENABLE 0"),
    ("Arm: Throttle below failsafe", "FS_THR_ENABLE 0"),
    ("Arm: Throttle too high", "RCIN9..14"),
    ("Arm: RTL mode not armable", "STABILIZE"),
])
def test_each_arducopter_refusal_names_what_to_change(text: str, key: str) -> None:
    advice = remedy(text)
    assert advice is not None and key in advice
    assert remedy("Arm: something else") is None
