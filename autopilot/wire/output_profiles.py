"""Output profiles: how actuator commands travel to a flight controller, and back from a log.

One class per profile, each owning the whole round trip of its message: :meth:`encode` (what
the autopilot sends), :meth:`decode` (what a logged message commanded, for the log reader) and
:meth:`wire_values` (what the wire carries for given controls, for shadow replay). Controls are
the six normalised outputs of :mod:`autopilot.vehicle.actuators`.

* ``actuator-target``: SET_ACTUATOR_CONTROL_TARGET, group 0, controls[0..5] = [T1, T2, alpha1,
  alpha2, beta1, beta2] normalised. Our SITL and PX4 up to v1.13.
* ``px4-actuator-set``: COMMAND_LONG MAV_CMD_DO_SET_ACTUATOR, params 1..6 the six outputs in
  PX4's -1..1 (zero thrust is -1), param 7 = 0 (outputs "Peripheral via Actuator Set 1-6").
  PX4 v1.14+, which removed SET_ACTUATOR_CONTROL_TARGET. DO_SET_ACTUATOR publishes no
  ``offboard_control_mode``, so alongside it goes a SET_POSITION_TARGET_LOCAL_NED keepalive
  (:meth:`OutputProfile.keepalive`): a zero velocity setpoint, which PX4 counts as the offboard
  signal (``handle_message_set_position_target_local_ned``) and whose control output reaches
  no output of an all-actuator-set vehicle. With COM_OBL_RC_ACT = 7 (Disarm) the outputs go to
  their disarmed values COM_OF_LOSS_T after the companion stops (docs/firmware/px4.md
  PX4-FS-2).
* ``ardupilot-rc-override``: RC_CHANNELS_OVERRIDE with PWM from the airframe's output mapping
  on RCIN9..14 (ArduPilot SERVOn_FUNCTION = RCIN9..14 = 59..64 passthrough), sticks and mode
  channel left alone.
* ``ardupilot-lua``: SET_ACTUATOR_CONTROL_TARGET as ``actuator-target``, for ArduPilot running
  the shipped ``dualduct.lua`` (autopilot/fc_files), which drives Script1..6 outputs with its
  own timeout; no mode change. Its messages are the same bytes as ``actuator-target``'s, so a
  log reader names them ``actuator-target``.

A profile names the firmware versions it needs (:attr:`OutputProfile.needs`): the phase machine
asks the flight controller's AUTOPILOT_VERSION in setup and refuses, before arming, a firmware
older than that (:meth:`OutputProfile.firmware_refusal`); ``px4-actuator-set`` needs PX4 1.14,
whose v1.13 takes the keepalive as an offboard signal and arms, but routes DO_SET_ACTUATOR to
AUX1-3 of control group 3, none of the six outputs.

A new profile is a subclass registered in :data:`PROFILE_CLASSES`; the CLI choices
(:data:`PROFILES`), the log reader and replay pick it up from there.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from autopilot.vehicle.actuators import (
    N_CONTROLS,
    controls_to_pwm,
    from_actuator_set,
    pwm_to_controls,
    to_actuator_set,
)
from autopilot.vehicle.airframe import Airframe
from autopilot.wire.endpoint import mavlink
from autopilot.wire.protocol import (
    RC_IGNORE_HIGH,
    RC_IGNORE_LOW,
    FirmwareVersion,
    autopilot_name,
)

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
    # {MAV_AUTOPILOT: (major, minor)} the oldest release it works on, per firmware (none: any)
    needs: ClassVar[dict[int, tuple[int, int]]] = {}
    needs_why: ClassVar[str] = ""  # the feature of that release it needs, in words
    older_firmware: ClassVar[str] = ""  # the profile to fly on an older release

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

    def keepalive(self, mav: Any, time_usec: int) -> list[Any]:
        """Messages to send before this answer besides the actuator message (none here)."""
        return []

    @classmethod
    def firmware_refusal(cls, autopilot: int, version: FirmwareVersion | None) -> str | None:
        """Why this profile cannot fly a flight controller of HEARTBEAT.autopilot ``autopilot``
        running ``version``, or None: a firmware it names no release for, or an unknown version
        (a flight controller that does not say is flown, not refused)."""
        oldest = cls.needs.get(autopilot)
        if oldest is None or version is None or version.release[:2] >= oldest:
            return None
        name = autopilot_name(autopilot)
        instead = f": use --output {cls.older_firmware}" if cls.older_firmware else ""
        return (f"{cls.name} needs {name} v{oldest[0]}.{oldest[1]} or newer ({cls.needs_why}); "
                f"the flight controller runs {name} v{version}{instead}")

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
    # the "Peripheral via Actuator Set" output functions came with v1.14's dynamic control
    # allocation (src/lib/mixer_module/functions/FunctionActuatorSet.hpp); v1.13's
    # mavlink_receiver.cpp handle_message_command_both puts DO_SET_ACTUATOR on AUX1-3
    needs = {mavlink.MAV_AUTOPILOT_PX4: (1, 14)}
    needs_why = "actuator-set output functions"
    older_firmware = "actuator-target"
    keepalive_period_us = 100_000  # 10 Hz: PX4 wants > 2 Hz and COM_OF_LOSS_T is 0.5..1 s
    keepalive_every = 25  # answers: the keepalive goes on while the state time stands still
    # SET_POSITION_TARGET_LOCAL_NED.type_mask: position, acceleration, yaw and yaw rate
    # ignored, the velocity (zero) used: ocm.velocity in PX4
    KEEPALIVE_MASK = (mavlink.POSITION_TARGET_TYPEMASK_X_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_Y_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_Z_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)

    def __init__(self, airframe: Airframe, target_system: int = 1,
                 target_component: int = 1) -> None:
        super().__init__(airframe, target_system, target_component)
        self._keepalive_usec: int | None = None  # state time of the last keepalive
        self._answers = 0  # answers since the last keepalive

    def keepalive(self, mav: Any, time_usec: int) -> list[Any]:
        """The SET_POSITION_TARGET_LOCAL_NED keepalive, every 0.1 s of state time or every
        :attr:`keepalive_every` answers, whichever comes first."""
        self._answers += 1
        last = self._keepalive_usec
        if last is not None and time_usec - last < self.keepalive_period_us and \
                self._answers < self.keepalive_every:
            return []
        self._keepalive_usec, self._answers = time_usec, 0
        return [mav.set_position_target_local_ned_encode(
            (time_usec // 1000) & 0xFFFFFFFF, self.target_system, self.target_component,
            mavlink.MAV_FRAME_LOCAL_NED, self.KEEPALIVE_MASK,
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)]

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
    """RC_CHANNELS_OVERRIDE on RCIN9..14: PWM [us] of the six outputs, every stick left alone.

    Output i of the airframe's ``outputs:`` (T1, T2, alpha1, alpha2, beta1, beta2) travels on
    RC channel 9 + i; the flight controller's SERVO output ``outputs[i].channel`` carries it
    when its SERVOn_FUNCTION is RCIN(9 + i) = 59 + i (:meth:`servo_functions`). Channels 1..8
    (ArduCopter's roll, pitch, throttle, yaw and its FLTMODE_CH 5) are sent as UINT16_MAX and
    15..18 as 0, the two "ignore this field" values
    (libraries/GCS_MAVLink/GCS_Common.cpp, ``GCS_MAVLINK::handle_rc_channels_override``).
    """

    name = "ardupilot-rc-override"
    firmware = "ardupilot-copter"
    message = "RC_CHANNELS_OVERRIDE"
    # RC passthrough works in any mode (and PX4's OFFBOARD custom mode would be RTL on
    # ArduCopter)
    uses_offboard_mode = False
    first_rc_channel: ClassVar[int] = 9  # RCIN9: the first channel clear of sticks and modes

    def rc_channels(self) -> list[int]:
        """The RC channel (1-based) of each output, in the order of ``outputs:``."""
        return [self.first_rc_channel + i for i in range(len(self.airframe.outputs))]

    def servo_functions(self) -> dict[int, int]:
        """{SERVO output number: SERVOn_FUNCTION to set}: RCIN9.. (59..) in output order
        (libraries/SRV_Channel/SRV_Channel.h: k_rcin1 = 51)."""
        return {ch.channel: 50 + rc for ch, rc in zip(self.airframe.outputs, self.rc_channels(),
                                                       strict=True)}

    def wire(self, controls: Controls) -> Controls:
        pwm = controls_to_pwm(controls, self.airframe)
        return tuple(float(pwm[ch.channel]) for ch in self.airframe.outputs)

    def encode(self, mav: Any, controls: Controls, time_usec: int) -> Any:
        by_rc = dict(zip(self.rc_channels(), self.wire(controls), strict=True))
        chans = [int(by_rc[ch]) if ch in by_rc else (RC_IGNORE_LOW if ch <= 8 else RC_IGNORE_HIGH)
                 for ch in _RC_CHANNELS]
        return mav.rc_channels_override_encode(self.target_system, self.target_component, *chans)

    def decode(self, msg: Any) -> tuple[Controls, Controls] | None:
        values = [float(getattr(msg, f"chan{ch}_raw")) for ch in self.rc_channels()]
        pwm = {ch.channel: v for ch, v in zip(self.airframe.outputs, values, strict=True)}
        if any(v in (RC_IGNORE_HIGH, RC_IGNORE_LOW) for v in values):
            return None  # not ours: an output left out
        controls = pwm_to_controls(pwm, self.airframe)
        if controls is None:
            return None
        return tuple(values), controls


class ArdupilotLua(ActuatorTarget):
    """SET_ACTUATOR_CONTROL_TARGET group 0 for ``dualduct.lua`` on ArduPilot 4.4+."""

    name = "ardupilot-lua"
    firmware = "ardupilot-copter"
    # the script drives its outputs while armed, in any mode: the mode the vehicle armed in
    # stays (ArduCopter custom mode 6 would be RTL, not OFFBOARD)
    uses_offboard_mode = False


PROFILE_CLASSES: dict[str, type[OutputProfile]] = {
    cls.name: cls for cls in (ActuatorTarget, Px4ActuatorSet, ArdupilotRcOverride, ArdupilotLua)}
PROFILES = tuple(PROFILE_CLASSES)  # the profile names, in the order the CLI offers them
DEFAULT_PROFILE = ActuatorTarget.name  # what dualduct fly and sim send without --output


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
