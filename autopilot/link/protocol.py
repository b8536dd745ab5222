"""MAVLink conventions that pymavlink's common dialect does not name.

Message ids, commands and enums come from the dialect (``mavlink.MAVLINK_MSG_ID_ATTITUDE``,
``mavlink.MAV_CMD_DO_SET_ACTUATOR``, ...); what lives here are the firmware conventions both
the autopilot and the SITL speak.
"""

from __future__ import annotations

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

# ACTUATOR_OUTPUT_STATUS as the SITL sends it (sitl/firmware/telemetry.py): actuator[0..5] the
# applied normalised controls [T1, T2, alpha1, alpha2, beta1, beta2], actuator[6..11] the
# plant's actual actuator states [N, N, rad, rad, rad, rad], the servo feedback no real
# firmware sends. Its ``active`` mask marks it: PX4 sends its own commanded outputs there with
# ``active`` the count of outputs, at most 16 (streams/ACTUATOR_OUTPUT_STATUS.hpp, send():
# ``msg.active = act.noutputs``), so a log's message with this mask is the SITL's.
SERVO_FEEDBACK_ACTIVE = 0x3F
SERVO_FEEDBACK_APPLIED = slice(0, 6)  # actuator[] of the applied normalised controls
SERVO_FEEDBACK_ACTUAL = slice(6, 12)  # actuator[] of the actual states [N, N, rad x4]
