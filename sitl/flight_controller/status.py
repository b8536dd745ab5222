"""What the flight controller is doing, and the HEARTBEAT that tells the links.

:class:`VehicleStatus` is the state every part reads (PX4's ``vehicle_status`` topic): armed,
flight mode, offboard-loss failsafe, RC passthrough. HEARTBEAT: base_mode CUSTOM_MODE_ENABLED
(+ SAFETY_ARMED when armed, + the OFFBOARD flags), custom_mode the PX4 mode, system_status
STANDBY (disarmed), ACTIVE (armed) or CRITICAL (failsafe) [PX4-HB-1].
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from autopilot.wire.endpoint import mavlink
from sitl.flight_controller.identity import AUTOPILOT_TYPE, VEHICLE_TYPE
from sitl.flight_controller.modes import BOOT_MODE, FlightMode

M = mavlink


@dataclass
class VehicleStatus:
    """Arming state, flight mode and failsafe of the flight controller."""

    armed: bool = False
    mode: FlightMode = field(default=BOOT_MODE)
    failsafe_active: bool = False  # the offboard-loss failsafe has engaged
    rc_override: bool = False  # RC overrides drive the outputs (passthrough, any mode)
    mav_type: int = VEHICLE_TYPE  # HEARTBEAT.type, set by the firmware personality
    mav_autopilot: int = AUTOPILOT_TYPE  # HEARTBEAT.autopilot, set by the firmware personality


def heartbeat_message(status: VehicleStatus) -> Any:
    """The HEARTBEAT announcing ``status``."""
    base = status.mode.base_mode
    if status.armed:
        base |= M.MAV_MODE_FLAG_SAFETY_ARMED
    if status.failsafe_active:
        state = M.MAV_STATE_CRITICAL
    else:
        state = M.MAV_STATE_ACTIVE if status.armed else M.MAV_STATE_STANDBY
    # mavlink_version: 3 for MAVLink 1 and 2
    return M.MAVLink_heartbeat_message(status.mav_type, status.mav_autopilot, base,
                                       status.mode.custom_mode, state, 3)
