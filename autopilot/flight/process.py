"""The autopilot process: fly a mission over a MAVLink link (SPEC section 5).

Sequence: heartbeat at 1 Hz as an onboard controller (component 191); wait for the flight
controller's HEARTBEAT; request ATTITUDE and LOCAL_POSITION_NED at the control rate
(SET_MESSAGE_INTERVAL, acknowledged, retried); answer every new state with exactly one
actuator command (zero thrust before take-off, which also feeds PX4's offboard setpoint
requirement and the SITL's lockstep clock); enter offboard (DO_SET_MODE 1/6) and arm, both
acknowledged and retried; fly the mission's trajectory from the first armed state on; after
the last segment wait for touchdown and disarm. Every step also sends the reference
(POSITION_TARGET_LOCAL_NED, ATTITUDE_TARGET) and the adaptive estimate (NAMED_VALUE_FLOAT
``rho_hat``, ``q_norm``). State older than the telemetry timeout triggers the telemetry-loss
failsafe (:mod:`autopilot.flight.failsafe`) until fresh state returns.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from autopilot.control.laws import make_controller
from autopilot.control.model import ControlModel
from autopilot.flight.failsafe import FailsafeConfig, telemetry_loss_command
from autopilot.flight.step import FlightLog, control_step
from autopilot.frames import euler_rates_to_body_rates, euler_to_quaternion
from autopilot.link.endpoint import MavLink, mavlink
from autopilot.link.outputs import output_profile
from autopilot.link.state_input import StateAssembler
from autopilot.mission.schema import Mission
from autopilot.types import ActuatorCommand, ControlOutput, Reference, VehicleState
from autopilot.vehicle.actuators import normalize

M = mavlink
AUTOPILOT_COMPONENT = 191  # MAV_COMP_ID_ONBOARD_COMPUTER
PX4_OFFBOARD = 6  # PX4 main mode, HEARTBEAT.custom_mode bits 16-23
_CUT_CONTROLS = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
_SETPOINTS_BEFORE_OFFBOARD = 10  # states answered before asking for offboard (PX4 wants a stream)
_FORCE_DISARM = 21196  # COMPONENT_ARM_DISARM param2: disarm even in the air (PX4, ArduPilot)
_PHASE_TIMEOUT_S = 15.0  # s wall for setup, mode and arming to make progress


class FlightError(RuntimeError):
    """The flight could not start or was aborted (no link, arming refused, ...)."""


@dataclass(frozen=True)
class FlightConfig:
    """Link-level settings of a flight."""

    output: str = "actuator-target"  # output profile (autopilot.outputs.PROFILES)
    target_system: int = 1
    target_component: int = 1
    connect_timeout_s: float = 20.0  # s wall to wait for the flight controller
    command_retry_s: float = 0.5  # s wall between retries of an unacknowledged command
    command_retries: int = 6
    landed_speed_m_s: float = 0.15  # touchdown: |v| below this ...
    landed_height_m: float = 0.08  # ... within this of the start height ...
    landed_hold_s: float = 0.5  # ... for this long
    land_timeout_s: float = 15.0  # s after the last segment before a forced disarm
    link_lost_s: float = 5.0  # s wall with nothing from the FC in flight: abort (FC dead)
    failsafe: FailsafeConfig = field(default_factory=FailsafeConfig)






@dataclass
class FlightResult:
    """Outcome of one flight."""

    completed: bool
    reason: str
    log: FlightLog
    events: list[str]
    rejected: dict[str, int]
    failsafe_entries: int
    link_stats: dict[str, int]
    wall_time_s: float
    sim_time_s: float


class Flight:
    """One mission flown over one link.

    Parameters
    ----------
    link : MavLink
        Connected to the flight controller (our identity: system 1, component 191).
    mission : Mission
    config : FlightConfig
    progress : callable, optional
        ``progress(t, phase, pos_err, att_err_deg, rho_hat, realtime_factor)``, called a few
        times a second.
    """

    def __init__(self, link: MavLink, mission: Mission, config: FlightConfig | None = None,
                 progress: Callable[..., None] | None = None) -> None:
        self.link = link
        self.mission = mission
        self.config = config or FlightConfig()
        self.progress = progress
        self.model = ControlModel(mission.airframe)
        self.controller = make_controller(mission.controller, self.model)
        self.profile = output_profile(self.config.output, mission.airframe,
                                      self.config.target_system, self.config.target_component)
        self.assembler = StateAssembler(self.config.target_system, self.config.target_component)
        self.log = FlightLog()
        self.events: list[str] = []
        self.phase = "connect"
        self.armed = False
        self.offboard = False
        self._pending: dict[int, tuple[Any, float, int]] = {}  # command -> (msg, sent, tries)
        self._acked: dict[int, int] = {}  # command -> result
        self._answered = 0
        self._t_start: float | None = None  # sim time of mission t = 0
        self._landed_since: float | None = None
        self._forced_disarm = False
        self._last_state_wall = 0.0
        self._last_state: VehicleState | None = None
        self._failsafe_since: float | None = None
        self._failsafe_entries = 0
        self._next_heartbeat = 0.0  # s, simulation time
        self._next_hb_wall = 0.0  # s, time.monotonic()
        self._phase_since = time.monotonic()
        self._next_progress = 0.0
        self._wall0 = time.monotonic()
        self._sim_t = 0.0
        self._interval_us = int(round(1e6 / mission.controller.rate_hz))
        self._last_answer: Any = None  # the actuator message answering the last state
        self._last_resend = 0.0
        self.resends = 0

    # -- messages ------------------------------------------------------------------------

    def _event(self, text: str) -> None:
        self.events.append(f"t={self._sim_t:7.3f} {text}")

    def _command(self, command: int, *params: float) -> None:
        """Send a COMMAND_LONG; its ACK is awaited (and the command retried) by (id, param1)."""
        p = list(params) + [0.0] * (7 - len(params))
        msg = self.link.mav.command_long_encode(self.config.target_system,
                                                self.config.target_component, command, 0, *p)
        key = (command, p[0])
        self._pending[key] = (msg, time.monotonic(), 1)
        self._acked.pop(key, None)
        self.link.queue(msg)

    def _result(self, command: int, param1: float) -> int | None:
        """COMMAND_ACK result of the last such command, None while unanswered."""
        return self._acked.get((command, param1))

    def _waiting(self, command: int) -> bool:
        return any(k[0] == command for k in self._pending)

    def _on_ack(self, msg: Any) -> None:
        if msg.result == M.MAV_RESULT_IN_PROGRESS:
            return
        ours = (msg.target_system in (0, self.link.mav.srcSystem)
                and msg.target_component in (0, AUTOPILOT_COMPONENT))
        if not ours:
            return  # another component's command (a GCS through a router)
        for key in self._pending:  # ACKs come in order: the oldest such command
            if key[0] == msg.command:
                del self._pending[key]
                self._acked[key] = msg.result
                return

    def _retry_commands(self) -> None:
        now = time.monotonic()
        for key, (msg, sent, tries) in list(self._pending.items()):
            if now - sent < self.config.command_retry_s:
                continue
            if tries >= self.config.command_retries:
                raise FlightError(f"no COMMAND_ACK for command {key[0]} after {tries} tries")
            msg.confirmation = tries  # MAVLink: confirmation counts the retransmissions
            self._pending[key] = (msg, now, tries + 1)
            self.link.queue(msg)

    def _handle(self, msg: Any) -> VehicleState | None:
        mtype = msg.get_type()
        if mtype in ("ATTITUDE", "LOCAL_POSITION_NED"):
            repeats = self.assembler.repeats
            state = self.assembler.add(msg)
            if self.assembler.repeats != repeats:
                self._resend_answer()
            return state
        if msg.get_srcSystem() != self.config.target_system or \
                msg.get_srcComponent() != self.config.target_component:
            return None
        if mtype == "HEARTBEAT":
            self.armed = bool(msg.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
            self.offboard = bool(msg.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) and \
                ((msg.custom_mode >> 16) & 0xFF) == PX4_OFFBOARD
            if self.phase == "connect":
                self._enter("setup", "flight controller found")
        elif mtype == "COMMAND_ACK":
            self._on_ack(msg)
        elif mtype == "STATUSTEXT":
            self._event(f"FC: {msg.text}")
        return None

    def _heartbeat(self) -> None:
        """1 Hz HEARTBEAT: by simulation time while state flows (repeatable lockstep logs),
        by the wall clock before it does and while it is lost (the FC must see us alive)."""
        wall = time.monotonic()
        by_sim = self._last_state is not None and self._failsafe_since is None
        due = self._sim_t >= self._next_heartbeat if by_sim else wall >= self._next_hb_wall
        if due:
            self._next_heartbeat = self._sim_t + 1.0
            self._next_hb_wall = wall + 1.0
            self.link.queue(self.link.mav.heartbeat_encode(
                M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, 0,
                M.MAV_STATE_ACTIVE))

    # -- phases ----------------------------------------------------------------------------

    def _enter(self, phase: str, event: str | None = None) -> None:
        self.phase = phase
        self._phase_since = time.monotonic()
        if event:
            self._event(event)

    def _sequence(self, state: VehicleState) -> None:
        """Advance setup, mode, arming and landing by what the flight controller confirmed."""
        interval = M.MAV_CMD_SET_MESSAGE_INTERVAL
        mode, arm = M.MAV_CMD_DO_SET_MODE, M.MAV_CMD_COMPONENT_ARM_DISARM
        if self.phase == "setup":
            results = [self._result(interval, mid) for mid in (30.0, 32.0)]
            if not self._waiting(interval) and None in results:
                self._command(interval, 30, self._interval_us)
                self._command(interval, 32, self._interval_us)
            elif None not in results:
                if any(r != M.MAV_RESULT_ACCEPTED for r in results):
                    raise FlightError("flight controller refused the stream rate request")
                self._enter("offboard", f"streams at {self.mission.controller.rate_hz:g} Hz")
        elif self.phase == "offboard" and self._answered >= _SETPOINTS_BEFORE_OFFBOARD:
            result = self._result(mode, float(M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED))
            if not self.profile.uses_offboard_mode or self.offboard or \
                    result == M.MAV_RESULT_ACCEPTED:
                self._enter("arming", "offboard" if self.profile.uses_offboard_mode else
                            "RC passthrough: no mode change")
                self._command(arm, 1)
            elif result is not None:
                raise FlightError(f"offboard mode refused (result {result})")
            elif not self._waiting(mode):
                self._command(mode, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, PX4_OFFBOARD)
        elif self.phase == "arming":
            result = self._result(arm, 1.0)
            if result == M.MAV_RESULT_ACCEPTED:
                self.armed = True
                self._t_start = state.t
                self._enter("flying", "armed: mission starts")
            elif result is not None:
                raise FlightError(f"arming refused (result {result}); see the FC's STATUSTEXT")
        elif self.phase == "flying" and self.mission_time(state) > self.mission.duration:
            self._enter("landing")
        elif self.phase == "landing":
            self._check_landed(state)
        elif self.phase == "disarming":
            result = self._result(arm, 0.0)
            if result == M.MAV_RESULT_ACCEPTED:
                self._enter("done", "disarmed")
            elif result is not None and not self._waiting(arm):
                if self._forced_disarm:
                    raise FlightError(f"disarm refused even when forced (result {result})")
                self._forced_disarm = True
                self._event(f"disarm refused (result {result}): forcing")
                self._command(arm, 0, _FORCE_DISARM)

    def _check_landed(self, state: VehicleState) -> None:
        start_z = self.mission.initial.position[2]
        speed = math.sqrt(sum(v * v for v in state.velocity))
        near = abs(state.position[2] - start_z) < self.config.landed_height_m
        if near and speed < self.config.landed_speed_m_s:
            self._landed_since = self._landed_since if self._landed_since is not None \
                else state.t
        else:
            self._landed_since = None
        timed_out = self.mission_time(state) > self.mission.duration + self.config.land_timeout_s
        if (self._landed_since is not None and
                state.t - self._landed_since >= self.config.landed_hold_s) or timed_out:
            self._forced_disarm = timed_out
            self._enter("disarming", "touchdown: disarming" if not timed_out else
                        "no touchdown detected: forced disarm")
            self._command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, _FORCE_DISARM if timed_out else 0)

    def mission_time(self, state: VehicleState) -> float:
        """Mission time [s] of a state (0 at the first armed state)."""
        return 0.0 if self._t_start is None else state.t - self._t_start

    # -- control ---------------------------------------------------------------------------

    def _control(self, state: VehicleState) -> tuple[float, ...]:
        """One control step; returns the normalised controls to send."""
        if self.phase not in ("flying", "landing"):
            return _CUT_CONTROLS
        tm = self.mission_time(state)
        ref = self.mission.trajectory.update(tm)
        controls, out, valid = control_step(self.controller, self.mission.airframe, tm, state,
                                            ref, self.log)
        if not valid:
            self._event("controller produced an invalid command: level trim sent")
        self._publish_reference(state, ref, out)
        return controls

    def _publish_reference(self, state: VehicleState, ref: Reference, out: ControlOutput) -> None:
        mav, ms = self.link.mav, int(round(state.t * 1000))
        p, v, a = ref.position, ref.velocity, ref.acceleration
        mav_frame = M.MAV_FRAME_LOCAL_NED
        self.link.queue(mav.position_target_local_ned_encode(
            ms, mav_frame, 0, p[0], p[1], p[2], v[0], v[1], v[2], a[0], a[1], a[2],
            ref.attitude[2], ref.attitude_rate[2]))
        rates = euler_rates_to_body_rates(ref.attitude, ref.attitude_rate)
        thrust = (out.command.thrust[0] + out.command.thrust[1]) / (
            2.0 * self.mission.airframe.thrust.maximum)
        self.link.queue(mav.attitude_target_encode(
            ms, 0, euler_to_quaternion(*ref.attitude), rates[0], rates[1], rates[2], thrust))
        rho = max(out.rho_hat) if out.rho_hat else 0.0
        self.link.queue(mav.named_value_float_encode(ms, b"rho_hat", rho))
        self.link.queue(mav.named_value_float_encode(ms, b"q_norm", out.q_norm))

    def _send_controls(self, controls: tuple[float, ...], t: float) -> None:
        msg = self.profile.encode(self.link.mav, controls, int(round(t * 1e6)))
        self._last_answer = msg
        self.link.queue(msg)

    def _resend_answer(self) -> None:
        """The flight controller re-sent the state we answered: the answer was lost."""
        now = time.monotonic()
        if self._last_answer is not None and now - self._last_resend > 0.005:
            self._last_resend = now  # ATTITUDE and LOCAL_POSITION_NED both repeat: once
            self.resends += 1
            self.link.queue(self._last_answer)

    def _failsafe(self) -> None:
        """Telemetry lost: open-loop level trim with a slow thrust ramp-down."""
        now = time.monotonic()
        if self._failsafe_since is None:
            self._failsafe_since = now
            self._failsafe_entries += 1
            self._event("telemetry lost: level trim, thrust ramping down")
            self.link.queue(self.link.mav.statustext_encode(
                M.MAV_SEVERITY_CRITICAL, b"Companion: telemetry lost, failsafe"))
        cmd: ActuatorCommand = telemetry_loss_command(
            self.mission.airframe, now - self._failsafe_since, self.config.failsafe)
        self._send_controls(normalize(cmd, self.mission.airframe), self._sim_t)

    # -- main loop -------------------------------------------------------------------------

    def run(self) -> FlightResult:
        """Fly until disarmed after landing; raises FlightError when the flight cannot start."""
        period = 1.0 / self.mission.controller.rate_hz
        timeout = self.config.failsafe.telemetry_timeout_s
        deadline = time.monotonic() + self.config.connect_timeout_s
        next_failsafe_send = 0.0
        reason = "completed"
        try:
            while self.phase != "done":
                self._heartbeat()
                msgs = self.link.recv(timeout=period)
                now = time.monotonic()
                for msg in msgs:
                    state = self._handle(msg)
                    if state is not None:
                        self._on_state(state, now)
                flying = self.phase in ("flying", "landing")
                if self.phase == "connect" and now > deadline:
                    raise FlightError(f"no flight controller on {self.link.endpoint} within "
                                      f"{self.config.connect_timeout_s:g} s")
                if self.phase in ("setup", "offboard", "arming", "disarming") and \
                        now - self._phase_since > _PHASE_TIMEOUT_S:
                    raise FlightError(f"no progress in phase {self.phase!r} for "
                                      f"{_PHASE_TIMEOUT_S:g} s (is the state streaming?)")
                if flying and now - self._last_state_wall > timeout:
                    if now >= next_failsafe_send:
                        next_failsafe_send = now + period
                        self._failsafe()
                if flying and now - self.link.last_receive > self.config.link_lost_s:
                    reason = f"link lost: nothing from the FC for {self.config.link_lost_s:g} s"
                    self._event(reason + ", flight aborted")
                    break
                self._retry_commands()
                self.link.flush()
        except KeyboardInterrupt:
            reason = "interrupted"
        finally:
            self.link.flush()
        completed = reason == "completed"
        return FlightResult(completed, reason, self.log, self.events,
                            dict(self.assembler.rejected), self._failsafe_entries,
                            self.link.stats(), time.monotonic() - self._wall0, self._sim_t)

    def _on_state(self, state: VehicleState, now: float) -> None:
        self._sim_t = state.t  # events carry the time of the state that caused them
        if self._failsafe_since is not None:
            self._event("telemetry back: control resumed")
            self._failsafe_since = None
        self._last_state_wall = now
        self._last_state = state
        self._sequence(state)
        controls = self._control(state)
        self._send_controls(controls, state.t)
        self._answered += 1
        self.link.flush()
        self._report_progress(state, now)

    def _report_progress(self, state: VehicleState, now: float) -> None:
        if self.progress is None or now < self._next_progress:
            return
        self._next_progress = now + 0.2
        pos_err = att_err = rho = 0.0
        if self.log.t:
            e = self.log.error[-1]
            pos_err = math.sqrt(e[3] ** 2 + e[4] ** 2 + e[5] ** 2)
            att_err = math.degrees(math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2))
            rho = self.log.rho_hat[-1]
        wall = now - self._wall0
        self.progress(self.mission_time(state), self.phase, pos_err, att_err, rho,
                      state.t / wall if wall > 0 else 0.0)




