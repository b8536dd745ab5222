"""ArduPilot personality: ``ardupilot-copter`` (being written; the core's rules for now)."""

from __future__ import annotations

from autopilot.link.endpoint import mavlink
from sitl.firmware.core import FlightController


class ArduCopter(FlightController):
    """ArduCopter (placeholder: the ideal core until the personality lands)."""

    name = "ardupilot-copter"
    mav_autopilot = mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    param_encoding = "c_cast"
