"""The autopilot process: fly one mission over one MAVLink link.

:class:`Flight` is the loop that does the I/O. It heartbeats at 1 Hz as an onboard controller;
routes the flight controller's HEARTBEAT and AUTOPILOT_VERSION to the phase machine
(:mod:`autopilot.flight.phases`, which decides what to ask and when to move on) and its
COMMAND_ACK and STATUSTEXT to the command client (:mod:`autopilot.link.command_client`); answers
every new state with exactly one actuator command, the one its
:class:`~autopilot.flight.companion.Companion` decides (zero thrust before take-off, which
also feeds PX4's offboard setpoint requirement and the SITL's lockstep clock; the mission's
control step; the abort's hold-trim), and, while flying, publishes the reference
and the adaptive estimate (:mod:`autopilot.flight.publish`: every step in the tlog, at
``reference_wire_hz`` on the wire; after the command has left when the command is stamped, so
the flight controller's physics runs meanwhile). States come from the
:class:`~autopilot.link.state_input.StateAssembler`: one per new attitude stamp. It re-sends its
last answer when lockstep re-sends a state (an ATTITUDE with the stamp just answered: once per
re-send, whatever the position stream does), ends the flight when the flight controller
reboots (``time_boot_ms`` restarted), and watches three clocks: the connect timeout, the phase
watchdog and the link-lost abort. State older than the telemetry timeout (by the simulator's
clock against a lockstep SITL) triggers the telemetry-loss failsafe
(:mod:`autopilot.flight.telemetry_loss`) until fresh state returns. Each state carries its age
(``VehicleState.age_s``: the FC's clock at reception less the sample stamp,
:mod:`autopilot.link.timesync`), and against a real-time FC it sends TIMESYNC requests at
:data:`~autopilot.link.timesync.REQUEST_RATE_HZ` to sync its clock. The companion runs each control
step through the loss-of-control watch (:mod:`autopilot.flight.abort`); an abort is an event,
a STATUSTEXT to the flight controller and :attr:`FlightResult.abort`. Every STATUSTEXT of the
flight controller is kept (:attr:`FlightResult.statustext`).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from autopilot.flight.companion import Companion
from autopilot.flight.errors import FlightError
from autopilot.flight.flight_config import FlightConfig
from autopilot.flight.phases import Phase
from autopilot.flight.publish import on_the_wire, reference_messages
from autopilot.flight.step import FlightLog
from autopilot.flight.telemetry_loss import TelemetryWatchdog, trim_controls
from autopilot.link.command_client import CommandError
from autopilot.link.state_input import StateAssembler
from autopilot.link.timesync import FcClock
from autopilot.mission.schema import Mission
from autopilot.types import ControlOutput, Reference, VehicleState
from autopilot.wire.endpoint import MavLink, mavlink

M = mavlink


@dataclass
class FlightResult:
    """Outcome of one flight."""

    completed: bool
    reason: str  # "completed", "interrupted" or why the flight was aborted
    log: FlightLog
    events: list[str]  # "t=  1.234 text", t the state time of the event
    rejected: dict[str, int]  # state messages rejected, by reason
    failsafe_entries: int  # times the telemetry-loss failsafe started
    link_stats: dict[str, int]  # MavLink.stats()
    wall_time_s: float  # s
    sim_time_s: float  # s, time of the last state
    abort: dict[str, Any] | None = None  # the loss-of-control abort: t_s, reason, action
    statustext: list[str] | None = None  # every STATUSTEXT of the FC, "t=... [severity] text"
    timesync: dict[str, Any] | None = None  # FcClock.stats(): the FC's clock and the ages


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
    peer_gone : callable, optional
        ``peer_gone()`` returns why the flight controller cannot come (a SITL child that
        exited), or None; asked while connecting, so the flight fails at once, not after the
        connect timeout.
    """

    def __init__(self, link: MavLink, mission: Mission, config: FlightConfig | None = None,
                 progress: Callable[..., None] | None = None,
                 peer_gone: Callable[[], str | None] | None = None) -> None:
        self.link = link
        self.mission = mission
        self.config = cfg = config or FlightConfig()
        self.progress = progress
        self.peer_gone = peer_gone
        self.assembler = StateAssembler(cfg.target_system, cfg.target_component,
                                        cfg.max_position_age_s)
        self.events: list[str] = []
        self.statustext: list[str] = []  # every STATUSTEXT of the flight controller
        # what to do with each state: the same decisions as an in-process flight
        self.companion = Companion(mission, cfg, send=link.queue, system=link.mav.srcSystem,
                                   note=self._event)
        self.phases = self.companion.phases
        self.commands = self.companion.commands
        self.profile = self.companion.profile
        self.log = self.companion.log
        self.watchdog = TelemetryWatchdog(cfg.failsafe, cfg.lockstep_timeout_s)
        self.fc_clock = FcClock(cfg.lockstep_timeout_s is not None, self.commands.target)
        self._last_state: VehicleState | None = None
        self._failsafe_since: float | None = None  # s wall
        self._failsafe_entries = 0
        self._next_heartbeat = 0.0  # s, simulation time
        self._next_hb_wall = 0.0  # s, time.monotonic()
        self._next_progress = 0.0
        self._wall0 = time.monotonic()
        self._sim_t = 0.0  # s, time of the last state
        self._last_answer: Any = None  # the actuator message answering the last state
        self._repeat_seen = False  # the read being handled re-sent the last state
        self._reference_sent_t: float | None = None  # s, state time of the last sent reference
        self.resends = 0

    @property
    def phase(self) -> Phase:
        """Where the flight is."""
        return self.phases.phase

    def run(self) -> FlightResult:
        """Fly until disarmed after landing.

        Raises
        ------
        FlightError
            The flight cannot start or go on (no flight controller, a command refused or
            never answered, a phase that hangs).
        """
        try:
            return self._run()
        except CommandError as exc:
            raise FlightError(str(exc)) from exc

    def _run(self) -> FlightResult:
        period = 1.0 / self.mission.controller.rate_hz
        deadline = time.monotonic() + self.config.connect_timeout_s
        next_failsafe_send = 0.0
        reason = "completed"
        try:
            while self.phase is not Phase.DONE:
                self._heartbeat()
                msgs = self.link.recv(timeout=period)
                now = time.monotonic()
                self._handle_batch(msgs, now)
                flying = self.phases.flying
                if self.phase is Phase.CONNECT and self.peer_gone is not None and \
                        (gone := self.peer_gone()) is not None:
                    raise FlightError(gone)
                if self.phase is Phase.CONNECT and now > deadline:
                    raise FlightError(f"no flight controller on {self.link.endpoint} within "
                                      f"{self.config.connect_timeout_s:g} s")
                self.phases.check_progress(now)
                if flying and self.watchdog.blind(now):
                    if now >= next_failsafe_send:
                        next_failsafe_send = now + period
                        self._failsafe()
                airborne = flying or self.phase is Phase.ABORTING
                if airborne and now - self.link.last_receive > self.config.link_lost_s:
                    reason = f"link lost: nothing from the FC for {self.config.link_lost_s:g} s"
                    self._event(reason + ", flight aborted")
                    break
                self.commands.retry()
                self.link.flush()
        except KeyboardInterrupt:
            reason = "interrupted"
        finally:
            self.link.flush()
        abort = self.companion.abort
        if abort is not None and reason == "completed":
            reason = f"aborted: {abort['reason']}"
        return FlightResult(reason == "completed", reason, self.log, self.events,
                            dict(self.assembler.rejected), self._failsafe_entries,
                            self.link.stats(), time.monotonic() - self._wall0, self._sim_t,
                            abort, self.statustext, self.fc_clock.stats())

    # -- messages --------------------------------------------------------------------------

    def _event(self, text: str) -> None:
        self.events.append(f"t={self._sim_t:7.3f} {text}")

    def _handle_batch(self, msgs: list[Any], now: float) -> None:
        """Answer each new state of one read (by wall time ``now`` [s]), and a re-sent one once
        unless the read brought a new state: that re-send was here before the answer left, so
        a second answer is a duplicate (unstamped, the FC takes it for the next state's)."""
        self._repeat_seen = answered = False
        self.fc_clock.read(msgs, now, self.link.send)  # its stamps may follow the state
        for msg in msgs:
            state = self._handle(msg)
            if state is not None:
                self._on_state(state, now)
                answered = True
        if self._repeat_seen and not answered:
            self._resend_answer()

    def _handle(self, msg: Any) -> VehicleState | None:
        """Route one message; returns a new complete state, or None."""
        mtype = msg.get_type()
        from_fc = (msg.get_srcSystem(), msg.get_srcComponent()) == self.commands.target
        if from_fc:
            self.watchdog.heard(msg)
        if mtype in ("ATTITUDE", "LOCAL_POSITION_NED"):
            repeats, reboots = self.assembler.repeats, self.assembler.reboots
            state = self.fc_clock.aged(self.assembler.add(msg), self.assembler.position_age_s)
            if self.assembler.repeats != repeats:
                self._repeat_seen = True  # answered again after the read, if still due
            if self.assembler.reboots != reboots:
                if self.phase is not Phase.CONNECT:
                    raise FlightError(f"the flight controller rebooted in phase "
                                      f"{self.phase.value!r} (time_boot_ms restarted at "
                                      f"{msg.time_boot_ms} ms)")
                self.watchdog.rebooted(msg.time_boot_ms)
            return state
        if not from_fc:
            return None
        if mtype == "HEARTBEAT":
            self.phases.on_heartbeat(msg)
        elif mtype == "EXTENDED_SYS_STATE":
            self.phases.on_extended_sys_state(msg)
        elif mtype in ("AUTOPILOT_VERSION", "PARAM_VALUE"):  # its release and setup
            self.phases.firmware.take(msg)
        elif mtype == "COMMAND_ACK":
            self.commands.on_ack(msg)
        elif mtype == "STATUSTEXT":
            self._event(f"FC: {msg.text}")
            self.statustext.append(f"t={self._sim_t:7.3f} [{msg.severity}] {msg.text}")
            self.commands.on_text(msg.text, getattr(msg, "id", 0), getattr(msg, "chunk_seq", 0))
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

    # -- answering a state -----------------------------------------------------------------

    def _on_state(self, state: VehicleState, now: float) -> None:
        self._sim_t = state.t  # events carry the time of the state that caused them
        if self._failsafe_since is not None:
            self._event("telemetry back: control resumed")
            self._failsafe_since = None
        self.watchdog.fresh_state(now, self.assembler.last_time_ms + round(state.age_s * 1e3))
        self._last_state = state
        controls, step = self._control(state)
        if step is not None and not self.profile.stamped:
            # an unstamped command is matched to its step by the q_norm logged before it
            self._publish(*step)
            step = None
        self._send_controls(controls, state.t)
        self.link.flush()
        if step is not None:  # after the answer left: off the lockstep path
            self._publish(*step)
        self._report_progress(state, now)

    def _control(self, state: VehicleState) -> tuple[
            tuple[float, ...], tuple[VehicleState, Reference, ControlOutput] | None]:
        """The companion's answer to a new state and, while flying, what the step publishes
        (:meth:`_publish` arguments)."""
        controls = self.companion.answer(state)
        ref, out = self.companion.reference, self.companion.output
        return controls, (state, ref, out) if ref is not None and out is not None else None

    def _publish(self, state: VehicleState, ref: Reference, out: ControlOutput) -> None:
        """The step's reference, estimate, position and state age: logged every step, on the
        wire at ``reference_wire_hz``."""
        t = state.t
        if wire := on_the_wire(t, self._reference_sent_t, self.config.reference_wire_hz):
            self._reference_sent_t = t
        for msg in reference_messages(t, ref, out, self.mission.airframe,
                                      self.assembler.position_age_s, state.age_s):
            (self.link.queue if wire else self.link.record)(msg)

    def _send_controls(self, controls: tuple[float, ...], t: float) -> None:
        time_usec = int(round(t * 1e6))
        for extra in self.profile.keepalive(self.link.mav, time_usec):  # before the answer
            self.link.queue(extra)
        msg = self.profile.encode(self.link.mav, controls, time_usec)
        self._last_answer = msg
        self.link.queue(msg)

    def _resend_answer(self) -> None:
        """The flight controller re-sent the state we answered: the answer was lost."""
        if self._last_answer is not None:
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
        self._send_controls(trim_controls(self.mission.airframe, now - self._failsafe_since,
                                          self.config.failsafe), self._sim_t)

    def _report_progress(self, state: VehicleState, now: float) -> None:
        if self.progress is None or now < self._next_progress:
            return
        self._next_progress = now + 0.2
        wall = now - self._wall0
        self.progress(self.phases.mission_time(state), self.phase.value, *_last_errors(self.log),
                      state.t / wall if wall > 0 else 0.0)


def _last_errors(log: FlightLog) -> tuple[float, float, float]:
    """The newest step's position error [m], attitude error [deg] and rho_hat (0 before any)."""
    if not log.t:
        return 0.0, 0.0, 0.0
    e = log.error[-1]
    return (math.sqrt(e[3] ** 2 + e[4] ** 2 + e[5] ** 2),
            math.degrees(math.sqrt(e[0] ** 2 + e[1] ** 2 + e[2] ** 2)), log.rho_hat[-1])
