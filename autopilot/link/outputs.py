"""Output profiles: how actuator commands reach a flight controller (SPEC section 5).

* ``actuator-target``: SET_ACTUATOR_CONTROL_TARGET (#139), group 0, controls[0..5] =
  [T1, T2, alpha1, alpha2, beta1, beta2] normalised. Our SITL and PX4 up to v1.13.
* ``px4-actuator-set``: COMMAND_LONG MAV_CMD_DO_SET_ACTUATOR, params 1..6 the six outputs in
  PX4's -1..1 (zero thrust is -1), param 7 = 0 (outputs "Peripheral via Actuator Set 1-6").
  PX4 v1.14+, which removed SET_ACTUATOR_CONTROL_TARGET.
* ``ardupilot-rc-override``: RC_CHANNELS_OVERRIDE with PWM from the airframe's output mapping
  (ArduPilot SERVOn_FUNCTION = RCINx passthrough).
"""

from __future__ import annotations

from typing import Any

from autopilot.vehicle.actuators import controls_to_pwm, to_actuator_set
from autopilot.vehicle.airframe import Airframe

PROFILES = ("actuator-target", "px4-actuator-set", "ardupilot-rc-override")
# RC_CHANNELS_OVERRIDE "ignore this channel": 0 or UINT16_MAX on channels 1-8, 0 or UINT16_MAX
# on 9-18 as well (there UINT16_MAX - 1 means "release back to the radio")
_RC_IGNORE = 65535
_RC_IGNORE_HIGH = 0


class OutputProfile:
    """Encodes normalised controls as the profile's MAVLink message.

    Parameters
    ----------
    name : str
        One of :data:`PROFILES`.
    airframe : Airframe
        For the PWM mapping of ``ardupilot-rc-override``.
    target_system, target_component : int
        The flight controller.
    """

    def __init__(self, name: str, airframe: Airframe, target_system: int = 1,
                 target_component: int = 1) -> None:
        if name not in PROFILES:
            raise ValueError(f"unknown output profile {name!r} (choose: {', '.join(PROFILES)})")
        self.name = name
        self.airframe = airframe
        self.target_system = target_system
        self.target_component = target_component

    @property
    def uses_offboard_mode(self) -> bool:
        """PX4 profiles need OFFBOARD; ArduPilot RC passthrough works in any mode (and PX4's
        custom mode 6 would be RTL on ArduCopter)."""
        return self.name != "ardupilot-rc-override"

    def encode(self, mav: Any, controls: tuple[float, ...], time_usec: int) -> Any:
        """The message carrying ``controls`` (validated finite by the caller)."""
        if self.name == "actuator-target":
            return mav.set_actuator_control_target_encode(
                time_usec, 0, self.target_system, self.target_component,
                [*controls, 0.0, 0.0])
        if self.name == "px4-actuator-set":
            v = to_actuator_set(controls)
            return mav.command_long_encode(self.target_system, self.target_component, 187, 0,
                                           v[0], v[1], v[2], v[3], v[4], v[5], 0.0)
        pwm = controls_to_pwm(controls, self.airframe)
        chans = [pwm.get(ch, _RC_IGNORE if ch <= 8 else _RC_IGNORE_HIGH) for ch in range(1, 19)]
        return mav.rc_channels_override_encode(self.target_system, self.target_component, *chans)
