"""Arming and flight-mode switching with their checks (PX4's Commander, in small).

Pre-arm checks: landed, tilt at most ``max_arm_tilt_deg``, no active failsafe, and in OFFBOARD
a valid actuator command within the offboard-loss timeout; a failed check gives COMMAND_ACK
DENIED and a STATUSTEXT "Arming denied: <reason>". MAV_CMD_COMPONENT_ARM_DISARM with
:data:`~autopilot.wire.protocol.FORCE_ARM_DISARM` in param2 skips the checks, and disarms in
the air. Entering OFFBOARD needs the same fresh stream. Every change of arming or mode is
announced at once with a HEARTBEAT. A firmware personality with other checks overrides
:meth:`Commander.prearm_failure`.
"""

from __future__ import annotations

import math

from autopilot.wire.endpoint import mavlink
from autopilot.wire.protocol import FORCE_ARM_DISARM
from sitl.clock import SimClock
from sitl.flight_controller.intake import SetpointStream
from sitl.flight_controller.modes import decode_mode_request
from sitl.flight_controller.outputs import CUT, Outputs
from sitl.flight_controller.reporting import Reporter
from sitl.flight_controller.status import VehicleStatus, heartbeat_message
from sitl.plant import Plant

M = mavlink


def tilt_deg(roll: float, pitch: float) -> float:
    """Angle between the body z axis and the vertical [deg], from roll and pitch [rad]."""
    return math.degrees(math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch)))))


class Commander:
    """Arms, disarms and switches modes of a :class:`VehicleStatus`.

    Parameters
    ----------
    status : VehicleStatus
        The state changed.
    plant : Plant
        Ground contact and attitude of the pre-arm checks.
    outputs : Outputs
        Cut on disarm, the companion's command on entering OFFBOARD.
    stream : SetpointStream
        The companion's valid actuator stream.
    clock : SimClock
        Simulation time (the stream's freshness).
    reporter : Reporter
        STATUSTEXT and HEARTBEAT on every link.
    max_arm_tilt_deg : float
        Pre-arm level check [deg].
    """

    def __init__(self, status: VehicleStatus, plant: Plant, outputs: Outputs,
                 stream: SetpointStream, clock: SimClock, reporter: Reporter,
                 max_arm_tilt_deg: float) -> None:
        self.status = status
        self.plant = plant
        self.outputs = outputs
        self.stream = stream
        self.clock = clock
        self.reporter = reporter
        self.max_arm_tilt_deg = max_arm_tilt_deg

    def prearm_failure(self) -> str | None:
        """Why arming would be denied now, or None when every pre-arm check passes."""
        reason = self.sitl_failure()
        if reason is None and self.status.mode.offboard and not self.stream.fresh(
                self.clock.step):
            reason = "no offboard actuator stream"
        return reason

    def sitl_failure(self) -> str | None:
        """The SITL's own checks (a personality words them its way): failsafe, landed, level."""
        if self.status.failsafe_active:
            return "failsafe active"
        if not self.plant.on_ground:
            return "vehicle not landed"
        roll, pitch, _ = self.plant.vehicle_state().attitude
        tilt = tilt_deg(roll, pitch)
        if tilt > self.max_arm_tilt_deg:
            return f"vehicle not level ({tilt:.0f} deg)"
        return None

    def arm_disarm(self, arm: float, force: float) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM (param1 1 arm / 0 disarm, param2 force); a MAV_RESULT."""
        forced = force == FORCE_ARM_DISARM
        status = self.status
        if arm == 1:
            if status.armed:
                return M.MAV_RESULT_ACCEPTED
            reason = None if forced else self.prearm_failure()
            if reason is not None:
                self.reporter.statustext(M.MAV_SEVERITY_CRITICAL, f"Arming denied: {reason}")
                return M.MAV_RESULT_DENIED
            status.armed = True
            self.outputs.apply(self.stream.last_valid if status.mode.offboard else CUT)
            self.reporter.statustext(M.MAV_SEVERITY_INFO, "Armed")
        elif arm == 0:
            if not status.armed:
                return M.MAV_RESULT_ACCEPTED
            if not self.plant.on_ground and not forced:
                self.reporter.statustext(M.MAV_SEVERITY_CRITICAL, "Disarming denied: not landed")
                return M.MAV_RESULT_DENIED
            self.disarm("Disarmed")
        else:
            return M.MAV_RESULT_DENIED
        self.announce()
        return M.MAV_RESULT_ACCEPTED

    def set_mode(self, base: float, main: float, sub: float) -> int:
        """MAV_CMD_DO_SET_MODE (params 1-3, :func:`decode_mode_request`); a MAV_RESULT."""
        mode, result = decode_mode_request(base, main, sub)
        if mode is None:
            return result
        if mode.offboard and not self.stream.fresh(self.clock.step):
            self.reporter.statustext(M.MAV_SEVERITY_CRITICAL,
                                     "Offboard denied: no valid actuator stream")
            return M.MAV_RESULT_DENIED
        status = self.status
        if mode == status.mode:
            return M.MAV_RESULT_ACCEPTED
        status.mode = mode
        self.reporter.statustext(M.MAV_SEVERITY_INFO, f"Mode {mode.name}")
        if status.armed:
            if mode.offboard:
                self.outputs.apply(self.stream.last_valid)
            elif self.plant.on_ground:
                self.outputs.apply(CUT)
        self.announce()
        return M.MAV_RESULT_ACCEPTED

    def disarm(self, text: str, severity: int = M.MAV_SEVERITY_INFO) -> None:
        """Disarm now: thrust cut, RC passthrough off, STATUSTEXT ``text``."""
        self.status.armed = False
        self.status.rc_override = False
        self.outputs.apply(CUT)
        self.reporter.statustext(severity, text)

    def announce(self) -> None:
        """A HEARTBEAT on every link now, after a change of arming, mode or failsafe."""
        self.reporter.broadcast(heartbeat_message(self.status))
