"""ArduCopter's flight modes: numbers, HEARTBEAT flags, and which ones arm or need a position.

Sources (ArduPilot files and functions; [rule] ids: docs/firmware/ardupilot.md):

* Numbers: ArduCopter/mode.h ``enum class Mode::Number``; HEARTBEAT.custom_mode is the number
  (ArduCopter/GCS_Mavlink.cpp ``GCS_Copter::custom_mode``). The vehicle boots in STABILIZE
  (INITIAL_MODE 0). [AP-HB-1]
* base_mode: ``GCS_MAVLINK_Copter::base_mode``: STABILIZE_ENABLED | MANUAL_INPUT_ENABLED |
  CUSTOM_MODE_ENABLED, plus GUIDED_ENABLED in the navigating modes (SAFETY_ARMED is added by
  the HEARTBEAT builder when armed). [AP-HB-2]
* Arming: each mode class's ``allows_arming`` (mode.h): RTL, LAND, CIRCLE, BRAKE, SMART_RTL,
  AUTO_RTL, FLIP, AUTOTUNE, AVOID_ADSB and FOLLOW refuse; AUTO only with AUTO_OPTIONS (not
  modelled: refused). Only STABILIZE, GUIDED and LAND are exercised by the tests. [AP-MD-1]
* Position: modes whose ``requires_GPS()`` is true need a position estimate to arm
  (AP_Arming_Copter::mandatory_gps_checks "Need Position Estimate") and to be entered while
  armed (Copter::set_mode "requires position"); disarmed any mode may be entered
  (``ignore_checks = !motors->armed()``). [AP-MD-2]
* Requests: MAV_CMD_DO_SET_MODE param1 base mode (uint8 cast), param2 custom mode (uint32
  cast); SET_MODE the same fields (libraries/GCS_MAVLink/GCS_Common.cpp
  ``handle_command_do_set_mode``, ``handle_set_mode``, ``_set_mode_common``). [AP-MD-3]
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.wire.endpoint import mavlink

M = mavlink

# name, allows arming, requires GPS (mode.h: allows_arming, requires_GPS), GUIDED flag in
# base_mode (GCS_Mavlink.cpp base_mode), manual throttle (has_manual_throttle)
MODES: dict[int, tuple[str, bool, bool, bool, bool]] = {
    0: ("STABILIZE", True, False, False, True),
    1: ("ACRO", True, False, False, True),
    2: ("ALT_HOLD", True, False, False, False),
    3: ("AUTO", False, True, True, False),
    4: ("GUIDED", True, True, True, False),
    5: ("LOITER", True, True, True, False),
    6: ("RTL", False, True, True, False),
    7: ("CIRCLE", False, True, True, False),
    9: ("LAND", False, False, False, False),
    11: ("DRIFT", True, True, False, True),
    13: ("SPORT", True, False, False, False),
    14: ("FLIP", False, False, False, False),
    15: ("AUTOTUNE", False, False, False, False),
    16: ("POSHOLD", True, True, True, False),
    17: ("BRAKE", False, True, True, False),
    18: ("THROW", True, True, False, False),
    19: ("AVOID_ADSB", False, True, True, False),
    20: ("GUIDED_NOGPS", True, False, False, False),
    21: ("SMART_RTL", False, True, True, False),
    22: ("FLOWHOLD", True, False, False, False),
    23: ("FOLLOW", False, True, True, False),
    24: ("ZIGZAG", True, True, False, False),
    25: ("SYSTEMID", False, False, False, False),
    26: ("AUTOROTATE", False, False, False, False),
    27: ("AUTO_RTL", False, True, True, False),
    28: ("TURTLE", True, False, False, True),
}
STABILIZE, GUIDED, LAND = 0, 4, 9
_BASE_FLAGS = (M.MAV_MODE_FLAG_STABILIZE_ENABLED | M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
               | M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)


@dataclass(frozen=True)
class CopterMode:
    """An ArduCopter flight mode (the interface of
    :class:`sitl.flight_controller.modes.FlightMode`)."""

    number: int  # Mode::Number, a key of MODES

    @property
    def offboard(self) -> bool:
        """ArduCopter has no offboard mode: the companion never drives outputs by mode."""
        return False

    @property
    def landing(self) -> bool:
        """True in LAND."""
        return self.number == LAND

    @property
    def name(self) -> str:
        """ArduCopter's name (``Mode::name()``), e.g. ``STABILIZE``."""
        return MODES[self.number][0]

    @property
    def allows_arming(self) -> bool:
        """``Mode::allows_arming`` for an arming request from the GCS."""
        return MODES[self.number][1]

    @property
    def requires_position(self) -> bool:
        """``Mode::requires_GPS``: needs a position estimate."""
        return MODES[self.number][2]

    @property
    def manual_throttle(self) -> bool:
        """``Mode::has_manual_throttle``."""
        return MODES[self.number][4]

    @property
    def custom_mode(self) -> int:
        """HEARTBEAT.custom_mode: the mode number."""
        return self.number

    @property
    def base_mode(self) -> int:
        """HEARTBEAT.base_mode flags (SAFETY_ARMED aside)."""
        guided = M.MAV_MODE_FLAG_GUIDED_ENABLED if MODES[self.number][3] else 0
        return _BASE_FLAGS | guided


BOOT_MODE = CopterMode(STABILIZE)


def decode_mode_request(base: float, custom: float) -> tuple[CopterMode | None, int]:
    """The mode a DO_SET_MODE (params 1, 2) or SET_MODE asks for, ArduPilot's way.

    Returns
    -------
    mode : CopterMode or None
        The mode asked for; None when refused here.
    result : int
        MAV_RESULT: ACCEPTED with a mode; DENIED without CUSTOM_MODE_ENABLED
        (``_set_mode_common``: "Command is invalid"); FAILED for a number ArduCopter does
        not have (``set_mode`` false -> MAV_RESULT_FAILED).
    """
    if not (math.isfinite(base) and math.isfinite(custom)) or base < 0 or custom < 0:
        return None, M.MAV_RESULT_DENIED  # the C casts of NaN or a negative are undefined
    if not int(base) & 0xFF & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return None, M.MAV_RESULT_DENIED
    number = int(custom) & 0xFFFFFFFF
    if number not in MODES:
        return None, M.MAV_RESULT_FAILED
    return CopterMode(number), M.MAV_RESULT_ACCEPTED


SWITCH_DEBOUNCE_MS = 200  # RC_Channel.cpp SWITCH_DEBOUNCE_TIME_MS
_SWITCH_BANDS = (1231, 1361, 1491, 1621, 1750)  # RC_Channel::read_6pos_switch, us


class ModeSwitch:
    """ArduCopter's flight-mode switch on RC channel FLTMODE_CH (RC_Channel::read_mode_switch,
    ``read_6pos_switch``, ``debounce_completed``): six PWM bands pick FLTMODE1..6; a position
    counts once it has held for :data:`SWITCH_DEBOUNCE_MS`; the first one after boot counts
    too (``reset_mode_switch`` starts from "no position"); only with valid RC input (a
    receiver or an active override, ``RC_Channels::has_valid_input``)."""

    def __init__(self) -> None:
        self.position: int | None = None  # the position acted on
        self._pending: int | None = None  # the position being debounced
        self._since_ms = 0

    def update(self, pwm: int, now_ms: int) -> int | None:
        """The switch at ``pwm`` [us] at ``now_ms``; a newly selected position (0..5), or None."""
        if pwm <= 900 or pwm >= 2200:  # RC_MIN_LIMIT_PWM / RC_MAX_LIMIT_PWM: an error
            return None
        position = sum(pwm >= band for band in _SWITCH_BANDS)
        if position == self.position:
            self._pending = None
            return None
        if position != self._pending:
            self._pending, self._since_ms = position, now_ms
            return None
        if now_ms - self._since_ms < SWITCH_DEBOUNCE_MS:
            return None
        self.position, self._pending = position, None
        return position
