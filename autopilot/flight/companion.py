"""The companion's side of a flight without a link: the phase machine and the control step.

:class:`Companion` does what :class:`autopilot.flight.process.Flight` does with each new state,
minus the I/O: the phase machine (:mod:`autopilot.flight.phases`) takes the state, then the
state is answered with one set of normalised controls (zero thrust before take-off, the
mission's :func:`~autopilot.flight.step.control_step` while flying), logged in the same
:class:`~autopilot.flight.step.FlightLog`. The commands the phases send (stream rates, offboard,
arm, disarm) wait in :attr:`Companion.outbox` as pymavlink COMMAND_LONG messages; whoever plays
the flight controller answers them with :meth:`Companion.acknowledge` before the next state,
which is when a lockstep SITL's COMMAND_ACK arrives. An in-process simulation
(:mod:`sitl.inprocess`) drives it; the flight's timeline (the state mission time 0 falls on,
the touchdown, the log) is then the one of the MAVLink flight.
"""

from __future__ import annotations

from typing import Any

from autopilot.control.laws import make_controller
from autopilot.control.model import ControlModel
from autopilot.flight.config import FlightConfig
from autopilot.flight.phases import FlightPhases, Phase
from autopilot.flight.step import FlightLog, control_step
from autopilot.link.commands import CommandClient
from autopilot.link.endpoint import mavlink
from autopilot.link.outputs import output_profile
from autopilot.mission.schema import Mission
from autopilot.types import VehicleState

M = mavlink
CUT_CONTROLS = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # thrust cut, tilts centred (normalised)
_OWN_COMPONENT = M.MAV_COMP_ID_ONBOARD_COMPUTER


class Companion:
    """Answers states as the flight process does, with its commands in an outbox.

    Parameters
    ----------
    mission : Mission
        What to fly; the controller keeps the mission's (nominal) airframe model.
    config : FlightConfig, optional
        Output profile, touchdown detection and land timeout.
    """

    def __init__(self, mission: Mission, config: FlightConfig | None = None) -> None:
        self.mission = mission
        self.config = cfg = config or FlightConfig()
        self.controller = make_controller(mission.controller, ControlModel(mission.airframe))
        profile = output_profile(cfg.output, mission.airframe, cfg.target_system,
                                 cfg.target_component)
        self.outbox: list[Any] = []
        self.commands = CommandClient(
            self.outbox.append, target_system=cfg.target_system,
            target_component=cfg.target_component, system=1, component=_OWN_COMPONENT,
            retry_s=cfg.command_retry_s, tries=cfg.command_retries)
        self.events: list[str] = []
        self._t = 0.0
        self.phases = FlightPhases(mission, cfg, self.commands,
                                   offboard_mode=profile.uses_offboard_mode,
                                   note=lambda text: self.events.append(f"t={self._t:7.3f} {text}"))
        self.log = FlightLog()
        self.invalid_commands = 0  # controller outputs replaced by the level trim

    @property
    def phase(self) -> Phase:
        """Where the flight is."""
        return self.phases.phase

    def heartbeat(self, msg: Any) -> None:
        """The flight controller's HEARTBEAT (its mode; the first one ends CONNECT)."""
        self.phases.on_heartbeat(msg)

    def answer(self, state: VehicleState) -> tuple[float, ...]:
        """Take a new state and return the normalised controls that answer it."""
        self._t = state.t
        self.phases.on_state(state)
        if not self.phases.flying:
            return CUT_CONTROLS
        tm = self.phases.mission_time(state)
        ref = self.mission.trajectory.update(tm)
        controls, _, valid = control_step(self.controller, self.mission.airframe, tm, state,
                                          ref, self.log)
        if not valid:
            self.invalid_commands += 1
        return controls

    def acknowledge(self, msg: Any, result: int) -> None:
        """The flight controller's COMMAND_ACK (a MAV_RESULT) to ``msg`` from the outbox."""
        self.commands.on_ack(M.MAVLink_command_ack_message(
            msg.command, result, 0, 0, self.commands.own[0], self.commands.own[1]))
