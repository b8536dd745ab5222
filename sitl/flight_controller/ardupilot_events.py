"""ArduCopter's timed behaviour: EKF origin, RC and script timeouts, GCS failsafe, auto disarm.

It takes the core's failsafe slot (``next_event`` / ``on_step``): ArduCopter has no offboard
loss and no hold loop of its own for outputs it does not mix. Rules
(ArduPilot files and functions; [rule] ids: docs/firmware/ardupilot.md):

* EKF origin: LOCAL_POSITION_NED and position checks need it (GCS_Common.cpp
  ``send_local_position``); the EKF sets it on its first good GPS fix. Modelled: after
  :data:`EKF_ORIGIN_DELAY_S` of simulation time, or of wall time before the first lockstep
  tick (a real flight controller boots before the companion talks; before that tick the
  simulation clock stands still), so runs stay deterministic from the first tick on. [AP-SR-3]
* GCS failsafe (ArduCopter/events.cpp ``failsafe_gcs_check``, ``failsafe_gcs_on_event``): with
  FS_GCS_ENABLE != 0, once our GCS (SYSID_MYGCS: HEARTBEAT or RC override) was seen, after
  FS_GCS_TIMEOUT [s] of silence: ``RC_Channels::clear_overrides()`` (radio_in is not re-read:
  without a receiver the passthrough outputs keep the last override); disarmed: "GCS
  Failsafe"; ``should_disarm_on_failsafe()`` (STABILIZE/ACRO with zero throttle, or landed):
  disarm, "GCS Failsafe - Disarming"; else RTL (1) or LAND (5). Back: "GCS Failsafe Cleared".
  [AP-EV-1]
* Auto disarm (ArduCopter/motors.cpp ``auto_disarm_check``): armed, DISARM_DELAY != 0, zero
  throttle and landed for DISARM_DELAY [s] -> disarm. With no throttle on RC3 ArduCopter's
  land detector sees a landed vehicle whatever the passthrough outputs do. [AP-EV-2]
"""

from __future__ import annotations

import time

from autopilot.wire.endpoint import mavlink
from sitl.flight_controller.ardupilot_arming import Copter
from sitl.flight_controller.ardupilot_modes import CopterMode

M = mavlink
EKF_ORIGIN_DELAY_S = 1.0  # s, boot to EKF origin (GPS fix and EKF settling, shortened)
RTL, LAND = 6, 9
FS_GCS_LAND = 5  # FS_GCS_ENABLE: 5 Land; 1 (and the others modelled here) RTL


class CopterEvents:
    """The personality's timed events, in the core's failsafe slot.

    Parameters
    ----------
    fc : Copter
        The personality (clock, parameters, RC input, servos, commander).
    """

    def __init__(self, fc: Copter) -> None:
        self.fc = fc
        self.origin = False  # the EKF has an origin (position estimate available)
        self.boot_wall = time.monotonic()  # s wall: the clock of the origin before the first tick
        self._low_since_ms: int | None = None  # auto disarm: zero throttle and landed since
        self.gcs_failsafes = 0

    # -- the core's failsafe interface ----------------------------------------------------

    def next_event(self) -> int | None:
        """The next physics step an event is due, None when none is."""
        fc, clock = self.fc, self.fc.clock
        times_ms: list[int] = []
        if not self.origin:
            times_ms.append(int(EKF_ORIGIN_DELAY_S * 1000))
        if fc.rc.has_had_rc_receiver:
            expiry = fc.rc.override_expiry_ms()
            if expiry is not None:
                times_ms.append(expiry)
        loop = fc.servos.next_loop_ms()  # an override counting down: every main loop
        if loop is not None:
            times_ms.append(loop)
        for due in (self._gcs_deadline_ms(), self._disarm_deadline_ms()):
            if due is not None:
                times_ms.append(due)
        host = fc.script_host
        if host is not None and hasattr(host, "next_due_ms"):
            due = host.next_due_ms()
            if due is not None:
                times_ms.append(int(due))
        elif host is not None and getattr(host, "running", False):  # look every main loop
            period_us = fc.servos.loop_period_us()
            times_ms.append(((clock.time_boot_ms * 1000 // period_us + 1) * period_us + 999)
                            // 1000)
        future = [t for t in times_ms if t > clock.time_boot_ms]
        if not future:
            return None
        return max(clock.step + 1, clock.steps_ceil(min(future) / 1000.0))

    def on_step(self, step: int) -> None:
        """At physics step ``step``: whatever is due, then the outputs."""
        fc = self.fc
        now = fc.clock.time_boot_ms
        self.origin_set()
        fc.rc.refresh(now)
        fc.read_mode_switch()
        self._gcs_failsafe(now)
        self._auto_disarm(now)
        fc.servos.main_loops(now)
        if fc.script_host is not None:
            fc.script_host.run_due(now)
        fc.update_outputs()

    def regained(self) -> None:
        """The core's offboard-regained hook: ArduCopter has no offboard stream."""

    # -- EKF origin -----------------------------------------------------------------------

    def origin_set(self) -> bool:
        """True once the EKF has an origin (see the module docstring)."""
        if not self.origin:
            lockstep = self.fc.lockstep
            waited = self.fc.clock.seconds
            if lockstep.enabled and not lockstep.started:
                waited = max(waited, time.monotonic() - self.boot_wall)
            self.origin = waited >= EKF_ORIGIN_DELAY_S
        return self.origin

    # -- GCS failsafe ---------------------------------------------------------------------

    def _gcs_deadline_ms(self) -> int | None:
        fc = self.fc
        seen = fc.rc.gcs_seen_ms
        if int(fc.param("FS_GCS_ENABLE")) == 0 or seen is None or fc.status.failsafe_active:
            return None
        return seen + int(fc.param("FS_GCS_TIMEOUT") * 1000.0) + 1

    def _gcs_failsafe(self, now: int) -> None:
        fc, status = self.fc, self.fc.status
        seen = fc.rc.gcs_seen_ms
        if int(fc.param("FS_GCS_ENABLE")) == 0 or seen is None:
            return
        lost = now - seen > fc.param("FS_GCS_TIMEOUT") * 1000.0
        if lost and not status.failsafe_active:
            status.failsafe_active = True
            self.gcs_failsafes += 1
            fc.rc.clear_overrides()
            commander, reporter = fc.commander, fc.reporter
            if not status.armed:
                reporter.statustext(M.MAV_SEVERITY_WARNING, "GCS Failsafe")
            elif fc.land_complete():
                commander.disarm("GCS Failsafe - Disarming", M.MAV_SEVERITY_WARNING)
            else:
                reporter.statustext(M.MAV_SEVERITY_WARNING, "GCS Failsafe")
                action = LAND if int(fc.param("FS_GCS_ENABLE")) == FS_GCS_LAND else RTL
                if commander.change_mode(CopterMode(action)) != M.MAV_RESULT_ACCEPTED:
                    commander.change_mode(CopterMode(LAND))  # RTL without position: LAND
            commander.announce()
        elif not lost and status.failsafe_active:
            status.failsafe_active = False
            fc.reporter.statustext(M.MAV_SEVERITY_WARNING, "GCS Failsafe Cleared")
            fc.commander.announce()

    # -- auto disarm ----------------------------------------------------------------------

    def _disarm_deadline_ms(self) -> int | None:
        delay = self._disarm_delay_ms()
        if self._low_since_ms is None or delay == 0:
            return None
        return self._low_since_ms + delay

    def _disarm_delay_ms(self) -> int:
        return 1000 * max(0, min(127, int(self.fc.param("DISARM_DELAY"))))

    def _auto_disarm(self, now: int) -> None:
        fc = self.fc
        delay = self._disarm_delay_ms()
        if not fc.status.armed or delay == 0 or not fc.land_complete():
            self._low_since_ms = now if fc.status.armed else None
            return
        if self._low_since_ms is None:
            self._low_since_ms = now
        if now - self._low_since_ms >= delay:
            fc.commander.disarm("Disarming motors")
            fc.commander.announce()

    def armed(self, now: int) -> None:
        """Arming starts the auto-disarm timer (motors.cpp: auto_disarm_begin)."""
        self._low_since_ms = now
