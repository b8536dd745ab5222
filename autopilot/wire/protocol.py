"""MAVLink conventions that pymavlink's common dialect does not name.

Message ids, commands and enums come from the dialect (``mavlink.MAVLINK_MSG_ID_ATTITUDE``,
``mavlink.MAV_CMD_DO_SET_ACTUATOR``, ...); what lives here are the firmware conventions both
the autopilot and the SITL speak.
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.wire.dialect import mavlink

# MAV_CMD_COMPONENT_ARM_DISARM param2 that skips the checks (arm) or disarms in the air:
# PX4 Commander::handle_command, ArduPilot GCS_MAVLINK::handle_command_component_arm_disarm.
FORCE_ARM_DISARM = 21196

# PX4 packs its mode into HEARTBEAT.custom_mode: main mode in bits 16-23, sub mode in bits
# 24-31 (px4_custom_mode.h, union px4_custom_mode).
PX4_MAIN_OFFBOARD = 6
PX4_MAIN_AUTO = 4
PX4_AUTO_LOITER = 3  # sub mode of PX4_MAIN_AUTO (AUTO.LOITER, "Hold")
PX4_AUTO_LAND = 6  # sub mode of PX4_MAIN_AUTO (AUTO.LAND)

# ArduCopter's LAND mode number: HEARTBEAT.custom_mode and DO_SET_MODE param2 with
# CUSTOM_MODE_ENABLED (ArduCopter/mode.h, enum class Mode::Number, LAND = 9).
COPTER_LAND = 9

# RC_CHANNELS_OVERRIDE values that carry no PWM (MAVLink common.xml, RC_CHANNELS_OVERRIDE):
# on chan1..8 UINT16_MAX ignores the field and 0 releases the channel to the radio; on
# chan9..18 0 and UINT16_MAX ignore it and UINT16_MAX - 1 releases it.
RC_IGNORE_LOW = 65535  # what a sender puts on chan1..8 it does not drive
RC_IGNORE_HIGH = 0  # ... and on chan9..18
RC_RELEASE_HIGH = 65534  # on chan9..18: hand the channel back to the receiver


def px4_custom_mode(main_mode: int, sub_mode: int = 0) -> int:
    """HEARTBEAT.custom_mode of a PX4 main and sub mode."""
    return (main_mode << 16) | (sub_mode << 24)


def px4_main_mode(custom_mode: int) -> int:
    """The PX4 main mode in a HEARTBEAT.custom_mode."""
    return (custom_mode >> 16) & 0xFF

# ACTUATOR_OUTPUT_STATUS as the SITL sends it (sitl/flight_controller/telemetry.py):
# actuator[0..5] the applied normalised controls [T1, T2, alpha1, alpha2, beta1, beta2],
# actuator[6..11] the plant's actual actuator states [N, N, rad, rad, rad, rad], the servo feedback
# no real firmware sends. Its ``active`` mask marks it: PX4 sends its own commanded outputs there
# with ``active`` the count of outputs, at most 16 (streams/ACTUATOR_OUTPUT_STATUS.hpp, send():
# ``msg.active = act.noutputs``), so a log's message with this mask is the SITL's.
SERVO_FEEDBACK_ACTIVE = 0x3F
SERVO_FEEDBACK_APPLIED = slice(0, 6)  # actuator[] of the applied normalised controls
SERVO_FEEDBACK_ACTUAL = slice(6, 12)  # actuator[] of the actual states [N, N, rad x4]


# AUTOPILOT_VERSION.flight_sw_version: major << 24 | minor << 16 | patch << 8 | type, the same
# packing in PX4 (src/lib/version/version.c, ``version_tag_to_number``: 0xAABBCCTT, type dev
# >= 0, alpha >= 64, beta >= 128, rc >= 192, release 255) and ArduPilot (GCS_Common.cpp,
# ``GCS_MAVLINK::send_autopilot_version``: major, minor, patch, fw_type from AP_FWVersion).
_VERSION_TYPES = ((255, ""), (192, "-rc"), (128, "-beta"), (64, "-alpha"), (0, "-dev"))
_AUTOPILOT_NAMES = {mavlink.MAV_AUTOPILOT_PX4: "PX4",
                    mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA: "ArduPilot"}


@dataclass(frozen=True)
class FirmwareVersion:
    """A flight controller's firmware version, from AUTOPILOT_VERSION.flight_sw_version."""

    major: int
    minor: int
    patch: int
    type: int  # FIRMWARE_VERSION_TYPE byte: 255 official, 192.. rc, 128.. beta, 64.. alpha, dev

    @property
    def release(self) -> tuple[int, int, int]:
        """(major, minor, patch), what a requirement compares (an rc of 1.14.0 is 1.14)."""
        return self.major, self.minor, self.patch

    def __str__(self) -> str:
        suffix = next(s for floor, s in _VERSION_TYPES if self.type >= floor)
        return f"{self.major}.{self.minor}.{self.patch}{suffix}"


def decode_flight_sw_version(value: object) -> FirmwareVersion | None:
    """The version packed in ``flight_sw_version``; None when it says nothing: not a uint32,
    or major, minor and patch all 0 (a firmware that does not fill it in sends 0)."""
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 0xFFFFFFFF:
        return None
    version = FirmwareVersion(value >> 24, (value >> 16) & 0xFF, (value >> 8) & 0xFF,
                              value & 0xFF)
    return None if version.release == (0, 0, 0) else version


def autopilot_name(autopilot: int) -> str:
    """A HEARTBEAT.autopilot (MAV_AUTOPILOT) as a user names it: "PX4", "ArduPilot", else
    the enum's name less its prefix ("GENERIC")."""
    if autopilot in _AUTOPILOT_NAMES:
        return _AUTOPILOT_NAMES[autopilot]
    entry = mavlink.enums["MAV_AUTOPILOT"].get(autopilot)
    return entry.name.removeprefix("MAV_AUTOPILOT_") if entry is not None else \
        f"autopilot {autopilot}"
