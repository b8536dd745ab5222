"""The companion's decisions without a link: the phase machine, the control step, the abort.

:class:`Companion` decides what the autopilot does with each new state, minus the I/O:
:class:`autopilot.flight.process.Flight` holds one and carries its messages, and an
in-process simulation (:mod:`harness.inprocess`) drives one directly. The phase machine
(:mod:`autopilot.flight.phases`) takes the state, then the state is answered with one set of
normalised controls: zero thrust before take-off, the mission's
:func:`~autopilot.flight.step.control_step` while flying (logged in a
:class:`~autopilot.flight.step.FlightLog`), the hold-trim descent after a loss-of-control
abort (:mod:`autopilot.flight.abort`). What it has for the flight controller (stream rates,
offboard, arm, disarm, the abort's STATUSTEXT) goes to ``send``, by default
:attr:`Companion.outbox`; whoever plays the flight controller answers the commands with
:meth:`Companion.acknowledge` before the next state, which is when a lockstep SITL's
COMMAND_ACK arrives, so the flight's timeline (the state mission time 0 falls on, the
touchdown, the log) is the one of the MAVLink flight.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from autopilot.control.laws import Controller, make_controller
from autopilot.control.model import ControlModel
from autopilot.flight.abort import LossOfControl
from autopilot.flight.flight_config import FlightConfig
from autopilot.flight.phases import FlightPhases, Phase
from autopilot.flight.step import FlightLog, control_step
from autopilot.flight.telemetry_loss import trim_controls
from autopilot.link.command_client import CommandClient
from autopilot.mission.schema import Mission
from autopilot.mission.start import StartedTrajectory
from autopilot.types import ControlOutput, Reference, VehicleState
from autopilot.vehicle.actuators import denormalize
from autopilot.wire.endpoint import mavlink
from autopilot.wire.output_profiles import output_profile

M = mavlink
CUT_CONTROLS = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # thrust cut, tilts centred (normalised)
AUTOPILOT_COMPONENT = M.MAV_COMP_ID_ONBOARD_COMPUTER  # our MAVLink component id


class Companion:
    """Answers states as the flight process does, with its commands in an outbox.

    Parameters
    ----------
    mission : Mission
        What to fly; the controller keeps the mission's (nominal) airframe model.
    config : FlightConfig, optional
        Output profile, state pairing, touchdown detection.
    send : callable, optional
        ``send(msg)`` for the messages it has for the flight controller (commands, the abort's
        STATUSTEXT); default: :attr:`outbox`.
    system : int
        Our MAVLink system id.
    note : callable, optional
        ``note(text)`` for events; default: :attr:`events`, stamped with the state's time.
    controller : Controller, optional
        The law to fly (any :class:`~autopilot.control.base.Controller`, e.g. one of the
        user's, :mod:`autopilot.control.law_template`); default: the one the mission's
        ``controller:`` block names.
    """

    def __init__(self, mission: Mission, config: FlightConfig | None = None,
                 send: Callable[[Any], None] | None = None, system: int = 1,
                 note: Callable[[str], None] | None = None,
                 controller: Controller | None = None) -> None:
        self.mission = mission
        self.config = cfg = config or FlightConfig()
        self.controller = controller or make_controller(mission.controller,
                                                        ControlModel(mission.airframe))
        self.profile = output_profile(cfg.output, mission.airframe, cfg.target_system,
                                      cfg.target_component)
        self.outbox: list[Any] = []
        self.send = send or self.outbox.append
        self.commands = CommandClient(
            self.send, target_system=cfg.target_system,
            target_component=cfg.target_component, system=system, component=AUTOPILOT_COMPONENT,
            retry_s=cfg.command_retry_s, tries=cfg.command_retries)
        self.events: list[str] = []
        self._t = 0.0
        self.note = note or self._note
        self.phases = FlightPhases(mission, cfg, self.commands,
                                   offboard_mode=self.profile.uses_offboard_mode,
                                   note=self.note, say=self.send,
                                   firmware=self.profile.firmware_refusal)
        self.log = FlightLog()
        self.loss_of_control = LossOfControl(mission.abort)
        self.abort: dict[str, Any] | None = None  # the loss-of-control abort: t_s, reason, action
        self.trajectory: StartedTrajectory | None = None  # the reference placed at the start
        self.reference: Reference | None = None  # of the last control step (None: not flying)
        self.output: ControlOutput | None = None
        self.invalid_commands = 0  # controller outputs replaced by the level trim

    def _note(self, text: str) -> None:
        self.events.append(f"t={self._t:7.3f} {text}")

    @property
    def phase(self) -> Phase:
        """Where the flight is."""
        return self.phases.phase

    def heartbeat(self, msg: Any) -> None:
        """The flight controller's HEARTBEAT (its mode; the first one ends CONNECT)."""
        self.phases.on_heartbeat(msg)

    def autopilot_version(self, msg: Any) -> None:
        """The flight controller's AUTOPILOT_VERSION (its firmware release, asked in setup)."""
        self.phases.firmware.on_autopilot_version(msg)

    def answer(self, state: VehicleState) -> tuple[float, ...]:
        """Take a new state and return the normalised controls that answer it (the step's
        reference and controller output stay in :attr:`reference` and :attr:`output`)."""
        self._t = state.t
        self.phases.on_state(state)
        controls = self._controls(state)
        # touchdown asks whether the vehicle holds itself up: the thrust of this answer
        self.phases.thrust_share = sum(denormalize(controls, self.mission.airframe).thrust) / \
            self.mission.airframe.weight
        return controls

    def _controls(self, state: VehicleState) -> tuple[float, ...]:
        self.reference = self.output = None
        if self.phase is Phase.ABORTING:  # hold-trim, also while the FC takes over a landing
            assert self.abort is not None
            return trim_controls(self.mission.airframe, state.t - self.abort["t_s"],
                                 self.config.failsafe)
        if not self.phases.flying:
            return CUT_CONTROLS
        tm = self.phases.mission_time(state)
        if self.trajectory is None:  # the first flying state: the mission is placed at it
            assert self.phases.start is not None
            self.trajectory = self.mission.flown_from(self.phases.start)
            rule, offset = self.mission.start, self.trajectory.offset.describe()
            self.note(f"mission flown from the start, {offset} from initial ({rule.yaw} yaw)"
                      if rule.frame == "relative" else
                      f"mission flown as written (absolute frame), the start {offset} from "
                      "initial")
        ref = self.trajectory.update(tm)
        controls, out, valid = control_step(self.controller, self.mission.airframe, tm, state,
                                            ref, self.log)
        if not valid:
            self.invalid_commands += 1
            self.note("controller produced an invalid command: level trim sent")
        lost = self.loss_of_control.update(state.t, self.log.error[-1], out.saturated)
        if lost is not None:
            self._abort(state, lost)
            return self._controls(state)
        self.reference, self.output = ref, out
        return controls

    def _abort(self, state: VehicleState, reason: str) -> None:
        """Loss of control: stop the mission, tell the FC, hand over to the abort action."""
        action = self.mission.abort.action
        self.abort = {"t_s": state.t, "mission_time_s": self.phases.mission_time(state),
                      "reason": reason, "action": action}
        self.note(f"{reason}: abort ({action})")
        self.send(M.MAVLink_statustext_message(
            M.MAV_SEVERITY_EMERGENCY, f"Companion: loss of control, abort {action}".encode(),
            0, 0))
        self.phases.abort(state, action)

    def acknowledge(self, msg: Any, result: int) -> None:
        """The flight controller's COMMAND_ACK (a MAV_RESULT) to ``msg`` from the outbox."""
        self.commands.on_ack(M.MAVLink_command_ack_message(
            msg.command, result, 0, 0, self.commands.own[0], self.commands.own[1]))
