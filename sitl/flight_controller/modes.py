"""Flight modes of the SITL's flight controller and their MAVLink encoding (PX4's).

PX4 names a mode by a main mode and, under AUTO, a sub mode, packed into HEARTBEAT.custom_mode
(px4_custom_mode.h) and requested with MAV_CMD_DO_SET_MODE: param1 with
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, param2 the main mode, param3 the sub mode (6 = OFFBOARD).
The controller boots in AUTO.LOITER (PX4 "Hold"). Another firmware's mode numbering is a new
:class:`FlightMode`-like class and its own :func:`decode_mode_request` [PX4-HB-1, PX4-HB-2].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.wire.endpoint import mavlink
from autopilot.wire.protocol import (
    PX4_AUTO_LAND,
    PX4_AUTO_LOITER,
    PX4_MAIN_AUTO,
    PX4_MAIN_OFFBOARD,
    px4_custom_mode,
)

M = mavlink

# PX4 custom main modes and AUTO sub modes (px4_custom_mode.h).
PX4_MAIN_MODES = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO",
                  PX4_MAIN_OFFBOARD: "OFFBOARD", 7: "STABILIZED", 8: "RATTITUDE"}
PX4_AUTO_SUB_MODES = {1: "READY", 2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND"}

# HEARTBEAT.base_mode flags PX4 sets in OFFBOARD besides CUSTOM_MODE_ENABLED.
_OFFBOARD_FLAGS = (M.MAV_MODE_FLAG_AUTO_ENABLED | M.MAV_MODE_FLAG_GUIDED_ENABLED
                   | M.MAV_MODE_FLAG_STABILIZE_ENABLED)


@dataclass(frozen=True)
class FlightMode:
    """A PX4 flight mode."""

    main: int  # PX4 main mode, a key of PX4_MAIN_MODES
    sub: int = 0  # AUTO sub mode, a key of PX4_AUTO_SUB_MODES; 0 outside AUTO

    @property
    def offboard(self) -> bool:
        """True in OFFBOARD: the companion's actuator commands drive the outputs."""
        return self.main == PX4_MAIN_OFFBOARD

    @property
    def landing(self) -> bool:
        """True in AUTO.LAND: the SITL's own descent loop lands and disarms."""
        return self.main == PX4_MAIN_AUTO and self.sub == PX4_AUTO_LAND

    @property
    def name(self) -> str:
        """PX4's name, e.g. ``OFFBOARD`` or ``AUTO.LOITER``."""
        name = PX4_MAIN_MODES[self.main]
        return f"{name}.{PX4_AUTO_SUB_MODES[self.sub]}" if self.main == PX4_MAIN_AUTO else name

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT.custom_mode."""
        return px4_custom_mode(self.main, self.sub)

    @property
    def base_mode(self) -> int:
        """HEARTBEAT.base_mode flags of the mode (MAV_MODE_FLAG_SAFETY_ARMED aside)."""
        flags = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        return (flags | _OFFBOARD_FLAGS) if self.offboard else flags


BOOT_MODE = FlightMode(PX4_MAIN_AUTO, PX4_AUTO_LOITER)


def decode_mode_request(base: float, main: float, sub: float) -> tuple[FlightMode | None, int]:
    """The mode a MAV_CMD_DO_SET_MODE asks for (params 1-3).

    Returns
    -------
    mode : FlightMode or None
        The requested mode; None when the request is refused.
    result : int
        MAV_RESULT: ACCEPTED with a mode, else DENIED (not a PX4 mode) or UNSUPPORTED (no
        CUSTOM_MODE_ENABLED in param1). AUTO without a sub mode means AUTO.LOITER.
    """
    if not all(math.isfinite(v) and float(v).is_integer() for v in (base, main, sub)):
        return None, M.MAV_RESULT_DENIED
    if not int(base) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return None, M.MAV_RESULT_UNSUPPORTED
    main_i, sub_i = int(main), int(sub)
    if main_i not in PX4_MAIN_MODES:
        return None, M.MAV_RESULT_DENIED
    if main_i != PX4_MAIN_AUTO:
        return FlightMode(main_i), M.MAV_RESULT_ACCEPTED
    sub_i = sub_i or PX4_AUTO_LOITER
    if sub_i not in PX4_AUTO_SUB_MODES:
        return None, M.MAV_RESULT_DENIED
    return FlightMode(main_i, sub_i), M.MAV_RESULT_ACCEPTED
