"""Output profiles: encode -> bytes -> pymavlink parse -> decode returns what was sent.

Every profile is packed and parsed back with pymavlink, as the flight controller and the log
reader see it; the wire bytes of a fixed command are pinned to what the profiles sent before
they became classes.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.vehicle.airframe import Airframe, load_airframe
from autopilot.wire.endpoint import mavlink
from autopilot.wire.output_profiles import (
    PROFILE_CLASSES,
    PROFILES,
    OutputProfile,
    Px4ActuatorSet,
    output_profile,
)
from autopilot.wire.protocol import decode_flight_sw_version

pytestmark = pytest.mark.unit
M = mavlink

DEFAULT = load_airframe("default")
# outputs on channels 9-14, every other one reversed: the high-channel ignore value and the
# reversed PWM mapping are exercised too
HIGH_REVERSED = dataclasses.replace(DEFAULT, outputs=tuple(
    dataclasses.replace(ch, channel=ch.channel + 8, reversed=i % 2 == 1)
    for i, ch in enumerate(DEFAULT.outputs)))
AIRFRAMES = {"default": DEFAULT, "high-reversed": HIGH_REVERSED}

controls = st.tuples(st.floats(0, 1), st.floats(0, 1), *[st.floats(-1, 1)] * 4)


def round_trip(profile: OutputProfile, c: tuple[float, ...]) -> tuple[bytes, Any]:
    """``c`` encoded and packed as the autopilot sends it, and the message parsed back."""
    sender = mavlink.MAVLink(None, srcSystem=1, srcComponent=mavlink.MAV_COMP_ID_ONBOARD_COMPUTER)
    raw = bytes(profile.encode(sender, c, 123_456_789).pack(sender))
    return raw, mavlink.MAVLink(None).decode(bytearray(raw))


def pwm_resolution(airframe: Airframe) -> np.ndarray:
    """Largest normalised error of a PWM value rounded to 1 us, per control."""
    out = []
    for i, ch in enumerate(airframe.outputs):
        spans = [ch.pwm_max - ch.pwm_min] if i < 2 else [ch.pwm_max - ch.pwm_trim,
                                                         ch.pwm_trim - ch.pwm_min]
        out.append(0.5 / min(spans))
    return np.array(out)


@pytest.mark.parametrize("airframe", AIRFRAMES.values(), ids=list(AIRFRAMES))
@pytest.mark.parametrize("name", PROFILES)
@settings(max_examples=60, deadline=None)
@given(c=controls)
def test_decode_returns_what_encode_sent(name, airframe, c):
    profile = output_profile(name, airframe)
    _, msg = round_trip(profile, c)
    assert msg.get_type() == profile.message
    decoded = profile.decode(msg)
    assert decoded is not None
    wire, back = decoded
    np.testing.assert_array_equal(profile.wire_values(np.array([c]))[0], wire)
    if name == "ardupilot-rc-override":
        tolerance = pwm_resolution(airframe) + 1e-12
    else:
        tolerance = np.full(6, 1.2e-7)  # float32 on the wire
    assert np.all(np.abs(np.array(back) - np.array(c)) <= tolerance)


@settings(max_examples=30, deadline=None)
@given(c=st.lists(controls, min_size=0, max_size=5))
def test_wire_values_is_row_by_row(c):
    for name in PROFILES:
        profile = output_profile(name, HIGH_REVERSED)
        stacked = profile.wire_values(np.array(c, dtype=float).reshape(-1, 6))
        assert stacked.shape == (len(c), 6)
        for row, ci in zip(stacked, c, strict=True):
            np.testing.assert_array_equal(row, profile.wire_values(np.array([ci]))[0])


# packets of (0.25, 0.75, -0.5, 0.125, 1, -1) at time_usec 123456789 from system 1, component
# 191, as the profiles encoded them before they became classes
PINNED = {
    ("actuator-target", "default"):
        "fd2b00000001bf8b000015cd5b07000000000000803e0000403f000000bf0000003e0000803f000080bf"
        "0000000000000000000101f48d",
    ("ardupilot-lua", "default"):  # the same message as actuator-target, for dualduct.lua
        "fd2b00000001bf8b000015cd5b07000000000000803e0000403f000000bf0000003e0000803f000080bf"
        "0000000000000000000101f48d",
    ("px4-actuator-set", "default"):
        "fd2000000001bf4c0000000000bf0000003f000000bf0000003e0000803f000080bf00000000bb000101"
        "365e",
    ("ardupilot-rc-override", "default"):  # RCIN9..14 since the ardupilot-copter personality
        "fd1e00000001bf460000ffffffffffffffffffffffffffffffff0101e204d606e2041a06d007e80399a9",
    ("ardupilot-rc-override", "high-reversed"):
        "fd1e00000001bf460000ffffffffffffffffffffffffffffffff0101e204e204e2049e05d007d00757fe",
}


@pytest.mark.parametrize(("name", "airframe"), PINNED, ids=[" ".join(k) for k in PINNED])
def test_wire_bytes_unchanged(name, airframe):
    raw, _ = round_trip(output_profile(name, AIRFRAMES[airframe]),
                        (0.25, 0.75, -0.5, 0.125, 1.0, -1.0))
    assert raw.hex() == PINNED[(name, airframe)]


def test_decode_ignores_other_messages_of_the_same_type():
    sender = mavlink.MAVLink(None)
    other_group = sender.set_actuator_control_target_encode(0, 1, 1, 1, [0.5] * 8)
    other_command = sender.command_long_encode(1, 1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                               1, 0, 0, 0, 0, 0, 0)
    assert output_profile("actuator-target", DEFAULT).decode(other_group) is None
    assert output_profile("px4-actuator-set", DEFAULT).decode(other_command) is None


def test_registry_and_factory():
    assert PROFILES == ("actuator-target", "px4-actuator-set", "ardupilot-rc-override",
                        "ardupilot-lua")
    for name in PROFILES:
        profile = output_profile(name, DEFAULT, target_system=7, target_component=9)
        assert isinstance(profile, PROFILE_CLASSES[name]) and profile.name == name
        _, msg = round_trip(profile, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        assert (msg.target_system, msg.target_component) == (7, 9)
    # RC passthrough flies in any mode; PX4's OFFBOARD custom mode would be RTL on ArduCopter
    # and dualduct.lua on ArduPilot drives its outputs in the mode the vehicle armed in
    assert [output_profile(n, DEFAULT).uses_offboard_mode for n in PROFILES] == [True, True,
                                                                                 False, False]


def test_unknown_profile_names_the_choices():
    with pytest.raises(ValueError, match="unknown output profile 'mavros'.*actuator-target"):
        output_profile("mavros", DEFAULT)


# -- the firmware a profile needs ------------------------------------------------------------

@pytest.mark.parametrize(("raw", "text", "release"), [
    (0x010D03FF, "1.13.3", (1, 13, 3)),  # PX4 v1.13.3, the SITL's px4-1.13
    (0x010E00C0, "1.14.0-rc", (1, 14, 0)),  # a release candidate (type 192)
    (0x010E0081, "1.14.0-beta", (1, 14, 0)),  # beta: 128..191 (version.c)
    (0x040507FF, "4.5.7", (4, 5, 7)),  # ArduCopter 4.5.7
    (0x00010000, "0.1.0-dev", (0, 1, 0)),  # the SITL core's own
])
def test_flight_sw_version_decodes_major_minor_patch_and_type(raw, text, release) -> None:
    version = decode_flight_sw_version(raw)
    assert version is not None and str(version) == text and version.release == release


@pytest.mark.parametrize("raw", [0, 0xFF, 0x000000C0, -1, 1 << 32, 1.5e7, None, "0x010D03FF",
                                 True])
def test_a_zero_or_malformed_flight_sw_version_is_unknown(raw) -> None:
    assert decode_flight_sw_version(raw) is None


def test_px4_actuator_set_refuses_px4_before_1_14_naming_the_release_and_the_fix() -> None:
    px4, ardupilot = M.MAV_AUTOPILOT_PX4, M.MAV_AUTOPILOT_ARDUPILOTMEGA
    refusal = Px4ActuatorSet.firmware_refusal(px4, decode_flight_sw_version(0x010D03FF))
    assert refusal == ("px4-actuator-set needs PX4 v1.14 or newer (actuator-set output "
                       "functions); the flight controller runs PX4 v1.13.3: use --output "
                       "actuator-target")
    for raw in (0x010E00FF, 0x010E00C0, 0x010F0200, 0x020000FF):  # 1.14, its rc, 1.15.2, 2.0
        assert Px4ActuatorSet.firmware_refusal(px4, decode_flight_sw_version(raw)) is None
    assert Px4ActuatorSet.firmware_refusal(px4, None) is None  # unknown: flown
    old = decode_flight_sw_version(0x010D03FF)
    assert Px4ActuatorSet.firmware_refusal(ardupilot, old) is None  # not PX4: not checked
    for cls in PROFILE_CLASSES.values():  # the other profiles need no release
        if cls is not Px4ActuatorSet:
            assert cls.firmware_refusal(px4, old) is None
