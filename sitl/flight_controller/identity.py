"""Who the SITL's flight controller is on MAVLink, and which messages are meant for it.

System 1, component 1 (MAV_COMP_ID_AUTOPILOT1); its HEARTBEAT announces a
MAV_TYPE_VTOL_TILTROTOR with a MAV_AUTOPILOT_GENERIC autopilot (the PX4 conventions it follows
are in its modes and commands).
"""

from __future__ import annotations

from typing import Any

from autopilot.wire.endpoint import mavlink

SYSTEM_ID = 1
COMPONENT_ID = mavlink.MAV_COMP_ID_AUTOPILOT1
VEHICLE_TYPE = mavlink.MAV_TYPE_VTOL_TILTROTOR
AUTOPILOT_TYPE = mavlink.MAV_AUTOPILOT_GENERIC


def addressed_to_us(msg: Any) -> bool:
    """True when a targeted message names us, or everyone (0), as system and component."""
    return msg.target_system in (0, SYSTEM_ID) and msg.target_component in (0, COMPONENT_ID)
