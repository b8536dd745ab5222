"""PX4's offboard signal, its actuator-set outputs and its offboard-loss failsafe.

[Rule] ids: docs/firmware/px4.md.

* :class:`OffboardSignal`: the ``offboard_control_mode`` topic. Arming in and switching to
  OFFBOARD, and the offboard-loss deadline, follow its age against COM_OF_LOSS_T
  (v1.14 ``HealthAndArmingChecks/checks/offboardCheck.cpp`` ``OffboardChecks::checkAndReport``;
  v1.13 ``Commander::offboard_control_update``), not the actuator commands themselves. [PX4-OB-1]
* :func:`setpoint_keepalive`: whether a SET_POSITION_TARGET_LOCAL_NED publishes one
  (``mavlink_receiver.cpp`` ``handle_message_set_position_target_local_ned``). [PX4-OB-2]
* :class:`ActuatorSetOutputs`: v1.14's "Peripheral via Actuator Set" outputs
  (``src/lib/mixer_module/functions/FunctionActuatorSet.hpp`` and ``mixer_module.cpp``). [PX4-OB-5]
* :class:`Px4v113Failsafe`, :class:`Px4v114Failsafe`: what offboard loss does to the outputs.
  [PX4-FS-1, PX4-FS-2]
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

from autopilot.vehicle.actuators import N_CONTROLS, from_actuator_set, to_actuator_set
from autopilot.vehicle.airframe import Airframe
from autopilot.wire.endpoint import mavlink
from sitl.flight_controller.failsafe import Failsafe
from sitl.flight_controller.intake import SetpointStream
from sitl.flight_controller.modes import FlightMode
from sitl.flight_controller.outputs import CUT
from sitl.flight_controller.params import ParameterTable
from sitl.flight_controller.px4_params import (
    ACTUATOR_SET_1,
    ACTUATOR_SETS,
    OBL_ACT_V113,
    OBL_RC_ACT_V114,
)

M = mavlink
_POSITION = (M.POSITION_TARGET_TYPEMASK_X_IGNORE, M.POSITION_TARGET_TYPEMASK_Y_IGNORE,
             M.POSITION_TARGET_TYPEMASK_Z_IGNORE)
_VELOCITY = (M.POSITION_TARGET_TYPEMASK_VX_IGNORE, M.POSITION_TARGET_TYPEMASK_VY_IGNORE,
             M.POSITION_TARGET_TYPEMASK_VZ_IGNORE)
_ACCEL = (M.POSITION_TARGET_TYPEMASK_AX_IGNORE, M.POSITION_TARGET_TYPEMASK_AY_IGNORE,
          M.POSITION_TARGET_TYPEMASK_AZ_IGNORE)
# the navigation modes COM_OBL_RC_ACT 0..5 switch to (failsafe.cpp fromOffboardLossActParam),
# as PX4 main / AUTO sub modes (px4_custom_mode.h)
FALLBACK_MODES_V114 = {"Position": FlightMode(3), "Altitude": FlightMode(2),
                       "Stabilized": FlightMode(7), "Return": FlightMode(4, 5),
                       "Land": FlightMode(4, 6), "Hold": FlightMode(4, 3)}


class OffboardSignal(SetpointStream):
    """The last valid actuator command, and PX4's ``offboard_control_mode`` keepalive.

    :meth:`fresh` and :attr:`loss_deadline` (the OFFBOARD switch, the pre-arm check, the
    failsafe) follow the keepalive; :meth:`record` keeps the last valid command.
    """

    def __init__(self, timeout_steps: int) -> None:
        super().__init__(timeout_steps)
        self.signal_step: int | None = None  # physics step of the last offboard_control_mode

    def keepalive(self, step: int) -> None:
        """An ``offboard_control_mode`` was published at physics step ``step``."""
        self.signal_step = step

    def fresh(self, step: int) -> bool:
        """True while the keepalive is younger than COM_OF_LOSS_T (``data_is_recent``)."""
        return self.signal_step is not None and step - self.signal_step < self.timeout_steps

    @property
    def loss_deadline(self) -> int:
        """The physics step at which the offboard signal counts as lost."""
        return (self.signal_step or 0) + self.timeout_steps


def setpoint_keepalive(msg: Any) -> str | None:
    """Why a SET_POSITION_TARGET_LOCAL_NED publishes no ``offboard_control_mode``, or None
    when it does (``handle_message_set_position_target_local_ned``, the text PX4 logs).

    MAV_FRAME_LOCAL_NED takes position, velocity and acceleration; MAV_FRAME_BODY_NED only
    velocity and acceleration. A field counts when its ignore bit is clear and its value is
    finite; acceleration with the FORCE bit is refused.
    """
    frame, mask = msg.coordinate_frame, msg.type_mask
    if frame not in (M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_NED):
        return f"SET_POSITION_TARGET_LOCAL_NED coordinate frame {frame} unsupported"

    def used(bits: Sequence[int], values: Sequence[float]) -> bool:
        return any(not mask & b and math.isfinite(v) for b, v in zip(bits, values, strict=True))

    position = frame == M.MAV_FRAME_LOCAL_NED and used(_POSITION, (msg.x, msg.y, msg.z))
    velocity = used(_VELOCITY, (msg.vx, msg.vy, msg.vz))
    accel = used(_ACCEL, (msg.afx, msg.afy, msg.afz))
    if accel and mask & M.POSITION_TARGET_TYPEMASK_FORCE_SET:
        return "SET_POSITION_TARGET_LOCAL_NED force not supported"
    if not (position or velocity or accel):
        return "SET_POSITION_TARGET_LOCAL_NED invalid"
    return None


class ActuatorSetOutputs:
    """v1.14's actuator-set outputs: the latched DO_SET_ACTUATOR values, per output function.

    ``FunctionActuatorSet::update``: index ``(int)(param7 + 0.5)`` 0 stores params 1-6 as sent
    (NaN included) and nothing ever clears them: latched, no timeout. ``MixingOutput::update``:
    output i takes the value of the function PWM_MAIN_FUNCi names when armed, or prearmed
    (``allowPrearmControl`` is true for this function); otherwise, and for a NaN, its disarmed
    value (``output_limit_calc_single``); values are clamped to -1..1 (``interpolate``).
    An output with another function is left at its disarmed value: the SITL does not model
    PX4's control allocator driving Motor/Servo functions.

    Parameters
    ----------
    airframe : Airframe
        Which MAIN output carries which of the six controls.
    params : ParameterTable
        PWM_MAIN_FUNCn.
    """

    def __init__(self, airframe: Airframe, params: ParameterTable) -> None:
        self.airframe = airframe
        self.params = params
        self.values = [math.nan] * ACTUATOR_SETS  # FunctionActuatorSet::_data, PX4's -1..1
        self.disarmed = to_actuator_set(CUT)  # each output's disarmed value, PX4's -1..1

    def set(self, params: Sequence[float]) -> bool:
        """A DO_SET_ACTUATOR with params 1-7; True when it was index 0 (stored)."""
        if not math.isfinite(params[6]) or int(params[6] + 0.5) != 0:
            return False
        self.values = [float(v) for v in params[:ACTUATOR_SETS]]
        return True

    def controls(self, active: bool) -> tuple[float, ...]:
        """The normalised command the outputs carry: armed or prearmed (``active``) or not."""
        out = list(self.disarmed)
        if active:
            for j, ch in enumerate(self.airframe.outputs[:N_CONTROLS]):
                name = f"PWM_MAIN_FUNC{ch.channel}"
                func = int(self.params[name]) if name in self.params else 0
                k = func - ACTUATOR_SET_1
                if 0 <= k < ACTUATOR_SETS and math.isfinite(self.values[k]):
                    out[j] = min(1.0, max(-1.0, self.values[k]))
        return from_actuator_set(out)


class Px4v113Failsafe(Failsafe):
    """v1.13 offboard loss: COM_OBL_ACT (no RC in the SITL) picks disarm, hold-trim, land or
    nothing (-1 Disabled); PX4's own controllers fly the fallback mode through the vehicle's
    mixer, which the own hold/land loop stands in for."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.params: ParameterTable | None = None  # COM_OBL_ACT; set by the personality

    def action(self) -> str | None:
        """The configured action, None when COM_OBL_ACT disables the failsafe."""
        if self.params is None:
            return self.config.action
        return OBL_ACT_V113.get(int(self.params["COM_OBL_ACT"]), "land")

    def deadline(self) -> int | None:
        return None if self.action() is None else super().deadline()

    def trigger(self) -> None:
        action = self.action()
        if action is not None and action != self.config.action:
            self.config = replace(self.config, action=action)
        super().trigger()


class Px4v114Failsafe(Failsafe):
    """v1.14 offboard loss (``Failsafe::checkModeFallback``): COM_OBL_RC_ACT 7 Disarm (and 6
    Terminate) put every output to its disarmed value; 0..5 switch the navigation mode, and
    the actuator-set outputs stay latched, since PX4's own controllers drive none of them. The
    SITL never flies the vehicle itself on this firmware."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.params: ParameterTable | None = None  # COM_OBL_RC_ACT; set by the personality
        self.after_change: Callable[[], None] = lambda: None  # the outputs' refresh
        self._resume: FlightMode | None = None  # the mode to return to with the signal

    def own_control_active(self) -> bool:
        return False

    def trigger(self) -> None:
        value = 7 if self.params is None else int(self.params["COM_OBL_RC_ACT"])
        name = OBL_RC_ACT_V114.get(value, "Position")
        self.status.failsafe_active = True
        self.counters.failsafes += 1
        if name in ("Disarm", "Terminate"):
            self.commander.disarm(f"Failsafe: no offboard signal, {name}",
                                  M.MAV_SEVERITY_CRITICAL)
            self.after_change()
        else:
            self._resume = self.status.mode
            self.status.mode = FALLBACK_MODES_V114[name]
            self.commander.reporter.statustext(
                M.MAV_SEVERITY_CRITICAL, f"Failsafe: no offboard signal, {name}")
        self.commander.announce()

    def regained(self) -> None:
        if self._resume is not None:
            self.status.mode, self._resume = self._resume, None
        super().regained()
        self.commander.announce()
