"""Message streams per link, like PX4's MAVLink instances, and when they are published.

Each link (:class:`Peer`) has its own stream table; SET_MESSAGE_INTERVAL changes the link it
arrives on. Defaults [Hz] (companion / GCS): HEARTBEAT 1/1, SYS_STATUS 1/1, ATTITUDE 50/10,
LOCAL_POSITION_NED 50/10, ATTITUDE_QUATERNION 10/5, SERVO_OUTPUT_RAW 10/2,
ACTUATOR_OUTPUT_STATUS 10/2. Publication times lie on a grid of the interval in simulation
time, so streams of the same interval go out together with the same ``time_boot_ms``; the
messages of one link published at one step leave in one UDP datagram. Requested messages
(REQUEST_MESSAGE) follow their COMMAND_ACK at once.

During a ``telemetry_freeze`` fault window (``sim.faults`` of the scenario) no state message
goes to the companion, while physics, the other streams and the GCS links go on.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from autopilot.link.endpoint import MavLink, mavlink
from sitl.clock import SimClock
from sitl.firmware.telemetry import ATTITUDE, LOCAL_POSITION_NED, STATE_IDS, Telemetry
from sitl.scenario import FaultsConfig

M = mavlink
HEARTBEAT = M.MAVLINK_MSG_ID_HEARTBEAT
COMPANION_RATES_HZ = {HEARTBEAT: 1.0, M.MAVLINK_MSG_ID_SYS_STATUS: 1.0, ATTITUDE: 50.0,
                      LOCAL_POSITION_NED: 50.0, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 10.0,
                      M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 10.0,
                      M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 10.0}
GCS_RATES_HZ = {HEARTBEAT: 1.0, M.MAVLINK_MSG_ID_SYS_STATUS: 1.0, ATTITUDE: 10.0,
                LOCAL_POSITION_NED: 10.0, M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 5.0,
                M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 2.0,
                M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS: 2.0}
ONE_SHOT_IDS = frozenset({M.MAVLINK_MSG_ID_AUTOPILOT_VERSION})  # requestable, never streamed
DEFAULT_CONTROL_PERIOD_S = 0.02  # s, lockstep period with both state streams off


@dataclass(slots=True)
class Stream:
    """One message's publication interval on one link."""

    msg_id: int
    default_steps: int | None  # physics steps between publications by default
    steps: int | None  # physics steps between publications now; None: disabled
    next_step: int = 0  # physics step of the next publication

    def schedule(self, now: int) -> None:
        """Next publication on the interval's grid after step ``now``."""
        if self.steps is not None:
            self.next_step = (now // self.steps + 1) * self.steps


@dataclass
class Peer:
    """One MAVLink link of the SITL with its own stream table."""

    link: MavLink
    companion: bool  # the lockstep partner; the others are ground stations
    streams: dict[int, Stream] = field(default_factory=dict)
    one_shot: list[int] = field(default_factory=list)  # requested, published after the ACK

    @classmethod
    def with_rates(cls, link: MavLink, companion: bool, rates_hz: dict[int, float],
                   clock: SimClock) -> Peer:
        """A link streaming ``rates_hz`` ({message id: default rate [Hz]})."""
        steps = {mid: clock.steps(1.0 / hz) for mid, hz in rates_hz.items()}
        return cls(link, companion, {mid: Stream(mid, n, n) for mid, n in steps.items()})

    def set_interval(self, msg_id: float, interval_us: float, clock: SimClock) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL: interval [us], -1 off, 0 default; a MAV_RESULT."""
        stream = self.streams.get(int(msg_id)) if float(msg_id).is_integer() else None
        if stream is None:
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
        if mid not in self.streams and mid not in ONE_SHOT_IDS:
            return M.MAV_RESULT_DENIED
        self.one_shot.append(mid)
        return M.MAV_RESULT_ACCEPTED

    def control_period(self, clock: SimClock) -> int:
        """Lockstep control period [physics steps]: the shorter state-stream interval."""
        steps = [s.steps for s in (self.streams[ATTITUDE], self.streams[LOCAL_POSITION_NED])
                 if s.steps]
        return min(steps) if steps else clock.steps(DEFAULT_CONTROL_PERIOD_S)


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
    """

    def __init__(self, peers: list[Peer], telemetry: Telemetry, faults: FaultsConfig,
                 clock: SimClock, idle_steps: int) -> None:
        self.peers = peers
        self.telemetry = telemetry
        self.faults = faults
        self.clock = clock
        self.idle_steps = idle_steps
        self.next_step = 0  # physics step of the next due stream over every link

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
                if s.steps is None or (s.next_step > step and not force):
                    continue
                s.schedule(step)
                if frozen and s.msg_id in STATE_IDS:
                    continue
                if peer.companion and s.msg_id in STATE_IDS:
                    state_sent = True
                peer.link.queue(self.telemetry.message(s.msg_id))
                queued = True
            if peer.one_shot:
                self._queue_requested(peer, frozen)
                queued = True
            if queued:
                peer.link.flush()
        self.reschedule()
        return state_sent

    def publish_requested(self, peer: Peer) -> None:
        """Send the messages requested on ``peer`` now (after their COMMAND_ACK)."""
        self._queue_requested(peer, self.frozen(peer))
        peer.link.flush()

    def _queue_requested(self, peer: Peer, frozen: bool) -> None:
        for mid in peer.one_shot:
            if not (frozen and mid in STATE_IDS):
                peer.link.queue(self.telemetry.message(mid))
        peer.one_shot.clear()

    def republish(self, heartbeat: bool = True) -> None:
        """Lockstep re-send: the same state again, and with ``heartbeat`` a HEARTBEAT on
        every link (before the first tick; without it only the companion gets the state)."""
        for peer in self.peers:
            if not heartbeat and not peer.companion:
                continue
            if heartbeat:
                peer.link.queue(self.telemetry.message(HEARTBEAT))
            for mid in (ATTITUDE, LOCAL_POSITION_NED):
                if peer.streams[mid].steps is not None and not self.frozen(peer):
                    peer.link.queue(self.telemetry.message(mid))
            peer.link.flush()

    def reschedule(self) -> None:
        """Find the next due stream after an interval changed (or a publication)."""
        steps = [s.next_step for peer in self.peers for s in peer.streams.values()
                 if s.steps is not None]
        self.next_step = min(steps) if steps else self.clock.step + self.idle_steps
