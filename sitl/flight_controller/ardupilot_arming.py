"""ArduCopter's arming, disarming and mode changes, with its checks and texts.

Sources (ArduPilot files and functions; [rule] ids: docs/firmware/ardupilot.md):

* libraries/GCS_MAVLink/GCS_Common.cpp ``handle_command_component_arm_disarm``: param1 1 arms
  (already armed: ACCEPTED), param2 2989 or 21196 skips the checks, a refusal is
  **MAV_RESULT_FAILED**; param1 0 disarms (21196 forces), refused: FAILED; other param1
  UNSUPPORTED. [AP-ARM-1]
* libraries/AP_Arming/AP_Arming.cpp ``AP_Arming::arm``: ``running_arming_checks`` is set while
  the pre-arm and arm checks of a request run, so each failure reads "Arm: <text>"
  (``check_failed``), severity CRITICAL; forced arming runs only ``mandatory_checks`` (RC
  calibration, serial protocols: healthy in the SITL). [AP-ARM-2]
* ArduCopter/AP_Arming.cpp (4.5), in order: ``run_pre_arm_checks``: "Motors: %s" from
  ``AP_Motors::arming_checks`` ("Check frame class and type") and
  ``AP_MotorsMulticopter::arming_checks`` ("no SERVOx_FUNCTION set to Motor%u"), always, and
  nothing else is checked when it fails; with ARMING_CHECK 0 only ``mandatory_checks``;
  else ``gcs_failsafe_check`` "GCS failsafe on", ``rc_throttle_failsafe_checks`` (RC bit, with
  FS_THR_ENABLE): "RC not found", "Throttle below failsafe"; ``mandatory_gps_checks`` "Need
  Position Estimate" in GPS modes; ``alt_checks`` "Need Alt Estimate". Then ``arm_checks``:
  "%s mode not armable"; with checks: "Leaning" (INS bit, ANGLE_MAX), "Throttle too high" (RC
  bit; manual-throttle modes: any throttle above the RC3 dead zone). [AP-ARM-3, AP-ARM-4]
* ArduCopter/mode.cpp ``Copter::set_mode``: armed, a mode needing a position is refused
  without one ("Mode change to %s failed: requires position"); disarmed, any mode. [AP-MD-2]
* ArduPilot SITL builds announce "Arming motors" / "Disarming motors"
  (``AP_Arming_Copter::arm`` / ``disarm``, ``send_arm_disarm_statustext``). [AP-ARM-5]
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Protocol

from autopilot.wire.endpoint import mavlink
from sitl.flight_controller.ardupilot_modes import CopterMode, decode_mode_request
from sitl.flight_controller.ardupilot_params import FRAME_MOTORS, FRAME_SCRIPTING_MATRIX
from sitl.flight_controller.commander import Commander, tilt_deg

if TYPE_CHECKING:
    from sitl.clock import SimClock
    from sitl.flight_controller.lockstep import Lockstep
    from sitl.flight_controller.rc_input import RcInputs
    from sitl.flight_controller.reporting import Reporter
    from sitl.flight_controller.servos import ServoOutputs
    from sitl.flight_controller.status import VehicleStatus

M = mavlink
MAGIC_FORCE_ARM = 2989  # GCS_MAVLINK magic_force_arm_value
MAGIC_FORCE_ARM_DISARM = 21196  # GCS_MAVLINK magic_force_arm_disarm_value
ARMING_CHECK_ALL, ARMING_CHECK_INS, ARMING_CHECK_RC = 1, 16, 64  # AP_Arming::ArmingChecks
THROTTLE_ZERO_PWM = 1130  # us: RC3_MIN 1100 + RC3_DZ 30, control_in 0 at or below
THROTTLE_MID_TOP_PWM = 1580  # us: mid stick + THR_DZ 100 (get_pilot_desired_climb_rate > 0)


class Copter(Protocol):
    """What ArduCopter's arming checks and timed events (:mod:`.ardupilot_events`) read of the
    personality, :class:`sitl.flight_controller.ardupilot.ArduCopter`, so neither imports it."""

    @property
    def clock(self) -> SimClock: ...
    @property
    def commander(self) -> CopterCommander: ...
    @property
    def lockstep(self) -> Lockstep: ...
    @property
    def rc(self) -> RcInputs: ...
    @property
    def reporter(self) -> Reporter: ...
    @property
    def script_host(self) -> Any: ...
    @property
    def servos(self) -> ServoOutputs: ...
    @property
    def status(self) -> VehicleStatus: ...

    def param(self, name: str) -> float: ...
    def origin_set(self) -> bool: ...
    def land_complete(self) -> bool: ...
    def on_arming_change(self) -> None: ...
    def read_mode_switch(self) -> None: ...
    def update_outputs(self) -> None: ...


class CopterCommander(Commander):
    """Arms, disarms and switches modes as ArduCopter does; :meth:`bind` to the personality."""

    fc: Copter

    def bind(self, fc: Copter) -> None:
        """Attach the personality whose parameters, RC input and estimator the checks read."""
        self.fc = fc

    # -- checks ----------------------------------------------------------------------------

    def _check(self, bit: int) -> bool:
        checks = int(self.fc.param("ARMING_CHECK"))
        return bool(checks & ARMING_CHECK_ALL or checks & bit)

    def motor_failure(self) -> str | None:
        """The mandatory motor check (AP_Motors*::arming_checks), or None."""
        frame = int(self.fc.param("FRAME_CLASS"))
        host = self.fc.script_host
        scripted = host is not None and getattr(host, "motors_initialised", False)
        if frame not in FRAME_MOTORS or (frame == FRAME_SCRIPTING_MATRIX and not scripted):
            return "Motors: Check frame class and type"
        motor = self.fc.servos.missing_motor()
        if motor is not None:
            return f"Motors: no SERVOx_FUNCTION set to Motor{motor}"
        return None

    def arming_failures(self) -> list[str]:
        """Every text an arming request would report now (without "Arm: "), [] to arm."""
        motors = self.motor_failure()
        if motors is not None:
            return [motors]
        mode: CopterMode = self.status.mode  # type: ignore[assignment]
        fc = self.fc
        failures = []
        checks = int(fc.param("ARMING_CHECK"))
        if checks != 0:
            if self.status.failsafe_active:
                failures.append("GCS failsafe on")
            script_failure = getattr(fc.script_host, "arming_failure", None)
            if script_failure:  # AP_Arming::scripting_checks: "Scripting: <error>"
                failures.append(script_failure)
            if self._check(ARMING_CHECK_RC) and int(fc.param("FS_THR_ENABLE")) != 0:
                if not (fc.rc.has_had_rc_receiver or fc.rc.has_had_rc_override):
                    failures.append("RC not found")
                elif fc.rc.radio_in[2] < fc.param("FS_THR_VALUE"):
                    failures.append("Throttle below failsafe")
        if mode.requires_position and not fc.origin_set():
            failures.append("Need Position Estimate")
        if not mode.manual_throttle and not fc.origin_set():
            failures.append("Need Alt Estimate")
        if failures:
            return failures
        return self._arm_check_failures(mode, checks)

    def _arm_check_failures(self, mode: CopterMode, checks: int) -> list[str]:
        if not mode.allows_arming:
            return [f"{mode.name} mode not armable"]
        if checks == 0:
            return []
        if self._check(ARMING_CHECK_INS):
            roll, pitch, _ = self.plant.vehicle_state().attitude
            if tilt_deg(roll, pitch) * 100.0 > self.fc.param("ANGLE_MAX"):
                return ["Leaning"]
        throttle = self.fc.rc.radio_in[2]
        gcs_high_ok = mode.number in (4, 20)  # GUIDED, GUIDED_NOGPS from the GCS
        if self._check(ARMING_CHECK_RC) and not gcs_high_ok:
            limit = THROTTLE_ZERO_PWM if mode.manual_throttle else THROTTLE_MID_TOP_PWM
            if throttle > limit:
                return ["Throttle too high"]
        return []

    # -- commands --------------------------------------------------------------------------

    def arm_disarm(self, arm: float, force: float) -> int:
        """MAV_CMD_COMPONENT_ARM_DISARM as ArduPilot answers it; a MAV_RESULT."""
        status = self.status
        if arm == 1:
            if status.armed:
                return M.MAV_RESULT_ACCEPTED
            if force not in (MAGIC_FORCE_ARM, MAGIC_FORCE_ARM_DISARM):
                failures = self.arming_failures()
                for text in failures:
                    self.reporter.statustext(M.MAV_SEVERITY_CRITICAL, f"Arm: {text}")
                if failures:
                    return M.MAV_RESULT_FAILED
                if int(self.fc.param("ARMING_CHECK")) == 0:
                    self.reporter.statustext(M.MAV_SEVERITY_WARNING,
                                             "Warning: Arming Checks Disabled")
            self.arm()
            return M.MAV_RESULT_ACCEPTED
        if arm == 0:
            if not status.armed:
                return M.MAV_RESULT_ACCEPTED
            # AP_Arming_Copter::disarm: from the GCS only when landed, unless forced
            if force != MAGIC_FORCE_ARM_DISARM and not self.fc.land_complete():
                return M.MAV_RESULT_FAILED
            self.disarm("Disarming motors")
            self.announce()
            return M.MAV_RESULT_ACCEPTED
        return M.MAV_RESULT_UNSUPPORTED

    def arm(self) -> None:
        """Arm now (the checks passed or were skipped)."""
        self.status.armed = True
        self.reporter.statustext(M.MAV_SEVERITY_INFO, "Arming motors")
        self.fc.on_arming_change()
        self.announce()

    def disarm(self, text: str, severity: int = M.MAV_SEVERITY_INFO) -> None:
        """Disarm now; RCIN passthrough outputs keep following their inputs."""
        self.status.armed = False
        self.reporter.statustext(severity, text)
        self.fc.on_arming_change()

    def set_mode(self, base: float, main: float, sub: float) -> int:
        """MAV_CMD_DO_SET_MODE (param1 base mode, param2 custom mode); a MAV_RESULT."""
        mode, result = decode_mode_request(base, main)
        if mode is None:
            if result == M.MAV_RESULT_FAILED and math.isfinite(main):
                self.reporter.statustext(M.MAV_SEVERITY_WARNING, f"No such mode {int(main)}")
            return result
        return self.change_mode(mode)

    def change_mode(self, mode: CopterMode) -> int:
        """Copter::set_mode: ACCEPTED, or FAILED with ArduCopter's text."""
        status = self.status
        if mode == status.mode:
            return M.MAV_RESULT_ACCEPTED
        if status.armed and mode.requires_position and not self.fc.origin_set():
            self.reporter.statustext(M.MAV_SEVERITY_WARNING,
                                     f"Mode change to {mode.name} failed: requires position")
            return M.MAV_RESULT_FAILED
        status.mode = mode  # type: ignore[assignment]  # the FlightMode interface
        self.announce()  # Copter::set_mode: gcs().send_message(MSG_HEARTBEAT)
        return M.MAV_RESULT_ACCEPTED
