"""PX4 personalities: ``px4-1.13`` and ``px4-1.14`` (being written; the core's rules for now)."""

from __future__ import annotations

from autopilot.link.endpoint import mavlink
from sitl.firmware.core import FlightController


class Px4v113(FlightController):
    """PX4 v1.13 (placeholder: the ideal core until the personality lands)."""

    name = "px4-1.13"
    mav_autopilot = mavlink.MAV_AUTOPILOT_PX4


class Px4v114(FlightController):
    """PX4 v1.14 (placeholder: the ideal core until the personality lands)."""

    name = "px4-1.14"
    mav_autopilot = mavlink.MAV_AUTOPILOT_PX4
