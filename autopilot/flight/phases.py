"""The flight's phase machine: connect, set up, offboard, arm, fly, land, disarm.

:class:`FlightPhases` decides *what* to ask the flight controller and *when* to move on, from
what it confirmed: its HEARTBEAT, the answers to our commands (through a
:class:`~autopilot.link.commands.CommandClient`) and each new state. It does no I/O of its own
and reads the wall clock only for its watchdog, so it is driven and tested without sockets.

The sequence (README, "Real flight controllers")::

    CONNECT    -> SETUP      the flight controller's HEARTBEAT
    SETUP      -> OFFBOARD   ATTITUDE and LOCAL_POSITION_NED streams at the control rate
    OFFBOARD   -> ARMING     offboard mode confirmed, after 10 answered states (PX4 wants a
                             setpoint stream first); RC override profiles skip the mode change
    ARMING     -> FLYING     arming accepted: mission time 0 is this state
    FLYING     -> LANDING    the mission's last segment is over
    LANDING    -> DISARMING  touchdown held, or no touchdown within the land timeout (forced)
    DISARMING  -> DONE       disarm accepted (a refused disarm is forced once)

    FLYING or LANDING -> ABORTING    loss of control (:mod:`autopilot.flight.abort`), action
                                     hold-trim or land; action disarm goes to DISARMING, forced
    ABORTING   -> DISARMING  touchdown held, or none within the land timeout (forced)
    ABORTING   -> DONE       the flight controller disarmed itself (its AUTO.LAND)

A refusal raises :class:`~autopilot.link.commands.CommandError` with the result and the
firmware's own STATUSTEXT; a phase that makes no progress raises :class:`FlightError`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from enum import StrEnum
from typing import Any

from autopilot.flight.config import FlightConfig
from autopilot.link.commands import CommandClient
from autopilot.link.endpoint import mavlink
from autopilot.link.protocol import (
    FORCE_ARM_DISARM,
    PX4_AUTO_LAND,
    PX4_MAIN_AUTO,
    PX4_MAIN_OFFBOARD,
    px4_main_mode,
)
from autopilot.mission.schema import Mission
from autopilot.types import VehicleState

M = mavlink
PHASE_TIMEOUT_S = 15.0  # s wall for setup, mode, arming and disarming to make progress
SETPOINTS_BEFORE_OFFBOARD = 10  # states answered before asking for offboard (PX4 wants a stream)
_STREAMS = (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED)


class FlightError(RuntimeError):
    """The flight could not start or was aborted (no link, arming refused, ...)."""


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
        Touchdown detection and land timeout.
    commands : CommandClient
        Where commands go and their answers come from.
    offboard_mode : bool
        The output profile needs PX4's offboard mode (False: RC override, no mode change).
    note : callable
        ``note(text)`` records a flight event.
    clock : callable
        Wall clock [s] of the phase watchdog, :func:`time.monotonic` by default.
    """

    def __init__(self, mission: Mission, config: FlightConfig, commands: CommandClient, *,
                 offboard_mode: bool, note: Callable[[str], None],
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.mission = mission
        self.config = config
        self.commands = commands
        self.offboard_mode = offboard_mode
        self._note = note
        self._clock = clock
        self.phase = Phase.CONNECT
        self.offboard = False  # the FC's HEARTBEAT reports PX4 offboard mode
        self.armed = False  # the FC's HEARTBEAT reports armed
        self.abort_action: str | None = None  # set once a loss-of-control abort is declared
        self._abort_t: float | None = None  # s, state time of the abort
        self.answered = 0  # states answered so far
        self.t_start: float | None = None  # s, state time of mission time 0
        self._landed_since: float | None = None  # s, state time touchdown was first seen
        self._forced_disarm = False
        self._phase_since = clock()
        self._interval_us = int(round(1e6 / mission.controller.rate_hz))
        self._steps: dict[Phase, Callable[[VehicleState], None]] = {
            Phase.SETUP: self._setup, Phase.OFFBOARD: self._offboard,
            Phase.ARMING: self._arming, Phase.FLYING: self._flying,
            Phase.LANDING: self._landing, Phase.DISARMING: self._disarming,
            Phase.ABORTING: self._aborting}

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
        self.offboard = bool(msg.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED) and \
            px4_main_mode(msg.custom_mode) == PX4_MAIN_OFFBOARD
        was_armed, self.armed = self.armed, bool(msg.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED)
        if self.phase is Phase.ABORTING and was_armed and not self.armed:
            self._enter(Phase.DONE, "disarmed by the flight controller")
        if self.phase is Phase.CONNECT:
            self._enter(Phase.SETUP, "flight controller found")
            self._request_streams()  # ArduPilot streams nothing to a companion until asked

    def on_state(self, state: VehicleState) -> None:
        """Take a new state, which the caller answers with exactly one actuator command."""
        step = self._steps.get(self.phase)
        if step is not None:
            step(state)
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
        interval = M.MAV_CMD_SET_MESSAGE_INTERVAL
        if not self.commands.waiting(interval):
            for msg_id in _STREAMS:
                self.commands.send(interval, msg_id, self._interval_us)

    def _setup(self, state: VehicleState) -> None:
        interval = M.MAV_CMD_SET_MESSAGE_INTERVAL
        answers = [self.commands.answer(interval, msg_id) for msg_id in _STREAMS]
        if any(a is None for a in answers):
            self._request_streams()
            return
        for a in answers:
            if a is not None and not a.accepted:
                raise a.refusal("flight controller refused the stream rate request")
        self._enter(Phase.OFFBOARD, f"streams at {self.mission.controller.rate_hz:g} Hz")

    def _offboard(self, state: VehicleState) -> None:
        if self.answered < SETPOINTS_BEFORE_OFFBOARD:
            return
        mode, flag = M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        answer = self.commands.answer(mode, flag)
        if not self.offboard_mode or self.offboard or (answer is not None and answer.accepted):
            self._enter(Phase.ARMING, "offboard" if self.offboard_mode else
                        "RC passthrough: no mode change")
            self.commands.send(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        elif answer is not None:
            raise answer.refusal("offboard mode refused")
        elif not self.commands.waiting(mode):
            self.commands.send(mode, flag, PX4_MAIN_OFFBOARD)

    def _arming(self, state: VehicleState) -> None:
        answer = self.commands.answer(M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        if answer is None:
            return
        if not answer.accepted:
            raise answer.refusal("arming refused")
        self.t_start = state.t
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
        if action == "land":
            self.commands.send(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
                               PX4_MAIN_AUTO, PX4_AUTO_LAND)

    def _landing(self, state: VehicleState) -> None:
        self._end_on_touchdown(state, self.mission.duration)

    def _aborting(self, state: VehicleState) -> None:
        assert self._abort_t is not None
        self._end_on_touchdown(state, self._abort_t - (self.t_start or 0.0))

    def _end_on_touchdown(self, state: VehicleState, since: float) -> None:
        """Disarm after touchdown held, or forced ``land_timeout_s`` after mission time
        ``since``."""
        cfg = self.config
        speed = math.sqrt(sum(v * v for v in state.velocity))
        near = abs(state.position[2] - self.mission.initial.position[2]) < cfg.landed_height_m
        if near and speed < cfg.landed_speed_m_s:
            if self._landed_since is None:
                self._landed_since = state.t
        else:
            self._landed_since = None
        timed_out = self.mission_time(state) > since + cfg.land_timeout_s
        held = self._landed_since is not None and \
            state.t - self._landed_since >= cfg.landed_hold_s
        if held or timed_out:
            self._disarm(timed_out, "no touchdown detected: forced disarm" if timed_out
                         else "touchdown: disarming")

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
