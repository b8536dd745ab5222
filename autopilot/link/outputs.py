"""Output profiles: how actuator commands travel to a flight controller, and back from a log.

One class per profile, each owning the whole round trip of its message: :meth:`encode` (what
the autopilot sends), :meth:`decode` (what a logged message commanded, for the log reader) and
:meth:`wire_values` (what the wire carries for given controls, for shadow replay). Controls are
the six normalised outputs of :mod:`autopilot.vehicle.actuators`.

* ``actuator-target``: SET_ACTUATOR_CONTROL_TARGET, group 0, controls[0..5] = [T1, T2, alpha1,
  alpha2, beta1, beta2] normalised. Our SITL and PX4 up to v1.13.
* ``px4-actuator-set``: COMMAND_LONG MAV_CMD_DO_SET_ACTUATOR, params 1..6 the six outputs in
  PX4's -1..1 (zero thrust is -1), param 7 = 0 (outputs "Peripheral via Actuator Set 1-6").
  PX4 v1.14+, which removed SET_ACTUATOR_CONTROL_TARGET.
* ``ardupilot-rc-override``: RC_CHANNELS_OVERRIDE with PWM from the airframe's output mapping
  (ArduPilot SERVOn_FUNCTION = RCINx passthrough).

A new profile is a subclass registered in :data:`PROFILE_CLASSES`; the CLI choices
(:data:`PROFILES`), the log reader and replay pick it up from there.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from autopilot.link.endpoint import mavlink
from autopilot.link.protocol import RC_IGNORE_HIGH, RC_IGNORE_LOW
from autopilot.vehicle.actuators import (
    N_CONTROLS,
    controls_to_pwm,
    from_actuator_set,
    pwm_to_controls,
    to_actuator_set,
)
from autopilot.vehicle.airframe import Airframe

Controls = tuple[float, ...]  # six normalised [T1, T2, alpha1, alpha2, beta1, beta2]

_RC_CHANNELS = range(1, 19)  # chan1_raw .. chan18_raw


class OutputProfile(ABC):
    """One way of putting normalised controls on the wire.

    Parameters
    ----------
    airframe : Airframe
        Output mapping (PWM channels and ranges) of the vehicle.
    target_system, target_component : int
        The flight controller addressed.
    """

    name: ClassVar[str]  # the profile's name in PROFILES and on the command line
    message: ClassVar[str]  # MAVLink message type that carries the commands
    uses_offboard_mode: ClassVar[bool] = True  # the flight controller must be in OFFBOARD
    stamped: ClassVar[bool] = False  # the message carries the answered state's time_usec
    firmware: ClassVar[str]  # the SITL personality of the firmware it targets (dualduct sim)

    def __init__(self, airframe: Airframe, target_system: int = 1,
                 target_component: int = 1) -> None:
        self.airframe = airframe
        self.target_system = target_system
        self.target_component = target_component

    @abstractmethod
    def wire(self, controls: Controls) -> Controls:
        """The six values the message carries for ``controls``, before float32 packing."""

    @abstractmethod
    def encode(self, mav: Any, controls: Controls, time_usec: int) -> Any:
        """The message carrying ``controls`` (validated finite by the caller).

        Parameters
        ----------
        mav : pymavlink MAVLink
            The encoder (``link.mav``).
        controls : tuple of float
            Six normalised controls.
        time_usec : int
            Time of the state answered [us], where the message has a field for it.

        Returns
        -------
        MAVLink_message
        """

    @abstractmethod
    def decode(self, msg: Any) -> tuple[Controls, Controls] | None:
        """(wire values, normalised controls) of a logged message, None if it is not ours."""

    def wire_values(self, controls: np.ndarray) -> np.ndarray:
        """Normalised controls (N, 6) as the wire carries them (float32, or PWM), (N, 6)."""
        rows = [self.wire(tuple(c)) for c in np.asarray(controls).reshape(-1, N_CONTROLS)]
        return np.asarray(rows, dtype=np.float32).astype(float).reshape(-1, N_CONTROLS)


class ActuatorTarget(OutputProfile):
    """SET_ACTUATOR_CONTROL_TARGET group 0: the normalised controls themselves."""

    name = "actuator-target"
    firmware = "px4-1.13"
    message = "SET_ACTUATOR_CONTROL_TARGET"
    stamped = True

    def wire(self, controls: Controls) -> Controls:
        return tuple(controls)

    def encode(self, mav: Any, controls: Controls, time_usec: int) -> Any:
        return mav.set_actuator_control_target_encode(
            time_usec, 0, self.target_system, self.target_component, [*controls, 0.0, 0.0])

    def decode(self, msg: Any) -> tuple[Controls, Controls] | None:
        if msg.group_mlx != 0:
            return None
        wire = tuple(float(x) for x in msg.controls[:N_CONTROLS])
        return wire, wire


class Px4ActuatorSet(OutputProfile):
    """COMMAND_LONG MAV_CMD_DO_SET_ACTUATOR: PX4's -1..1 per output, actuator set 1."""

    name = "px4-actuator-set"
    firmware = "px4-1.14"
    message = "COMMAND_LONG"

    def wire(self, controls: Controls) -> Controls:
        return to_actuator_set(controls)

    def encode(self, mav: Any, controls: Controls, time_usec: int) -> Any:
        v = self.wire(controls)
        return mav.command_long_encode(self.target_system, self.target_component,
                                       mavlink.MAV_CMD_DO_SET_ACTUATOR, 0,
                                       v[0], v[1], v[2], v[3], v[4], v[5], 0.0)

    def decode(self, msg: Any) -> tuple[Controls, Controls] | None:
        if msg.command != mavlink.MAV_CMD_DO_SET_ACTUATOR:
            return None
        wire = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6)
        return wire, from_actuator_set(wire)


class ArdupilotRcOverride(OutputProfile):
    """RC_CHANNELS_OVERRIDE: PWM [us] on the airframe's output channels, the rest ignored."""

    name = "ardupilot-rc-override"
    firmware = "ardupilot-copter"
    message = "RC_CHANNELS_OVERRIDE"
    # RC passthrough works in any mode (and PX4's OFFBOARD custom mode would be RTL on
    # ArduCopter)
    uses_offboard_mode = False

    def wire(self, controls: Controls) -> Controls:
        pwm = controls_to_pwm(controls, self.airframe)
        return tuple(float(pwm[ch.channel]) for ch in self.airframe.outputs)

    def encode(self, mav: Any, controls: Controls, time_usec: int) -> Any:
        pwm = controls_to_pwm(controls, self.airframe)
        chans = [pwm.get(ch, RC_IGNORE_LOW if ch <= 8 else RC_IGNORE_HIGH) for ch in _RC_CHANNELS]
        return mav.rc_channels_override_encode(self.target_system, self.target_component, *chans)

    def decode(self, msg: Any) -> tuple[Controls, Controls] | None:
        pwm = {ch: getattr(msg, f"chan{ch}_raw") for ch in _RC_CHANNELS}
        mapped = [ch.channel for ch in self.airframe.outputs]
        controls = pwm_to_controls({ch: pwm[ch] for ch in mapped}, self.airframe)
        if controls is None:
            return None
        return tuple(float(pwm[ch]) for ch in mapped), controls


PROFILE_CLASSES: dict[str, type[OutputProfile]] = {
    cls.name: cls for cls in (ActuatorTarget, Px4ActuatorSet, ArdupilotRcOverride)}
PROFILES = tuple(PROFILE_CLASSES)  # the profile names, in the order the CLI offers them


def output_profile(name: str, airframe: Airframe, target_system: int = 1,
                   target_component: int = 1) -> OutputProfile:
    """The output profile called ``name``.

    Parameters
    ----------
    name : str
        One of :data:`PROFILES`.
    airframe : Airframe
        Output mapping of the vehicle.
    target_system, target_component : int
        The flight controller addressed.

    Returns
    -------
    OutputProfile

    Raises
    ------
    ValueError
        ``name`` is not a known profile.
    """
    cls = PROFILE_CLASSES.get(name)
    if cls is None:
        raise ValueError(f"unknown output profile {name!r} (choose: {', '.join(PROFILES)})")
    return cls(airframe, target_system, target_component)
