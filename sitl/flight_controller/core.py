"""The SITL's flight controller: the parts of :mod:`sitl.flight_controller` wired around the plant.

:class:`FlightController` owns the main loop. It waits on every link for messages, hands each
to its handler (actuator commands through :mod:`~sitl.flight_controller.intake`, the rest to
:mod:`~sitl.flight_controller.commands`) and advances the plant, stopping at every scheduled event
on the way: a stream publication (:mod:`~sitl.flight_controller.streams`), the once-a-second reports
(:mod:`~sitl.flight_controller.reporting`), the offboard-loss deadline and the own hold/land loop
(:mod:`~sitl.flight_controller.failsafe`).

Clocks: in real time (``lockstep=False``) physics follows the wall clock and commands apply
when they arrive. In lockstep the plant advances one control period per answer of the
companion (:mod:`~sitl.flight_controller.lockstep`, which holds the handshake), falling back to
real-time pacing while the companion is silent. Only the companion link's actuator commands
tick the clock; a GCS link's are obeyed or rejected the same way but never advance time.

Given the same seed, airframe, scenario and the same companion messages, the log from the
first tick on is identical between runs (tlog timestamps aside).
"""

from __future__ import annotations

import select
import time
from collections.abc import Sequence
from typing import Any

from autopilot.vehicle.airframe import Airframe
from autopilot.wire.endpoint import MavLink, mavlink
from sitl.clock import SimClock
from sitl.flight_controller.commander import Commander
from sitl.flight_controller.commands import CommandHandler, command_params
from sitl.flight_controller.failsafe import Failsafe
from sitl.flight_controller.failsafe_config import PX4_OBL_RC_ACT, FailsafeConfig
from sitl.flight_controller.identity import AUTOPILOT_TYPE, VEHICLE_TYPE
from sitl.flight_controller.intake import (
    ACTUATOR_MESSAGES,
    ActuatorAcceptance,
    Setpoint,
    SetpointStream,
)
from sitl.flight_controller.lockstep import Answer, Due, Lockstep
from sitl.flight_controller.outputs import Outputs
from sitl.flight_controller.params import Parameter, ParameterTable, int_type
from sitl.flight_controller.reporting import Counters, Reporter, summary_line
from sitl.flight_controller.status import VehicleStatus
from sitl.flight_controller.streams import COMPANION_RATES_HZ, GCS_RATES_HZ, Peer, Publisher
from sitl.flight_controller.telemetry import Telemetry
from sitl.plant import Plant

M = mavlink
REPORT_PERIOD_S = 1.0  # s sim time between rejection / signing reports
STOP_POLL_S = 0.1  # s wall, longest wait for messages, so stop() is noticed soon


class FlightController:
    """PX4-like flight controller around a :class:`~sitl.plant.Plant`.

    Parameters
    ----------
    plant : Plant
        The simulated vehicle (its sensors give the published state).
    airframe : Airframe
        Actuator ranges and the PWM output mapping.
    companion : MavLink
        Link to the companion computer (the lockstep partner).
    gcs : sequence of MavLink
        Ground-station links (GCS default rates).
    lockstep : bool
        Lockstep clock (:mod:`sitl.flight_controller.lockstep`) instead of real time.
    failsafe : FailsafeConfig
        Failsafe, pre-arm and lockstep settings.

    A firmware personality subclasses it and swaps the seams below (the package's door).
    """

    name: str = "ideal"  # the --firmware choice (sitl.flight_controller.personalities)
    mav_type: int = VEHICLE_TYPE  # HEARTBEAT.type
    mav_autopilot: int = AUTOPILOT_TYPE  # HEARTBEAT.autopilot
    companion_rates_hz: dict[int, float] = COMPANION_RATES_HZ  # stream rules: default rates
    gcs_rates_hz: dict[int, float] = GCS_RATES_HZ
    stream_phases_ms: dict[int, float] = {}  # ms, publication grid offsets per message id
    timer_ids: frozenset[int] = frozenset()  # ids of the rate tables that are the FC's timers
    param_encoding: str = "bytewise"  # how integer parameters travel (.params)
    commander_type: type[Commander] = Commander  # arming checks and mode switches
    acceptance_type: type[ActuatorAcceptance] = ActuatorAcceptance  # actuator acceptance
    stream_type: type[SetpointStream] = SetpointStream  # what counts as the offboard signal
    failsafe_type: type[Failsafe] = Failsafe  # offboard loss and the own hold/land loop

    def __init__(self, plant: Plant, airframe: Airframe, companion: MavLink,
                 gcs: Sequence[MavLink] = (), *, lockstep: bool = True,
                 failsafe: FailsafeConfig | None = None) -> None:
        self.plant = plant
        self.clock = clock = SimClock(plant.config.rate_hz)
        self.config = config = failsafe or FailsafeConfig()
        links = [(companion, True, self.companion_rates_hz)] + [
            (link, False, self.gcs_rates_hz) for link in gcs]
        self.peers = [Peer.with_rates(*link, clock, self.stream_phases_ms, self.timer_ids)
                      for link in links]
        self.status = VehicleStatus(mav_type=self.mav_type, mav_autopilot=self.mav_autopilot)
        self.counters = Counters()
        self.outputs = Outputs(plant, airframe)
        self.acceptance = self.acceptance_type(airframe)
        self.stream = self.stream_type(clock.steps(config.offboard_loss_timeout_s))
        self.lockstep = Lockstep(clock, config.lockstep_resend_s,
                                 config.lockstep_timeout_s, enabled=lockstep)
        self.reporter = Reporter([p.link for p in self.peers], self.counters)
        self.commander = self.commander_type(self.status, plant, self.outputs, self.stream,
                                             clock, self.reporter, config.max_arm_tilt_deg)
        self.failsafe = self.failsafe_type(config, self.commander, self.stream, self.outputs,
                                           plant, airframe, clock, self.counters)
        telemetry = Telemetry(plant, airframe, clock, self.status, self.outputs, self.counters)
        self._report_steps = clock.steps(REPORT_PERIOD_S)
        self._report_next = self._report_steps
        self.publisher = Publisher(self.peers, telemetry, plant.config.faults, clock,
                                   idle_steps=self._report_steps,
                                   available=self.stream_available)
        self.params = self.parameters()
        self.commands = CommandHandler(
            self.commander, self.publisher, clock, self.params, self.interval_result,
            lambda: self.lockstep.boot_time_ns(clock.time_usec, time.monotonic()))
        self._end_step: int | None = None
        self._stop = False
        self._started_wall = time.monotonic()

    # -- seams of a personality -----------------------------------------------------------

    def parameters(self) -> ParameterTable:
        """The parameters, under the firmware's names (the ideal FC reports its settings)."""
        config = self.config
        return ParameterTable([
            Parameter("COM_OF_LOSS_T", config.offboard_loss_timeout_s),
            Parameter("COM_OBL_RC_ACT", PX4_OBL_RC_ACT[config.action], int_type("int32")),
            Parameter("SIM_RATE_HZ", float(self.clock.rate_hz)),
        ], self.param_encoding)

    def interval_result(self, msg_id: float, interval_us: float) -> int | None:
        """A MAV_RESULT refusing a SET_MESSAGE_INTERVAL outright, or None to let the link's
        stream table decide (the ideal FC refuses nothing up front)."""
        return None

    def stream_available(self, msg_id: int) -> bool:
        """False while the firmware has nothing to publish for ``msg_id`` (always True here)."""
        return True

    def stop(self) -> None:
        """Ask :meth:`run` to return (signal handlers call this)."""
        self._stop = True

    def summary(self) -> str:
        """One line: simulation time, packets, rejected commands, lockstep counts."""
        ls = self.lockstep
        return summary_line(self.reporter.links, self.counters, self.clock.seconds,
                            time.monotonic() - self._started_wall, ls.ticks, ls.stale,
                            ls.resends, self.name)

    # -- main loop -----------------------------------------------------------------------

    def run(self, duration: float | None = None) -> None:
        """Serve the links until :meth:`stop` or ``duration`` seconds of simulation time.

        Parameters
        ----------
        duration : float, optional
            Simulation time to run up to [s]; forever when omitted.
        """
        self._end_step = None if duration is None else self.clock.steps_ceil(duration)
        self._publish(self.clock.step, force=True)
        self.lockstep.start(time.monotonic(), self.clock.step)
        fds = {p.link.fileno(): p for p in self.peers}
        while not (self._stop or self._ended()):
            now = time.monotonic()
            if self.lockstep.realtime:
                timeout = self.lockstep.pacing_wait(now, self._next_event())
            else:
                timeout = self.lockstep.resend_wait(now)
            for fd in self._select(fds, min(timeout, STOP_POLL_S)):
                peer = fds[fd]
                for msg in peer.link.recv():
                    try:
                        self.handle(msg, peer)
                    except Exception as exc:  # noqa: BLE001 - bad input must not stop the FC
                        self.reporter.handler_error(msg, exc)
                    if self._stop or self._ended():
                        break
            now = time.monotonic()
            # silence only with no answer waiting at `now`: what came while this process was
            # descheduled is an answer; a stall of ours is not the companion's silence
            due = Due.NOTHING if _data_waiting(self.peers[0].link) else \
                self.lockstep.poll(now, self.clock.step)
            if due is Due.BOOT_RESEND:
                self.boot_resend()
            elif due is Due.RESEND:
                self.publisher.republish()
            elif due is Due.FALLBACK:
                self.reporter.statustext(M.MAV_SEVERITY_WARNING,
                                         "Lockstep: companion silent, real-time pacing")
            if self.lockstep.realtime:
                self._advance(self._capped(self.lockstep.pacing_step(now)))
        self._end_step = None  # a message handled after run() returns ticks uncapped

    def _ended(self) -> bool:
        return self._end_step is not None and self.clock.step >= self._end_step

    def _capped(self, step: int) -> int:
        return step if self._end_step is None else min(step, self._end_step)

    def _select(self, fds: dict[int, Peer], timeout: float) -> list[int]:
        pending = [fd for fd, p in fds.items() if p.link.has_pending]
        if pending:
            return pending
        return self.peers[0].link.waits.wait(list(fds), timeout)  # the companion's: lockstep

    def _advance(self, target: int) -> None:
        """Step the plant to ``target``, stopping at every scheduled event on the way."""
        clock = self.clock
        while clock.step < target:
            nxt = min(target, self._next_event())
            if nxt > clock.step:
                self.plant.step(nxt - clock.step)
                clock.step = nxt
            self._on_event()

    def _next_event(self) -> int:
        step = self.clock.step
        nxt = min(self.publisher.next_step, self._report_next)
        failsafe = self.failsafe.next_event()
        if failsafe is not None:
            nxt = min(nxt, failsafe)
        return max(nxt, step + 1)

    def _on_event(self) -> None:
        step = self.clock.step
        self.failsafe.on_step(step)
        if step >= self._report_next:
            self.reporter.report(self.clock.time_boot_ms)
            self._report_next = (step // self._report_steps + 1) * self._report_steps
        if step >= self.publisher.next_step:
            self._publish(step)

    def boot_resend(self) -> None:
        """Before the first tick: the boot step's publication again, fresh (every stream and
        a HEARTBEAT on every link), so a stream first asked for after t = 0 (ArduPilot's, off
        at boot) goes out too."""
        self._publish(self.clock.step, force=True)

    def _publish(self, step: int, force: bool = False) -> None:
        if self.publisher.publish(step, force):  # a new state to answer, by its own stamp
            self.lockstep.published(self.publisher.state_usec, self.peers[0].link.reads,
                                    time.monotonic())

    # -- incoming ------------------------------------------------------------------------

    def handle(self, msg: Any, peer: Peer) -> None:
        """Handle one message received on ``peer`` (the main loop calls this for each)."""
        mtype = msg.get_type()
        if mtype in ACTUATOR_MESSAGES:
            self._actuator_command(self.acceptance.from_message(msg), peer)
        elif mtype == "TIMESYNC":  # PX4-TS-1, PX4-TS-2 (the ideal core answers as PX4)
            self.commands.timesync(msg, peer)
        elif mtype in ("COMMAND_LONG", "COMMAND_INT"):
            params = command_params(msg)
            if msg.command == M.MAV_CMD_DO_SET_ACTUATOR:
                self._actuator_command(self.acceptance.from_do_set_actuator(msg, params), peer)
            else:
                self.commands.command(msg, peer, params)
        else:
            self.commands.request(msg, peer)

    def _actuator_command(self, setpoint: Setpoint, peer: Peer) -> None:
        """Count a rejection, obey a valid command when armed and in control, and (from the
        companion, when it answers the published state) tick the lockstep clock."""
        if setpoint.reason is not None:
            self.counters.rejected[setpoint.reason] += 1  # whether or not it answers the state
            if not setpoint.addressed:
                return
        answer = self.lockstep.answer(setpoint.stamp, peer.link.reads) if peer.companion else \
            Answer.NONE
        if answer is Answer.STALE:
            return
        if setpoint.reason is None:
            self._accept(setpoint)
        if answer is Answer.TICK:
            self._tick()

    def _accept(self, setpoint: Setpoint) -> None:
        self.stream.record(setpoint.controls, self.clock.step)
        if self.status.failsafe_active:
            self.failsafe.regained()
        if setpoint.passthrough:
            self.status.rc_override = True
        if self.acceptance.obeys(self.status, setpoint):
            self.outputs.apply(self.stream.last_valid)
            self.counters.obeyed += 1
        else:
            self.counters.ignored += 1

    def _tick(self) -> None:
        """Answered: one lockstep period, then on past the slots with no new state (PX4-ST-3)."""
        if self.lockstep.tick(time.monotonic()):
            self.reporter.statustext(M.MAV_SEVERITY_INFO, "Lockstep: companion back")
        period = self.peers[0].control_period(self.clock)
        self._advance(self._capped(self.lockstep.frames.next_period(period)))
        while self.publisher.state_held and not self._ended():
            self._advance(self._capped(self.lockstep.frames.next_period(period)))


def _data_waiting(link: MavLink) -> bool:
    """True when ``link`` has data not handled yet (a non-blocking look)."""
    try:
        return link.has_pending or bool(select.select([link.fileno()], [], [], 0.0)[0])
    except (OSError, ValueError):
        return False
