"""Message streams per link, like PX4's MAVLink instances, and when they are published.

Each link (:class:`Peer`) has its own stream table; SET_MESSAGE_INTERVAL changes the link it
arrives on. Defaults [Hz] (companion / GCS): HEARTBEAT 1/1, SYS_STATUS 1/1, ATTITUDE 50/10,
LOCAL_POSITION_NED 50/10, ATTITUDE_QUATERNION 10/5, SERVO_OUTPUT_RAW 10/2,
ACTUATOR_OUTPUT_STATUS 10/2, and on the companion link the flight controller's own TIMESYNC
requests at 10 Hz (docs/firmware/px4.md PX4-TS-3; the ideal core does as PX4). Publication
times lie on a grid of the interval in simulation time, so streams of the same interval go out
together; the messages of one link published at one step leave in one UDP datagram. Requested
messages (REQUEST_MESSAGE) follow their COMMAND_ACK at once. A personality's timer (ArduPilot's
TIMESYNC every 10 s, AP-TS-3) rides on the same schedule but is no stream: never forced out at
boot, and no SET_MESSAGE_INTERVAL or REQUEST_MESSAGE reaches it.

State messages carry their sample's time where the firmware stamps them so (PX4-ST-1, PX4-ST-2), and
then a sample goes out once per link (PX4-ST-3): a slot whose sample was already sent is
skipped (:attr:`Publisher.state_held` when it is the companion's lockstep state).

During a ``telemetry_freeze`` fault window (``sim.faults`` of the scenario) no state message
goes to the companion, while physics, the other streams and the GCS links go on.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from autopilot.wire.endpoint import MavLink, mavlink
from sitl.clock import SimClock, period_steps
from sitl.flight_controller.telemetry import ATTITUDE, LOCAL_POSITION_NED, STATE_IDS, Telemetry
from sitl.scenario import FaultsConfig

M = mavlink
HEARTBEAT = M.MAVLINK_MSG_ID_HEARTBEAT
# LOCAL_POSITION_NED before ATTITUDE: published at one step, the companion's state of that
# step (made on the attitude) then holds the position of the same step
COMPANION_RATES_HZ = {HEARTBEAT: 1.0, M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
                      LOCAL_POSITION_NED: 50.0, ATTITUDE: 50.0,
                      M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 10.0,
                      M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 10.0,
                      M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 10.0,
                      M.MAVLINK_MSG_ID_TIMESYNC: 10.0}  # PX4-TS-3: the FC's own requests
GCS_RATES_HZ = {HEARTBEAT: 1.0, M.MAVLINK_MSG_ID_SYS_STATUS: 1.0, LOCAL_POSITION_NED: 10.0,
                ATTITUDE: 10.0, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 5.0,
                M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 2.0,
                M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 2.0}
LOCKSTEP_IDS = (ATTITUDE, LOCAL_POSITION_NED)  # the state the companion answers
ONE_SHOT_IDS = frozenset({M.MAVLINK_MSG_ID_AUTOPILOT_VERSION})  # requestable, never streamed


@dataclass(slots=True)
class Stream:
    """One message's publication interval on one link."""

    msg_id: int
    default_steps: int | None  # physics steps between publications by default
    steps: int | None  # physics steps between publications now; None: disabled
    next_step: int = 0  # physics step of the next publication
    phase_steps: int = 0  # offset of the publication grid [physics steps]
    timer: bool = False  # the firmware's own timer: not forced, not set by the link

    def schedule(self, now: int) -> None:
        """Next publication on the interval's grid (shifted by the phase) after step ``now``."""
        if self.steps is not None:
            self.next_step = ((now - self.phase_steps) // self.steps + 1) * self.steps \
                + self.phase_steps


@dataclass
class Peer:
    """One MAVLink link of the SITL with its own stream table."""

    link: MavLink
    companion: bool  # the lockstep partner; the others are ground stations
    streams: dict[int, Stream] = field(default_factory=dict)
    one_shot: list[int] = field(default_factory=list)  # requested, published after the ACK
    sent_samples: dict[int, int] = field(default_factory=dict)  # state msg id -> sample [us]

    @classmethod
    def with_rates(cls, link: MavLink, companion: bool, rates_hz: dict[int, float],
                   clock: SimClock, phases_ms: dict[int, float] | None = None,
                   timers: frozenset[int] = frozenset()) -> Peer:
        """A link streaming ``rates_hz`` ({message id: default rate [Hz]}, 0: known but off),
        each on its grid shifted by ``phases_ms`` ({message id: offset [ms]}); the ids of
        ``timers`` are the firmware's own timers (:attr:`Stream.timer`)."""
        phases = phases_ms or {}
        streams = {}
        for mid, hz in rates_hz.items():
            n = clock.steps(1.0 / hz) if hz > 0 else None
            phase = round(phases.get(mid, 0.0) * 1e-3 * clock.rate_hz)
            streams[mid] = Stream(mid, n, n, phase, phase, mid in timers)
        return cls(link, companion, streams)

    def set_interval(self, msg_id: float, interval_us: float, clock: SimClock) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL: interval [us], -1 off, 0 default; a MAV_RESULT."""
        stream = self.streams.get(int(msg_id)) if float(msg_id).is_integer() else None
        if stream is None or stream.timer:
            return M.MAV_RESULT_DENIED
        if interval_us == -1:
            stream.steps = None
        elif interval_us == 0:
            stream.steps = stream.default_steps
        elif interval_us > 0:
            stream.steps = clock.steps(interval_us * 1e-6)
        else:
            return M.MAV_RESULT_DENIED
        stream.schedule(clock.step)
        return M.MAV_RESULT_ACCEPTED

    def request(self, msg_id: float) -> int:
        """MAV_CMD_REQUEST_MESSAGE: queue one message of a stream or :data:`ONE_SHOT_IDS`."""
        mid = int(msg_id) if float(msg_id).is_integer() else -1
        stream = self.streams.get(mid)
        if (stream is None or stream.timer) and mid not in ONE_SHOT_IDS:
            return M.MAV_RESULT_DENIED
        self.one_shot.append(mid)
        return M.MAV_RESULT_ACCEPTED

    @property
    def lockstep_id(self) -> int:
        """The state message whose publication the companion answers: ATTITUDE (the state is
        stamped by the attitude), LOCAL_POSITION_NED while ATTITUDE is off."""
        return ATTITUDE if self.streams[ATTITUDE].steps is not None else LOCAL_POSITION_NED

    def control_period(self, clock: SimClock) -> int:
        """Lockstep control period [physics steps] on this link: the interval of
        :attr:`lockstep_id` (:func:`sitl.clock.period_steps`)."""
        return period_steps(clock, self.streams[self.lockstep_id].steps)


class Publisher:
    """Sends each link's due streams and requested messages.

    Parameters
    ----------
    peers : list of Peer
        The links, the companion first.
    telemetry : Telemetry
        Builds the messages.
    faults : FaultsConfig
        The scenario's telemetry-freeze windows.
    clock : SimClock
        Simulation time.
    idle_steps : int
        Steps to the next look when every stream is off.
    available : callable, optional
        ``available(msg_id)``: False while the firmware has nothing to send for a stream (e.g.
        LOCAL_POSITION_NED before its estimator has an origin); the slot passes unsent.
    """

    def __init__(self, peers: list[Peer], telemetry: Telemetry, faults: FaultsConfig,
                 clock: SimClock, idle_steps: int,
                 available: Callable[[int], bool] | None = None) -> None:
        self.peers = peers
        self.telemetry = telemetry
        self.faults = faults
        self.clock = clock
        self.idle_steps = idle_steps
        self.available = available or (lambda _msg_id: True)
        self.next_step = 0  # physics step of the next due stream over every link
        self.last_state: dict[int, Any] = {}  # msg id -> the last state message the companion got
        # the companion's lockstep state was due at the last publication of its slot, but its
        # sample had gone out already (PX4-ST-3): no new state to answer
        self.state_held = False

    def frozen(self, peer: Peer) -> bool:
        """True while a telemetry-freeze fault withholds state from this peer."""
        return peer.companion and self.faults.telemetry_frozen(self.clock.seconds)

    def publish(self, step: int, force: bool = False) -> bool:
        """Send what is due at ``step`` (everything with ``force``).

        Returns
        -------
        bool
            True when a state message went to the companion (a new lockstep state).
        """
        state_sent = False
        for peer in self.peers:
            frozen = self.frozen(peer)
            queued = False
            for s in peer.streams.values():
                if s.steps is None or (s.next_step > step and not (force and not s.timer)):
                    continue
                s.schedule(step)
                lockstep_slot = peer.companion and s.msg_id == peer.lockstep_id
                if lockstep_slot:
                    self.state_held = False
                if (frozen and s.msg_id in STATE_IDS) or not self.available(s.msg_id):
                    continue
                msg = self.telemetry.message(s.msg_id)
                if s.msg_id in STATE_IDS and self._sent_before(peer, s.msg_id, force):
                    self.state_held = self.state_held or lockstep_slot
                    continue
                if peer.companion and s.msg_id in LOCKSTEP_IDS:
                    self.last_state[s.msg_id] = msg
                    state_sent = state_sent or lockstep_slot
                peer.link.queue(msg)
                queued = True
            if peer.one_shot:
                self._queue_requested(peer, frozen)
                queued = True
            if queued:
                peer.link.flush()
        self.reschedule()
        return state_sent

    def _sent_before(self, peer: Peer, msg_id: int, force: bool) -> bool:
        """PX4-ST-3: a stream sends a sample once (``_att_sub.update``); True when this one
        went out on ``peer`` already. A forced publication (the boot re-send) re-sends it."""
        if not self.telemetry.sample_stamps:
            return False  # AP-ST-2: ArduPilot sends the current estimate at every slot
        sample = self.telemetry.sample_usec
        if peer.sent_samples.get(msg_id) == sample and not force:
            return True
        peer.sent_samples[msg_id] = sample
        return False

    @property
    def state_usec(self) -> int:
        """The stamp [us] of the companion's last lockstep state: its ``time_boot_ms``, the
        time a command answering it carries (:mod:`sitl.flight_controller.lockstep`)."""
        return self.last_state[self.peers[0].lockstep_id].time_boot_ms * 1000

    def publish_requested(self, peer: Peer) -> None:
        """Send the messages requested on ``peer`` now (after their COMMAND_ACK)."""
        self._queue_requested(peer, self.frozen(peer))
        peer.link.flush()

    def _queue_requested(self, peer: Peer, frozen: bool) -> None:
        for mid in peer.one_shot:
            if not (frozen and mid in STATE_IDS):
                peer.link.queue(self.telemetry.message(mid))
        peer.one_shot.clear()

    def republish(self) -> None:
        """Lockstep re-send: the companion's last state messages again (the very messages,
        stamps and all)."""
        for peer in self.peers:
            if peer.companion and not self.frozen(peer):
                for mid in (LOCAL_POSITION_NED, ATTITUDE):  # the publication's order
                    if peer.streams[mid].steps is not None and mid in self.last_state:
                        peer.link.queue(self.last_state[mid])
                peer.link.flush()

    def reschedule(self) -> None:
        """Find the next due stream after an interval changed (or a publication)."""
        steps = [s.next_step for peer in self.peers for s in peer.streams.values()
                 if s.steps is not None]
        self.next_step = min(steps) if steps else self.clock.step + self.idle_steps
