"""Actuator messages in: the SITL's acceptance of each output profile, and the valid stream.

Actuator commands are normalised [T1, T2, alpha1, alpha2, beta1, beta2] (thrust 0..1, tilts
-1..1), in one of four kinds (the autopilot's output profiles, README "Real flight controllers"):

* SET_ACTUATOR_CONTROL_TARGET: controls[0..5], group_mlx 0, stamped with ``time_usec``;
* HIL_ACTUATOR_CONTROLS: controls[0..5], stamped with ``time_usec``;
* MAV_CMD_DO_SET_ACTUATOR: params 1-6 in PX4's -1..1, so zero thrust is -1; param 7 = index 0;
  NaN is rejected, not "leave unchanged" as on PX4; unstamped, and no COMMAND_ACK;
* RC_CHANNELS_OVERRIDE: PWM by the airframe's output mapping on RCIN9..14 (the
  ``ardupilot-rc-override`` profile's channels), unstamped; drives the outputs
  once armed in any mode (RCIN passthrough, as on ArduPilot); the others need OFFBOARD, as on
  PX4.

Non-finite, out-of-range, wrong-target, wrong group/index and incomplete RC commands are
rejected with a reason of :data:`REJECT_REASONS`. :class:`ActuatorAcceptance` turns a message
into a :class:`Setpoint`; a firmware personality with other acceptance rules subclasses it.
:class:`SetpointStream` remembers the last valid command, which the pre-arm check, the
OFFBOARD switch and the offboard-loss failsafe ask about.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from autopilot.vehicle.actuators import N_CONTROLS, controls_valid, from_actuator_set
from autopilot.vehicle.airframe import Airframe
from autopilot.wire.output_profiles import ArdupilotRcOverride
from sitl.flight_controller.identity import addressed_to_us
from sitl.flight_controller.outputs import CUT
from sitl.flight_controller.status import VehicleStatus

REJECT_REASONS = ("non_finite", "range", "target", "group", "index", "rc_missing")
ACTUATOR_MESSAGES = frozenset({"SET_ACTUATOR_CONTROL_TARGET", "HIL_ACTUATOR_CONTROLS",
                               "RC_CHANNELS_OVERRIDE"})


@dataclass(frozen=True)
class Setpoint:
    """One actuator command as the flight controller received it."""

    controls: tuple[float, ...]  # normalised [T1, T2, alpha1, alpha2, beta1, beta2]
    reason: str | None = None  # one of REJECT_REASONS, None when valid
    stamp: int = 0  # us, time_usec of the state it answers; 0: unstamped
    passthrough: bool = False  # an RC override: drives the outputs in any mode once armed

    @property
    def addressed(self) -> bool:
        """False for a command meant for another vehicle: no lockstep answer, only counted."""
        return self.reason != "target"


def checked(controls: Sequence[float], reason: str | None = None, stamp: int = 0,
            passthrough: bool = False) -> Setpoint:
    """A :class:`Setpoint` with ``reason`` or, when None, the range checks' verdict."""
    controls = tuple(controls)
    if reason is None and not controls_valid(controls):  # the one check of a valid command
        reason = "range" if all(math.isfinite(c) for c in controls) else "non_finite"
    return Setpoint(controls, reason, stamp, passthrough)


class ActuatorAcceptance:
    """How the SITL reads each kind of actuator command (PX4 conventions, plus RC passthrough).

    Parameters
    ----------
    airframe : Airframe
        The PWM output mapping of RC overrides.
    """

    def __init__(self, airframe: Airframe) -> None:
        self.airframe = airframe
        self.rc_profile = ArdupilotRcOverride(airframe)  # its channels: RCIN9..14

    def from_message(self, msg: Any) -> Setpoint:
        """A SET_ACTUATOR_CONTROL_TARGET, HIL_ACTUATOR_CONTROLS or RC_CHANNELS_OVERRIDE."""
        mtype = msg.get_type()
        if mtype == "HIL_ACTUATOR_CONTROLS":
            return checked(msg.controls[:N_CONTROLS], stamp=msg.time_usec)
        if not addressed_to_us(msg):
            return Setpoint(CUT, "target")
        if mtype == "SET_ACTUATOR_CONTROL_TARGET":
            return checked(msg.controls[:N_CONTROLS], "group" if msg.group_mlx != 0 else None,
                           stamp=msg.time_usec)
        controls = self._rc_controls(msg)
        if controls is None:
            return Setpoint(CUT, "rc_missing", passthrough=True)
        return checked(controls, passthrough=True)

    def from_do_set_actuator(self, msg: Any, params: list[float]) -> Setpoint:
        """A MAV_CMD_DO_SET_ACTUATOR (COMMAND_LONG or COMMAND_INT) with its seven params."""
        if not addressed_to_us(msg):
            return Setpoint(CUT, "target")
        return checked(from_actuator_set(params[:N_CONTROLS]), None if params[6] == 0 else "index")

    def obeys(self, status: VehicleStatus, setpoint: Setpoint) -> bool:
        """True when a valid command drives the outputs: armed, and OFFBOARD or passthrough."""
        return status.armed and (status.mode.offboard or setpoint.passthrough)

    def _rc_controls(self, msg: Any) -> tuple[float, ...] | None:
        decoded = self.rc_profile.decode(msg)
        return None if decoded is None else decoded[1]


class SetpointStream:
    """The last valid actuator command and when it came.

    Parameters
    ----------
    timeout_steps : int
        Offboard-loss timeout in physics steps: a stream older than this is not fresh.
    """

    def __init__(self, timeout_steps: int) -> None:
        self.timeout_steps = timeout_steps
        self.last_valid: tuple[float, ...] = CUT  # normalised controls
        self.last_valid_step: int | None = None  # physics step it came at; None: never

    def record(self, controls: tuple[float, ...], step: int) -> None:
        """A valid command arrived at physics step ``step``."""
        self.last_valid = tuple(float(c) for c in controls)
        self.last_valid_step = step

    def fresh(self, step: int) -> bool:
        """True when a valid command came less than the timeout before ``step``."""
        return (self.last_valid_step is not None
                and step - self.last_valid_step < self.timeout_steps)

    @property
    def loss_deadline(self) -> int:
        """The physics step at which the stream counts as lost (from step 0 when never seen)."""
        last = self.last_valid_step if self.last_valid_step is not None else 0
        return last + self.timeout_steps
