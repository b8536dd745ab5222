"""One mission flown in one process: the plant, the companion's control step, no sockets.

:func:`fly_in_process` reproduces a lockstep ``dualduct sim`` flight
(:mod:`sitl.flight_controller.lockstep`) without MAVLink: the same :class:`~sitl.plant.Plant`, the
same :class:`autopilot.flight.companion.Companion` (phase machine + ``control_step``), the same
lockstep counting (:class:`sitl.clock.Frames`: a published state is a frame, its answer runs
one control period of :func:`sitl.clock.period_steps`), and what the wire does in between:

* the state is measured where the SITL measures it (every control period, and at every
  ATTITUDE_QUATERNION publication, which draws its own noise when it falls between periods),
  stamped with its sample's ``time_boot_ms`` (docs/firmware/px4.md PX4-ST-1) and rounded to
  float32 as ATTITUDE and LOCAL_POSITION_NED carry it; a period whose sample went out already
  brings no state (PX4-ST-3): the plant runs on one more period with the command held;
* its age is the autopilot's (:class:`autopilot.link.timesync.FcClock` in lockstep): the FC's
  clock at reception is the publication time that the servo feedback of the same datagram
  carries (``dualduct sim`` asks for ACTUATOR_OUTPUT_STATUS at the control rate);
* the answer is rounded to float32 as SET_ACTUATOR_CONTROL_TARGET carries it, checked as
  :mod:`sitl.flight_controller.intake` checks it, obeyed when armed in OFFBOARD and denormalised
  with the plant's airframe, then the plant advances one control period;
* the flight controller's answers to the companion's commands (stream rates, the firmware
  version the core reports, offboard, arming with the level and on-ground checks, disarming)
  come before the next state, as a lockstep COMMAND_ACK does
  (:mod:`sitl.flight_controller.commander`).

So the metrics equal those of the MAVLink flight of the same mission, airframe and seed
(``tests/harness/campaign/test_campaign_process.py`` checks it). Not modelled: link faults,
telemetry freezes and the offboard-loss failsafe (no command is ever missing here).
"""

from __future__ import annotations

import math
import struct
import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from autopilot.flight.companion import Companion
from autopilot.flight.errors import FlightError
from autopilot.flight.flight_config import FlightConfig
from autopilot.flight.metrics import acceptance_verdict, tracking_metrics
from autopilot.flight.phases import Phase
from autopilot.flight.step import FlightLog
from autopilot.link.command_client import CommandError
from autopilot.link.timesync import FcClock
from autopilot.mission.schema import Mission
from autopilot.types import VehicleState
from autopilot.vehicle.actuators import controls_valid, denormalize
from autopilot.wire.endpoint import mavlink
from autopilot.wire.protocol import FORCE_ARM_DISARM, PX4_MAIN_OFFBOARD
from sitl.clock import Frames, SimClock, period_steps
from sitl.flight_controller.commander import tilt_deg
from sitl.flight_controller.failsafe_config import FailsafeConfig
from sitl.flight_controller.outputs import CUT
from sitl.flight_controller.status import VehicleStatus, heartbeat_message
from sitl.flight_controller.streams import COMPANION_RATES_HZ
from sitl.flight_controller.telemetry import (
    ATTITUDE,
    ATTITUDE_QUATERNION,
    CORE_SW_VERSION,
    LOCAL_POSITION_NED,
    autopilot_version_message,
)
from sitl.plant import Plant

if TYPE_CHECKING:  # the simulator imports nothing of the control code at run time
    from autopilot.control.base import Controller

M = mavlink
_STATE_F32 = struct.Struct("<12f")  # ATTITUDE 6 floats + LOCAL_POSITION_NED 6 floats
_CONTROLS_F32 = struct.Struct("<6f")  # SET_ACTUATOR_CONTROL_TARGET controls[0..5]
_LATE_S = 5.0  # s after the land timeout before an unfinished flight is stopped
_NOT_METRICS = ("controller_step_median_us",)  # wall time: differs from run to run


@dataclass
class InProcessResult:
    """Outcome of an in-process flight."""

    completed: bool  # landed and disarmed
    reason: str  # "completed", or why the flight stopped
    passed: bool
    failures: list[str]
    metrics: dict[str, Any]  # autopilot.flight.metrics.tracking_metrics, without wall times
    sim_time_s: float  # s
    wall_time_s: float  # s
    log: FlightLog = field(repr=False)
    events: list[str] = field(default_factory=list)


class _Firmware:
    """The flight controller's answers to the companion's commands (the lockstep SITL's)."""

    def __init__(self, plant: Plant, clock: SimClock, failsafe: FailsafeConfig) -> None:
        self.plant = plant
        self.clock = clock
        self.max_arm_tilt_deg = failsafe.max_arm_tilt_deg
        self.armed = False
        self.offboard = False
        self.intervals = {mid: clock.steps(1.0 / COMPANION_RATES_HZ[mid])
                          for mid in (ATTITUDE, LOCAL_POSITION_NED)}  # [steps], until set

    @property
    def period(self) -> int:
        """Lockstep control period [steps]: the interval of ATTITUDE, the state the companion
        answers (:meth:`sitl.flight_controller.streams.Peer.control_period`)."""
        return period_steps(self.clock, self.intervals[ATTITUDE])

    def command(self, msg: Any) -> int:
        """A COMMAND_LONG of the companion; returns the MAV_RESULT."""
        if msg.command == M.MAV_CMD_SET_MESSAGE_INTERVAL and int(msg.param1) in self.intervals:
            self.intervals[int(msg.param1)] = self.clock.steps(msg.param2 * 1e-6)
            return M.MAV_RESULT_ACCEPTED
        if msg.command == M.MAV_CMD_REQUEST_MESSAGE and \
                msg.param1 == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return M.MAV_RESULT_ACCEPTED  # the message follows the ACK (:meth:`answer`)
        if msg.command == M.MAV_CMD_DO_SET_MODE:
            if int(msg.param2) != PX4_MAIN_OFFBOARD:  # the FC's own modes (an abort's
                return M.MAV_RESULT_UNSUPPORTED  # AUTO.LAND) are not modelled: refused
            self.offboard = True  # the stream of valid answers is always fresh here
            return M.MAV_RESULT_ACCEPTED
        if msg.command == M.MAV_CMD_COMPONENT_ARM_DISARM:
            forced = msg.param2 == FORCE_ARM_DISARM
            if msg.param1 == 1:
                roll, pitch, _ = self.plant.vehicle_state().attitude
                level = tilt_deg(roll, pitch) <= self.max_arm_tilt_deg
                if not forced and not (self.plant.on_ground and level):
                    return M.MAV_RESULT_DENIED
                self.armed = True
            elif self.armed and not forced and not self.plant.on_ground:
                return M.MAV_RESULT_DENIED
            else:
                self.armed = False
                self.plant.set_command(denormalize(CUT, self.plant.airframe))
            return M.MAV_RESULT_ACCEPTED
        return M.MAV_RESULT_UNSUPPORTED


def wire_state(measured: VehicleState, time_boot_ms: int, age_s: float = 0.0
               ) -> VehicleState | None:
    """A measured state as the companion receives it: ms stamp, float32 fields, its age.

    Returns None for a state the wire cannot carry or the companion rejects (non-finite).
    """
    a, r, p, v = measured.attitude, measured.rates, measured.position, measured.velocity
    try:
        f = _STATE_F32.unpack(_STATE_F32.pack(*a, *r, *p, *v))
    except (OverflowError, struct.error):
        return None
    if not all(math.isfinite(x) for x in f):
        return None
    return VehicleState(time_boot_ms / 1000.0, f[6:9], f[9:12], f[0:3], f[3:6], age_s)


def sample_usec(plant: Plant, clock: SimClock, measured: VehicleState) -> int:
    """Simulation time [us] of a measurement's sample (its age on the physics grid), as
    :class:`sitl.flight_controller.telemetry.Telemetry` stamps it."""
    return clock.time_usec - round((plant.t - measured.t) * 1e6)


def fly_in_process(mission: Mission, plant: Plant, config: FlightConfig | None = None,
                   failsafe: FailsafeConfig | None = None,
                   controller: Controller | None = None) -> InProcessResult:
    """Fly ``mission`` on ``plant`` from its current state, lockstep-exact, in this process.

    Parameters
    ----------
    mission : Mission
        What to fly; its airframe is the controller's (nominal) model.
    plant : Plant
        The simulated vehicle (its own airframe and scenario, e.g. perturbed ones).
    config : FlightConfig, optional
        Touchdown detection and land timeout, as for ``dualduct sim``.
    failsafe : FailsafeConfig, optional
        The flight controller's pre-arm level check (``plant.config.failsafe`` by default).
    controller : Controller, optional
        The law to fly instead of the one the mission names (a fresh one: it is not reset).

    Returns
    -------
    InProcessResult
    """
    wall0 = time.perf_counter()
    clock = SimClock(plant.config.rate_hz)
    frames = Frames(clock)
    firmware = _Firmware(plant, clock, failsafe or plant.config.failsafe)
    companion = Companion(mission, config, controller=controller)
    companion.heartbeat(heartbeat_message(VehicleStatus()))
    quaternion_steps = clock.steps(1.0 / COMPANION_RATES_HZ[ATTITUDE_QUATERNION])
    last_step = clock.steps(mission.duration + companion.config.land_timeout_s + _LATE_S)
    reason = "completed"
    fc_clock = FcClock(lockstep=True)
    sent: int | None = None  # us, the sample of the last state sent
    try:
        while companion.phase is not Phase.DONE:
            measured = plant.measure()
            sample = sample_usec(plant, clock, measured)
            if sample != sent:  # else no state this period (PX4-ST-3)
                sent = sample
                fc_clock.new_read(0.0)
                fc_clock.publication(clock.time_usec)  # the servo feedback beside the state
                ms = (sample // 1000) & 0xFFFFFFFF
                state = wire_state(measured, ms, fc_clock.age_s(ms))
                if state is None:
                    reason = "the state became non-finite (diverged)"
                    break
                frames.published(ms * 1000)
                _answer(companion, firmware, state, plant)  # the frame's answer, at once
                frames.tick()
            end = frames.next_period(firmware.period)
            while not frames.complete:  # stop where a quaternion publication measures
                nxt = min(end, (clock.step // quaternion_steps + 1) * quaternion_steps)
                plant.step(nxt - clock.step)
                clock.step = nxt
                if nxt % quaternion_steps == 0 and nxt < end:
                    plant.measure()
            if clock.step > last_step:
                reason = "no touchdown and disarm in time"
                break
    except (CommandError, FlightError) as exc:
        reason = str(exc)
    log = companion.log
    metrics = {k: v for k, v in tracking_metrics(mission, log).items() if k not in _NOT_METRICS}
    passed, failures = acceptance_verdict(mission, metrics)
    completed = reason == "completed"
    if not completed:
        passed, failures = False, [reason, *failures]
    return InProcessResult(completed, reason, passed, failures, metrics, clock.seconds,
                           time.perf_counter() - wall0, log, companion.events)


def _answer(companion: Companion, firmware: _Firmware, state: VehicleState,
            plant: Plant) -> None:
    """The companion's answer to a state, and the FC's to its commands, as over the wire."""
    controls = companion.answer(state)
    for msg in companion.outbox:
        if msg.get_type() == "COMMAND_LONG":  # the abort's STATUSTEXT needs no answer
            result = firmware.command(msg)
            companion.acknowledge(msg, result)
            if msg.command == M.MAV_CMD_REQUEST_MESSAGE and result == M.MAV_RESULT_ACCEPTED:
                companion.autopilot_version(autopilot_version_message(0, CORE_SW_VERSION))
    companion.outbox.clear()
    wire = _CONTROLS_F32.unpack(_CONTROLS_F32.pack(*controls))
    if firmware.armed and firmware.offboard and controls_valid(wire):
        plant.set_command(denormalize(wire, plant.airframe))
