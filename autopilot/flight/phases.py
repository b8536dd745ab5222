"""The flight's phase machine: connect, set up, offboard, arm, fly, land, disarm.

:class:`FlightPhases` decides *what* to ask the flight controller and *when* to move on, from
what it confirmed: its HEARTBEAT, the answers to our commands (through a
:class:`~autopilot.link.command_client.CommandClient`) and each new state. It does no I/O of its own
and reads the wall clock only for its watchdog, so it is driven and tested without sockets.

The sequence (README, "Real flight controllers")::

    CONNECT    -> SETUP      the flight controller's HEARTBEAT: the ATTITUDE and
                             LOCAL_POSITION_NED streams are asked for at once (a real FC may
                             send no position until asked), at the control rate (position at
                             ``position_rate_hz`` when set), and ACTUATOR_OUTPUT_STATUS at
                             ``servo_feedback_hz`` when set (the SITL's servo feedback),
                             and AUTOPILOT_VERSION (:class:`FirmwareQuery`)
    SETUP      -> OFFBOARD   both stream requests accepted, the firmware version settled and a
                             first state (a refused servo feedback is an event, not a failure);
                             a firmware the output profile cannot fly is refused
                             (:class:`FirmwareRefused`); one that does not say is flown. A
                             PX4 whose COM_RCL_EXCEPT / COM_RC_IN_MODE would turn OFFBOARD into
                             the RC-loss failsafe is refused (:class:`~autopilot.flight.
                             fc_setup.SetupParams`, :class:`SetupRefused`)
    OFFBOARD   -> ARMING     offboard mode confirmed, after 10 answered states (PX4 wants a
                             setpoint stream first); RC override profiles skip the mode change.
                             A mission pinned to absolute coordinates is refused
                             (:class:`StartRefused`) when the vehicle stands too far from its
                             ``initial``: before the mode change, and again before arming
    ARMING     -> FLYING     arming accepted: mission time 0 is this state, and its pose is the
                             start the mission is flown from (:mod:`autopilot.mission.start`)
    FLYING     -> LANDING    the mission's last segment is over
    LANDING    -> DISARMING  touchdown held (below)
    DISARMING  -> DONE       disarm accepted (a refused disarm, after touchdown, is forced once)

    FLYING or LANDING -> ABORTING    loss of control (:mod:`autopilot.flight.abort`), action
                                     hold-trim or land; action disarm goes to DISARMING, forced
    ABORTING   -> DISARMING  touchdown held
    ABORTING   -> DONE       the flight controller disarmed itself (its AUTO.LAND)

Touchdown: the flight controller's EXTENDED_SYS_STATE ``landed_state`` ON_GROUND when it
reports one (its land detector; reported since arming and within :data:`FC_LANDED_FRESH_S`),
else the measured state: within ``landed_height_m`` of the
start height, slower than ``landed_speed_m_s``, and commanding less thrust than the weight
(a vehicle in the air doing that would be sinking), all held for ``landed_hold_s``. Nothing
disarms on a timer: no touchdown ``land_timeout_s`` after the landing began is reported once
(an event and a STATUSTEXT) while the landing or hold-trim goes on, for the pilot to take over.

A refusal raises :class:`~autopilot.link.command_client.CommandError` with the result and the
firmware's own STATUSTEXT; a phase that makes no progress raises :class:`FlightError`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from enum import StrEnum
from typing import Any

from autopilot.flight.errors import FlightError, StartRefused
from autopilot.flight.fc_release import FirmwareQuery, FirmwareRefusal
from autopilot.flight.flight_config import FlightConfig
from autopilot.link.command_client import CommandAnswer, CommandClient
from autopilot.mission.references import Pose
from autopilot.mission.schema import Mission
from autopilot.types import VehicleState
from autopilot.wire.endpoint import mavlink
from autopilot.wire.protocol import (
    COPTER_LAND,
    FORCE_ARM_DISARM,
    PX4_AUTO_LAND,
    PX4_MAIN_AUTO,
    PX4_MAIN_OFFBOARD,
    px4_main_mode,
)

M = mavlink
PHASE_TIMEOUT_S = 15.0  # s wall for setup, mode, arming and disarming to make progress
SETPOINTS_BEFORE_OFFBOARD = 10  # states answered before asking for offboard (PX4 wants a stream)
FC_LANDED_FRESH_S = 3.0  # s wall: an EXTENDED_SYS_STATE older than this says nothing
_STREAMS = (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
_FEEDBACK = M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS  # optional: the SITL's servo feedback
_FC_LANDED = {M.MAV_LANDED_STATE_ON_GROUND: True, M.MAV_LANDED_STATE_IN_AIR: False,
              M.MAV_LANDED_STATE_TAKEOFF: False, M.MAV_LANDED_STATE_LANDING: False}


def stream_intervals_us(rate_hz: float, config: FlightConfig) -> dict[int, int]:
    """{message id: interval [us]} the flight asks for, the state streams first: ATTITUDE at
    the control rate ``rate_hz``, LOCAL_POSITION_NED at ``config.position_rate_hz`` (default
    the control rate), ACTUATOR_OUTPUT_STATUS at ``config.servo_feedback_hz`` when set."""
    intervals = {M.MAVLINK_MSG_ID_ATTITUDE: int(round(1e6 / rate_hz)),
                 M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
                     int(round(1e6 / (config.position_rate_hz or rate_hz)))}
    if config.servo_feedback_hz:
        intervals[_FEEDBACK] = int(round(1e6 / config.servo_feedback_hz))
    return intervals


def _feedback_event(answer: CommandAnswer, rate_hz: float | None) -> str:
    """The flight event of the answer to the servo feedback request."""
    return "servo feedback (ACTUATOR_OUTPUT_STATUS) " + (
        f"at {rate_hz:g} Hz" if answer.accepted else f"refused: {answer.result.name}")


class Phase(StrEnum):
    """Where a flight is; the value is what the progress line shows."""

    CONNECT = "connect"  # waiting for the flight controller's HEARTBEAT
    SETUP = "setup"  # asking for the state streams at the control rate
    OFFBOARD = "offboard"  # streaming zero-thrust setpoints, then asking for offboard mode
    ARMING = "arming"
    FLYING = "flying"  # the mission's trajectory
    LANDING = "landing"  # after the last segment, until touchdown
    DISARMING = "disarming"
    ABORTING = "aborting"  # loss of control: hold-trim descent or the FC's own landing
    DONE = "done"


_WATCHED = frozenset({Phase.SETUP, Phase.OFFBOARD, Phase.ARMING, Phase.DISARMING})


class FlightPhases:
    """The phase machine of one flight.

    Parameters
    ----------
    mission : Mission
        Its control rate, duration and start height.
    config : FlightConfig
        Stream rates, touchdown detection and when to report no touchdown.
    commands : CommandClient
        Where commands go and their answers come from.
    offboard_mode : bool
        The output profile needs PX4's offboard mode (False: RC override, no mode change).
    note : callable
        ``note(text)`` records a flight event.
    clock : callable
        Wall clock [s] of the phase watchdog, :func:`time.monotonic` by default.
    say : callable, optional
        ``say(msg)`` sends a STATUSTEXT to the flight controller (no touchdown in time).
    firmware : callable, optional
        Why the output profile cannot fly a release (:class:`FirmwareQuery`); default: none.
    """

    def __init__(self, mission: Mission, config: FlightConfig, commands: CommandClient, *,
                 offboard_mode: bool, note: Callable[[str], None],
                 clock: Callable[[], float] = time.monotonic,
                 say: Callable[[Any], None] | None = None,
                 firmware: FirmwareRefusal | None = None) -> None:
        self.mission = mission
        self.config = config
        self.commands = commands
        self.offboard_mode = offboard_mode
        self._note = note
        self._clock = clock
        self._say = say
        self.phase = Phase.CONNECT
        self.offboard = False  # the FC's HEARTBEAT reports PX4 offboard mode
        self.fc_autopilot = M.MAV_AUTOPILOT_GENERIC  # its HEARTBEAT.autopilot, once seen
        self.armed = False  # the FC's HEARTBEAT reports armed
        self.abort_action: str | None = None  # set once a loss-of-control abort is declared
        self._abort_t: float | None = None  # s, state time of the abort
        self.answered = 0  # states answered so far
        self.t_start: float | None = None  # s, state time of mission time 0
        self.start: Pose | None = None  # the pose at mission time 0 (local NED)
        self.thrust_share = 1.0  # commanded thrust / weight of the last answer
        self._fc_landed: bool | None = None  # EXTENDED_SYS_STATE on the ground (None: unknown)
        self._fc_landed_at = 0.0  # s wall of the last EXTENDED_SYS_STATE
        self._landed_since: float | None = None  # s, state time touchdown was first seen
        self._no_touchdown_reported = False
        self._forced_disarm = False
        self._phase_since = clock()
        self._intervals_us = stream_intervals_us(mission.controller.rate_hz, config)
        self.firmware = FirmwareQuery(commands, note, firmware, clock, check_setup=offboard_mode)

    @property
    def flying(self) -> bool:
        """True while the mission's controller flies (FLYING and LANDING)."""
        return self.phase in (Phase.FLYING, Phase.LANDING)

    def mission_time(self, state: VehicleState) -> float:
        """Mission time [s] of a state (0 at the first armed state)."""
        return 0.0 if self.t_start is None else state.t - self.t_start

    # -- events ----------------------------------------------------------------------------

    def on_heartbeat(self, msg: Any) -> None:
        """Take the flight controller's HEARTBEAT: its mode, and that it is there."""
        self.fc_autopilot = msg.autopilot  # MAV_AUTOPILOT: whose mode numbers it speaks
        self.offboard = bool(msg.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) and \
            px4_main_mode(msg.custom_mode) == PX4_MAIN_OFFBOARD
        was_armed, self.armed = self.armed, bool(msg.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        if self.phase is Phase.ABORTING and was_armed and not self.armed:
            self._enter(Phase.DONE, "disarmed by the flight controller")
        if self.phase is Phase.CONNECT:
            self._enter(Phase.SETUP, "flight controller found")
            self._request_streams()
            self.firmware.ask()

    def on_extended_sys_state(self, msg: Any) -> None:
        """Take the flight controller's EXTENDED_SYS_STATE: its land detector's verdict."""
        self._fc_landed = _FC_LANDED.get(msg.landed_state)
        self._fc_landed_at = self._clock()

    @property
    def fc_landed(self) -> bool | None:
        """The flight controller's land detector since take-off: on the ground, in the air, or
        None (never reported since arming, UNDEFINED, or not for :data:`FC_LANDED_FRESH_S`)."""
        if self._clock() - self._fc_landed_at > FC_LANDED_FRESH_S:
            return None
        return self._fc_landed

    def on_state(self, state: VehicleState) -> None:
        """Take a new state, which the caller answers with exactly one actuator command."""
        step = _STEPS.get(self.phase)  # none in CONNECT and DONE
        if step is not None:
            step(self, state)
        self.answered += 1

    def check_progress(self, now: float) -> None:
        """The watchdog: raise when setup, mode, arming or disarming hangs.

        Parameters
        ----------
        now : float
            The wall clock [s], as ``clock`` reads it.

        Raises
        ------
        FlightError
            The phase made no progress for :data:`PHASE_TIMEOUT_S`.
        """
        if self.phase in _WATCHED and now - self._phase_since > PHASE_TIMEOUT_S:
            raise FlightError(f"no progress in phase {self.phase.value!r} for "
                              f"{PHASE_TIMEOUT_S:g} s (is the state streaming?)")

    # -- phases ----------------------------------------------------------------------------

    def _enter(self, phase: Phase, event: str | None = None) -> None:
        self.phase = phase
        self._phase_since = self._clock()
        if event:
            self._note(event)

    def _request_streams(self) -> None:
        for msg_id, interval_us in self._intervals_us.items():
            self.commands.send(M.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, interval_us)

    def _setup(self, state: VehicleState) -> None:
        interval = M.MAV_CMD_SET_MESSAGE_INTERVAL
        answers = {msg_id: self.commands.answer(interval, msg_id) for msg_id in self._intervals_us}
        if any(a is None for a in answers.values()):
            if not self.commands.waiting(interval):  # every retry unanswered: ask again
                self._request_streams()
            return
        for a in (answers[msg_id] for msg_id in _STREAMS):
            if a is not None and not a.accepted:
                raise a.refusal("flight controller refused the stream rate request")
        if not self.firmware.settled(self.fc_autopilot):  # Firmware/SetupRefused: not flown
            return
        if (feedback := answers.get(_FEEDBACK)) is not None:  # optional: noted, never fatal
            self._note(_feedback_event(feedback, self.config.servo_feedback_hz))
        self._check_start(state)  # before the flight controller's mode is touched
        self._enter(Phase.OFFBOARD, f"streams at {self.mission.controller.rate_hz:g} Hz")

    def _offboard(self, state: VehicleState) -> None:
        if self.answered < SETPOINTS_BEFORE_OFFBOARD:
            return
        mode, flag = M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        answer = self.commands.answer(mode, flag)
        if not self.offboard_mode or self.offboard or (answer is not None and answer.accepted):
            self._check_start(state)  # and where it stands now, just before arming
            self._enter(Phase.ARMING, "offboard" if self.offboard_mode else
                        "RC passthrough: no mode change")
            self.commands.send(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        elif answer is not None:
            raise answer.refusal("offboard mode refused")
        elif not self.commands.waiting(mode):
            self.commands.send(mode, flag, PX4_MAIN_OFFBOARD)

    def _check_start(self, state: VehicleState) -> None:
        """Raise :class:`StartRefused` where a pinned mission may not start."""
        refusal = self.mission.start_refusal(Pose(state.position, state.attitude))
        if refusal is not None:
            raise StartRefused(refusal)

    def _arming(self, state: VehicleState) -> None:
        answer = self.commands.answer(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if answer is None:
            return
        if not answer.accepted:
            raise answer.refusal("arming refused")
        self.t_start = state.t
        self.start = Pose(state.position, state.attitude)
        self._fc_landed = None  # an ON_GROUND from before take-off says nothing of a landing
        self._enter(Phase.FLYING, "armed: mission starts")

    def _flying(self, state: VehicleState) -> None:
        if self.mission_time(state) > self.mission.duration:
            self._enter(Phase.LANDING)

    def abort(self, state: VehicleState, action: str) -> None:
        """Declare a loss-of-control abort at ``state`` with an action of
        :data:`autopilot.flight.abort.ABORT_ACTIONS`."""
        self.abort_action = action
        self._abort_t = state.t
        self._landed_since = None
        if action == "disarm":
            self._disarm(forced=True, event="abort: forced disarm")
            return
        self._enter(Phase.ABORTING, f"abort: {action}")
        if action == "land":  # the FC's own land mode, in its own numbers
            mode = ((COPTER_LAND,) if self.fc_autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA
                    else (PX4_MAIN_AUTO, PX4_AUTO_LAND))
            self.commands.send(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, *mode)

    def _landing(self, state: VehicleState) -> None:
        self._end_on_touchdown(state, self.mission.duration)

    def _aborting(self, state: VehicleState) -> None:
        assert self._abort_t is not None
        self._end_on_touchdown(state, self._abort_t - (self.t_start or 0.0))

    def landed(self, state: VehicleState) -> bool:
        """Touchdown at this state, before the hold (module docstring)."""
        if self.fc_landed is not None:
            return self.fc_landed
        cfg = self.config
        ground = (self.start or self.mission.initial).position[2]
        speed = math.sqrt(sum(v * v for v in state.velocity))
        return abs(state.position[2] - ground) < cfg.landed_height_m and \
            speed < cfg.landed_speed_m_s and self.thrust_share < 1.0

    def _end_on_touchdown(self, state: VehicleState, since: float) -> None:
        """Disarm after touchdown held; report once when none came ``land_timeout_s`` after
        mission time ``since`` (and go on landing: never disarm what may be in the air)."""
        cfg = self.config
        if self.landed(state):
            if self._landed_since is None:
                self._landed_since = state.t
        else:
            self._landed_since = None
        if self._landed_since is not None and state.t - self._landed_since >= cfg.landed_hold_s:
            self._disarm(False, "touchdown: disarming")
        elif self.mission_time(state) > since + cfg.land_timeout_s and \
                not self._no_touchdown_reported:
            self._no_touchdown_reported = True
            text = f"no touchdown {cfg.land_timeout_s:g} s after landing began: still landing"
            self._note(f"{text}; not disarming in the air (take over, or disarm when down)")
            if self._say is not None:
                self._say(M.MAVLink_statustext_message(
                    M.MAV_SEVERITY_WARNING, b"Companion: no touchdown, still landing", 0, 0))

    def _disarm(self, forced: bool, event: str) -> None:
        self._forced_disarm = forced
        self._enter(Phase.DISARMING, event)
        self.commands.send(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, FORCE_ARM_DISARM if forced else 0)

    def _disarming(self, state: VehicleState) -> None:
        arm = M.MAV_CMD_COMPONENT_ARM_DISARM
        answer = self.commands.answer(arm, 0)
        if answer is None:
            return
        if answer.accepted:
            self._enter(Phase.DONE, "disarmed")
        elif not self.commands.waiting(arm):
            if self._forced_disarm:
                raise answer.refusal("disarm refused even when forced")
            self._forced_disarm = True
            self._note(f"disarm refused ({answer.result.name}): forcing")
            self.commands.send(arm, 0, FORCE_ARM_DISARM)


# each phase's step, taken by FlightPhases.on_state
_STEPS: dict[Phase, Callable[[FlightPhases, VehicleState], None]] = {
    Phase.SETUP: FlightPhases._setup, Phase.OFFBOARD: FlightPhases._offboard,
    Phase.ARMING: FlightPhases._arming, Phase.FLYING: FlightPhases._flying,
    Phase.LANDING: FlightPhases._landing, Phase.ABORTING: FlightPhases._aborting,
    Phase.DISARMING: FlightPhases._disarming}
