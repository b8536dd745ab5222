"""The flight controller the SITL plays around the plant (SPEC section 5).

Identity: system 1, component 1, HEARTBEAT type MAV_TYPE_VTOL_TILTROTOR, autopilot
MAV_AUTOPILOT_GENERIC, base_mode CUSTOM_MODE_ENABLED (+ SAFETY_ARMED when armed), custom_mode
PX4-style (main mode in bits 16-23, sub mode in bits 24-31), system_status STANDBY (disarmed),
ACTIVE (armed) or CRITICAL (failsafe). It boots in AUTO.LOITER (PX4 "Hold").

Streams are per link, like PX4's MAVLink instances; SET_MESSAGE_INTERVAL changes the link it
arrives on. Defaults [Hz] (companion / GCS): HEARTBEAT 1/1, SYS_STATUS 1/1, ATTITUDE 50/10,
LOCAL_POSITION_NED 50/10, ATTITUDE_QUATERNION 10/5, SERVO_OUTPUT_RAW 10/2,
ACTUATOR_OUTPUT_STATUS 10/2. Publication times lie on a grid of the interval in simulation
time, so streams of the same interval go out together with the same ``time_boot_ms``; messages
published at one step leave in one UDP datagram. ``time_boot_ms``/``time_usec`` are
simulation time at publication (sensor latency shows as older values, not older stamps).
SERVO_OUTPUT_RAW carries the PWM of the applied command by the airframe's output mapping
(thrust cut: pwm_min on the thrust channels, tilts at trim). ACTUATOR_OUTPUT_STATUS:
``actuator[0..5]`` the applied normalised controls [T1, T2, alpha1, alpha2, beta1, beta2],
``actuator[6..11]`` the plant's actual actuator states [N, N, rad, rad, rad, rad].

Commands (COMMAND_LONG; COMMAND_INT too, x/y/z as params 5-7), each answered with
COMMAND_ACK: SET_MESSAGE_INTERVAL (511: interval us, -1 off, 0 default), REQUEST_MESSAGE
(512), REQUEST_AUTOPILOT_CAPABILITIES (520), COMPONENT_ARM_DISARM (400; 21196 in param2
forces), DO_SET_MODE (176: param1 with CUSTOM_MODE_ENABLED, param2 main mode, param3 sub
mode; 6 = OFFBOARD), DO_SET_ACTUATOR (187); anything else UNSUPPORTED. Pre-arm checks:
landed, tilt at most ``max_arm_tilt_deg``, no active failsafe, and in OFFBOARD a valid
actuator command within the offboard-loss timeout; a failed check gives COMMAND_ACK DENIED and
a STATUSTEXT "Arming denied: <reason>". Entering OFFBOARD needs the same fresh stream.

Actuator commands, normalised [T1, T2, alpha1, alpha2, beta1, beta2] (thrust 0..1, tilts
-1..1): SET_ACTUATOR_CONTROL_TARGET (controls[0..5], group_mlx 0), HIL_ACTUATOR_CONTROLS
(controls[0..5]), DO_SET_ACTUATOR (params 1-6 in PX4's -1..1, so zero thrust is -1; param 7 =
index 0; NaN is rejected, not "leave unchanged" as on PX4) and RC_CHANNELS_OVERRIDE (PWM by the
airframe's output mapping). They are obeyed only when armed and in OFFBOARD; non-finite, out-
of-range, wrong-target, wrong group/index and incomplete RC commands are rejected and counted
by reason (NAMED_VALUE_INT ``rej_<reason>`` and a STATUSTEXT at most once a second when counts
change; exit summary). Only the companion link's actuator commands tick the lockstep clock; a
GCS link's are obeyed or rejected the same way but never advance time.

Signing: with a key on the links, unsigned, badly signed and replayed (old-timestamp) packets
are dropped by the link and reported like rejected commands: NAMED_VALUE_INT ``rej_unsign``,
``rej_badsig``, ``rej_replay`` and a STATUSTEXT at most once a second when they change.

Faults (``sim.faults`` of the scenario): during a ``telemetry_freeze`` window (simulation time)
no ATTITUDE, ATTITUDE_QUATERNION or LOCAL_POSITION_NED goes to the companion, while physics,
the other streams and the GCS links go on. In lockstep the companion then stops answering and
the real-time fallback (step 5 below) paces physics until its commands (e.g. its own
telemetry-loss failsafe) tick the clock again.

Offboard-loss failsafe (PX4 COM_OF_LOSS_T): armed in OFFBOARD with no valid command for
``offboard_loss_timeout_s`` of simulation time -> ``disarm`` (cut thrust and disarm, default),
``hold-trim`` (open-loop level hover trim) or ``land`` (level, thrust from a descent-rate loop
on the measured vertical speed, disarm on touchdown). It clears when valid commands return.

Clocks
------
Real time (``lockstep=False``): physics follows the wall clock; commands apply when they
arrive.

Lockstep handshake (``lockstep=True``), what the companion must do:

1. The control period P is the smaller of the ATTITUDE and LOCAL_POSITION_NED intervals
   on the companion link (request e.g. 4000 us for 250 Hz with SET_MESSAGE_INTERVAL; default
   20 ms). It is rounded to whole physics steps.
2. After publishing the state of simulation time t, the SITL processes what arrives in
   order. The first actuator command from the companion that answers this state (any of the
   four kinds, addressed to us, valid or not, armed or not) is the clock tick: the command is
   applied (when obeyed) and the plant advances exactly P; then the state of t + P is
   published. A command answers the state when its ``time_usec`` is the state's time
   (SET_ACTUATOR_CONTROL_TARGET, HIL_ACTUATOR_CONTROLS; 0 means unstamped) or, unstamped
   (RC_CHANNELS_OVERRIDE, DO_SET_ACTUATOR), when it is the first since the publication.
   Duplicates and answers to older states are counted as ``stale`` and ignored, so a
   duplicated or reordered datagram cannot shift the clock (for stamped commands: an
   unstamped duplicate that arrives after the tick answers the next state). Other messages
   (arm, mode, interval requests, the companion's own telemetry) are handled where they
   fall between ticks.
3. The companion answers each new state (a ``time_boot_ms`` it has not answered) with
   exactly one actuator command, and answers a repeated state by re-sending that command.
4. Lost packets: with no tick for ``lockstep_resend_s`` of wall time the state is published
   again (same stamp), so a lost state or a lost answer costs one re-send, not a stall.
   Before the first tick the state of t = 0 and a HEARTBEAT are re-sent every 0.1 s.
5. When no tick arrives for ``lockstep_timeout_s`` of wall time after the first one, the
   SITL paces physics in real time (so the offboard-loss failsafe fires) and obeys commands
   as they arrive, until an answer to a published state ticks the clock again.

Given the same seed, airframe, scenario and the same companion messages, the log from the
first tick on is identical between runs (tlog timestamps aside).
"""

from __future__ import annotations

import math
import select
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from autopilot.frames import euler_to_quaternion
from autopilot.link.endpoint import MavLink, mavlink
from autopilot.vehicle.actuators import (
    N_CONTROLS,
    controls_to_pwm,
    controls_valid,
    denormalize,
    from_actuator_set,
    pwm_to_controls,
)
from autopilot.vehicle.airframe import Airframe
from sitl.clock import SimClock
from sitl.plant import Plant

SYSTEM_ID = 1
COMPONENT_ID = 1

# PX4 custom main modes (px4_custom_mode.h) and AUTO sub modes.
PX4_MAIN_MODES = {1: "MANUAL", 2: "ALTCTL", 3: "POSCTL", 4: "AUTO", 5: "ACRO", 6: "OFFBOARD",
                  7: "STABILIZED", 8: "RATTITUDE"}
PX4_AUTO_SUB_MODES = {1: "READY", 2: "TAKEOFF", 3: "LOITER", 4: "MISSION", 5: "RTL", 6: "LAND"}
MAIN_OFFBOARD = 6
MAIN_AUTO = 4
SUB_LOITER = 3
SUB_LAND = 6
FORCE_MAGIC = 21196  # COMPONENT_ARM_DISARM param2: skip checks (PX4, ArduPilot)

M = mavlink
ATTITUDE = M.MAVLINK_MSG_ID_ATTITUDE
ATTITUDE_QUATERNION = M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION
LOCAL_POSITION_NED = M.MAVLINK_MSG_ID_LOCAL_POSITION_NED
SERVO_OUTPUT_RAW = M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW
ACTUATOR_OUTPUT_STATUS = M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS
SYS_STATUS = M.MAVLINK_MSG_ID_SYS_STATUS
HEARTBEAT = M.MAVLINK_MSG_ID_HEARTBEAT
AUTOPILOT_VERSION = M.MAVLINK_MSG_ID_AUTOPILOT_VERSION

COMPANION_RATES_HZ = {HEARTBEAT: 1.0, SYS_STATUS: 1.0, ATTITUDE: 50.0, LOCAL_POSITION_NED: 50.0,
                      ATTITUDE_QUATERNION: 10.0, SERVO_OUTPUT_RAW: 10.0,
                      ACTUATOR_OUTPUT_STATUS: 10.0}
GCS_RATES_HZ = {HEARTBEAT: 1.0, SYS_STATUS: 1.0, ATTITUDE: 10.0, LOCAL_POSITION_NED: 10.0,
                ATTITUDE_QUATERNION: 5.0, SERVO_OUTPUT_RAW: 2.0, ACTUATOR_OUTPUT_STATUS: 2.0}
STATE_IDS = frozenset({ATTITUDE, ATTITUDE_QUATERNION, LOCAL_POSITION_NED})
ONE_SHOT_IDS = frozenset({AUTOPILOT_VERSION})

REJECT_REASONS = ("non_finite", "range", "target", "group", "index", "rc_missing")
_NAMED = {"non_finite": "rej_nan", "range": "rej_range", "target": "rej_target",
          "group": "rej_group", "index": "rej_index", "rc_missing": "rej_rc"}
_SIGNING_NAMES = {"unsigned": "rej_unsign", "bad_signature": "rej_badsig",
                  "replay": "rej_replay"}
FAILSAFE_ACTIONS = ("disarm", "hold-trim", "land")
_ACTUATOR_TYPES = frozenset({"SET_ACTUATOR_CONTROL_TARGET", "HIL_ACTUATOR_CONTROLS",
                             "RC_CHANNELS_OVERRIDE"})
_SENSORS = (M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
            | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
            | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS)
_CUT = (0.0,) * N_CONTROLS


@dataclass(frozen=True)
class FailsafeConfig:
    """Flight-controller settings of the SITL (PX4 parameter in brackets)."""

    offboard_loss_timeout_s: float = 0.5  # s sim time (COM_OF_LOSS_T)
    action: str = "disarm"  # one of FAILSAFE_ACTIONS (COM_OBL_RC_ACT)
    max_arm_tilt_deg: float = 20.0  # deg, pre-arm level check
    land_descent_m_s: float = 0.7  # m/s, descent rate of the ``land`` action
    lockstep_timeout_s: float = 1.0  # s wall, silence before real-time pacing
    lockstep_resend_s: float = 0.05  # s wall without a tick before the state is re-sent

    def __post_init__(self) -> None:
        if self.action not in FAILSAFE_ACTIONS:
            raise ValueError(f"failsafe action must be one of {', '.join(FAILSAFE_ACTIONS)}")
        for name in ("offboard_loss_timeout_s", "lockstep_timeout_s", "land_descent_m_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be > 0, got {value}")
        if not 0 < self.max_arm_tilt_deg <= 90:
            raise ValueError("max_arm_tilt_deg must lie within 0..90")


class _Stream:
    __slots__ = ("msg_id", "default_steps", "steps", "next_step")

    def __init__(self, msg_id: int, steps: int | None) -> None:
        self.msg_id = msg_id
        self.default_steps = steps
        self.steps = steps  # None: disabled
        self.next_step = 0

    def schedule(self, now: int) -> None:
        if self.steps is not None:
            self.next_step = (now // self.steps + 1) * self.steps


@dataclass
class Peer:
    """One MAVLink link of the SITL with its own stream table."""

    link: MavLink
    companion: bool
    streams: dict[int, _Stream] = field(default_factory=dict)
    one_shot: list[int] = field(default_factory=list)


@dataclass
class Counters:
    """What the exit summary reports."""

    ticks: int = 0
    stale: int = 0  # lockstep: duplicate answers and answers to older states, ignored
    resends: int = 0  # lockstep: states re-sent because no answer came
    obeyed: int = 0
    ignored: int = 0  # valid but not armed/offboard
    rejected: dict[str, int] = field(default_factory=lambda: dict.fromkeys(REJECT_REASONS, 0))
    failsafes: int = 0
    handler_errors: int = 0  # messages that raised inside a handler (a bug: reported)

    @property
    def rejected_total(self) -> int:
        return sum(self.rejected.values())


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
        Lockstep clock (see the module docstring) instead of real time.
    failsafe : FailsafeConfig
        Failsafe and pre-arm settings.
    """

    def __init__(self, plant: Plant, airframe: Airframe, companion: MavLink,
                 gcs: Sequence[MavLink] = (), *, lockstep: bool = True,
                 failsafe: FailsafeConfig | None = None) -> None:
        self.plant = plant
        self.airframe = airframe
        self.clock = SimClock(plant.config.rate_hz)
        self.lockstep = lockstep
        self.fs = failsafe or FailsafeConfig()
        self.peers = [self._peer(companion, True)] + [self._peer(g, False) for g in gcs]
        self.armed = False
        self.main_mode = MAIN_AUTO
        self.sub_mode = SUB_LOITER
        self.failsafe_active = False
        self.rc_override = False  # RC overrides drive the outputs (passthrough, any mode)
        self.counters = Counters()
        self.applied: tuple[float, ...] = _CUT  # normalised command the plant tracks
        self.last_valid: tuple[float, ...] = _CUT
        self.last_valid_step: int | None = None
        self._timeout_steps = self.clock.steps(self.fs.offboard_loss_timeout_s)
        self._hover = min(1.0, airframe.weight / 2.0 / airframe.thrust.maximum)
        self._land_thrust = self._hover
        self._fc_steps = self.clock.steps(0.01)  # 100 Hz for the SITL's own hold/land loop
        self._fc_next = 0
        self._house_steps = self.clock.steps(1.0)
        self._house_next = self._house_steps
        self._reported_rejects = 0
        self._state_step = -1
        self._state_msgs: dict[int, Any] = {}
        self._measured: Any = None
        self._stop = False
        self._error_kinds: set[tuple[str, str]] = set()
        self._started = False  # lockstep: first tick seen
        self._answered = True  # lockstep: the last published state has had its tick
        self._state_usec = 0  # time of the last published companion state [us]
        self._fallback = False  # lockstep: pacing in real time while the companion is silent
        self._last_tick_wall = 0.0
        self._rt_base = (time.monotonic(), 0)
        self._next_pub = 0
        self._started_wall = time.monotonic()
        self._faults = plant.config.faults
        self._reported_signing = 0

    # -- setup ---------------------------------------------------------------------------

    def _peer(self, link: MavLink, companion: bool) -> Peer:
        rates = COMPANION_RATES_HZ if companion else GCS_RATES_HZ
        streams = {mid: _Stream(mid, self.clock.steps(1.0 / hz)) for mid, hz in rates.items()}
        return Peer(link, companion, streams)

    @property
    def period_steps(self) -> int:
        """Lockstep control period in physics steps (companion ATTITUDE/LPN interval)."""
        st = self.peers[0].streams
        steps = [s.steps for s in (st[ATTITUDE], st[LOCAL_POSITION_NED]) if s.steps]
        return min(steps) if steps else self.clock.steps(0.02)

    def stop(self) -> None:
        """Ask :meth:`run` to return (signal handlers call this)."""
        self._stop = True

    # -- main loop -----------------------------------------------------------------------

    def run(self, duration: float | None = None) -> None:
        """Serve the links until :meth:`stop` or ``duration`` seconds of simulation time.

        Parameters
        ----------
        duration : float, optional
            Simulation time to run [s]; forever when omitted.
        """
        end_step = None if duration is None else self.clock.steps_ceil(duration)
        self._end_step = end_step
        self._publish(0, force=True)
        self._refresh_next_pub()
        last_repub = time.monotonic()
        fds = {p.link.fileno(): p for p in self.peers}
        self._rt_base = (time.monotonic(), 0)
        while not self._stop:
            if end_step is not None and self.clock.step >= end_step:
                break
            now = time.monotonic()
            if self.lockstep and not self._fallback:
                if not self._started:
                    timeout = max(0.0, 0.1 - (now - last_repub))
                else:
                    since = now - max(self._last_tick_wall, last_repub)
                    timeout = max(0.0, self.fs.lockstep_resend_s - since)
            else:
                due = self._rt_base[0] + (self._next_event() - self._rt_base[1]) * self.clock.dt
                timeout = min(0.05, max(0.0, due - now))
            ready = self._select(fds, min(timeout, 0.1))  # 0.1: notice stop() soon
            for fd in ready:
                peer = fds[fd]
                for msg in peer.link.recv():
                    try:
                        self._handle(msg, peer)
                    except Exception as exc:  # noqa: BLE001 - bad input must not stop the FC
                        self._handler_error(msg, exc)
                    if self._stop or (end_step is not None and self.clock.step >= end_step):
                        break
            now = time.monotonic()
            if self.lockstep and not self._fallback:
                if not self._started:
                    if now - last_repub >= 0.1:
                        self._republish()
                        last_repub = now
                elif now - self._last_tick_wall > self.fs.lockstep_timeout_s:
                    self._fallback = True
                    self._answered = True
                    self._rt_base = (now, self.clock.step)
                    self._statustext(M.MAV_SEVERITY_WARNING,
                                     "Lockstep: companion silent, real-time pacing")
                elif not self._answered and now - max(self._last_tick_wall, last_repub) >= \
                        self.fs.lockstep_resend_s:
                    self.counters.resends += 1  # the state or its answer was lost
                    self._republish(heartbeat=False)
                    last_repub = now
            if not self.lockstep or self._fallback:
                target = self._rt_base[1] + int((now - self._rt_base[0]) * self.clock.rate_hz)
                if end_step is not None:
                    target = min(target, end_step)
                self._advance(target)

    @staticmethod
    def _select(fds: dict[int, Peer], timeout: float) -> list[int]:
        pending = [fd for fd, p in fds.items() if p.link.has_pending]
        if pending:
            return pending
        try:
            ready, _, _ = select.select(list(fds), [], [], timeout)
        except (OSError, ValueError):
            return []
        return ready

    def _tick(self) -> None:
        """One lockstep period (an actuator command arrived)."""
        self.counters.ticks += 1
        self._last_tick_wall = time.monotonic()
        if not self._started:
            self._started = True
        if self._fallback:
            self._fallback = False
            self._statustext(M.MAV_SEVERITY_INFO, "Lockstep: companion back")
        target = self.clock.step + self.period_steps
        if self._end_step is not None:
            target = min(target, self._end_step)
        self._advance(target)

    def _advance(self, target: int) -> None:
        """Step the plant to ``target``, stopping at every scheduled event on the way."""
        clock = self.clock
        while clock.step < target:
            nxt = min(target, self._next_event())
            if nxt > clock.step:
                self.plant.step(nxt - clock.step)
                clock.step = nxt
            self._on_boundary()

    def _next_event(self) -> int:
        nxt = min(self._next_pub, self._house_next)
        deadline = self._failsafe_deadline()
        if deadline is not None:
            nxt = min(nxt, deadline)
        if self._own_control_active():
            nxt = min(nxt, self._fc_next)
        return max(nxt, self.clock.step + 1) if nxt <= self.clock.step else nxt

    def _on_boundary(self) -> None:
        step = self.clock.step
        deadline = self._failsafe_deadline()
        if deadline is not None and step >= deadline:
            self._trigger_failsafe()
        if self._own_control_active() and step >= self._fc_next:
            self._own_control()
            self._fc_next = step + self._fc_steps
        if step >= self._house_next:
            self._housekeeping()
            self._house_next = (step // self._house_steps + 1) * self._house_steps
        if step >= self._next_pub:
            self._publish(step)
            self._refresh_next_pub()

    # -- publication ---------------------------------------------------------------------

    def _refresh_next_pub(self) -> None:
        nxt = None
        for peer in self.peers:
            for s in peer.streams.values():
                if s.steps is not None and (nxt is None or s.next_step < nxt):
                    nxt = s.next_step
        self._next_pub = nxt if nxt is not None else self.clock.step + self._house_steps

    def _frozen(self, peer: Peer) -> bool:
        """True while a telemetry-freeze fault withholds state from this peer."""
        return peer.companion and self._faults.telemetry_frozen(self.clock.seconds)

    def _publish(self, step: int, force: bool = False) -> None:
        for peer in self.peers:
            sent = False
            frozen = self._frozen(peer)
            for s in peer.streams.values():
                if s.steps is None or (s.next_step > step and not force):
                    continue
                s.next_step = (step // s.steps + 1) * s.steps
                if frozen and s.msg_id in STATE_IDS:
                    continue
                if peer.companion and s.msg_id in STATE_IDS:
                    self._answered = False  # a new state waits for its answer
                    self._state_usec = self.clock.time_boot_ms * 1000
                peer.link.queue(self._message(s.msg_id))
                sent = True
            if peer.one_shot:
                for mid in peer.one_shot:
                    if not (frozen and mid in STATE_IDS):
                        peer.link.queue(self._message(mid))
                peer.one_shot.clear()
                sent = True
            if sent:
                peer.link.flush()

    def _republish(self, heartbeat: bool = True) -> None:
        """Lockstep: the same state again (and, before the first tick, a heartbeat)."""
        for peer in self.peers:
            if not heartbeat and not peer.companion:
                continue
            if heartbeat:
                peer.link.queue(self._message(HEARTBEAT))
            for mid in (ATTITUDE, LOCAL_POSITION_NED):
                if peer.streams[mid].steps is not None and not self._frozen(peer):
                    peer.link.queue(self._message(mid))
            peer.link.flush()

    def _state_message(self, msg_id: int) -> Any:
        """A state message of this step; the state is measured once per step (one noise draw)."""
        if self._state_step != self.clock.step:
            self._measured = self.plant.measure()
            self._state_msgs = {}
            self._state_step = self.clock.step
        msg = self._state_msgs.get(msg_id)
        if msg is None:
            m = self._measured
            ms = self.clock.time_boot_ms
            roll, pitch, yaw = m.attitude
            p, q, r = m.rates
            if msg_id == ATTITUDE:
                msg = M.MAVLink_attitude_message(ms, roll, pitch, yaw, p, q, r)
            elif msg_id == LOCAL_POSITION_NED:
                msg = M.MAVLink_local_position_ned_message(ms, *m.position, *m.velocity)
            else:
                qw, qx, qy, qz = euler_to_quaternion(roll, pitch, yaw)
                msg = M.MAVLink_attitude_quaternion_message(ms, qw, qx, qy, qz, p, q, r,
                                                            [0.0, 0.0, 0.0, 0.0])
            self._state_msgs[msg_id] = msg
        return msg

    def _message(self, msg_id: int) -> Any:
        if msg_id in STATE_IDS:
            return self._state_message(msg_id)
        if msg_id == HEARTBEAT:
            return self._heartbeat()
        if msg_id == SYS_STATUS:
            rej = min(self.counters.rejected_total, 65535)
            health = _SENSORS | M.MAV_SYS_STATUS_GEOFENCE  # no fence: never in breach
            if self.failsafe_active:
                health &= ~M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
            return M.MAVLink_sys_status_message(_SENSORS, _SENSORS, health, 0, 65535, -1, -1,
                                                0, rej, rej, 0, 0, 0)
        if msg_id == SERVO_OUTPUT_RAW:
            pwm = controls_to_pwm(self.applied, self.airframe)
            raw = [int(pwm.get(ch, 0)) for ch in range(1, 17)]
            return M.MAVLink_servo_output_raw_message(self.clock.time_usec & 0xFFFFFFFF, 0, *raw)
        if msg_id == ACTUATOR_OUTPUT_STATUS:
            s = self.plant.state
            values = list(self.applied) + [float(s.thrust[0]), float(s.thrust[1]),
                                           float(s.alpha[0]), float(s.alpha[1]),
                                           float(s.beta[0]), float(s.beta[1])]
            values += [0.0] * (32 - len(values))
            return M.MAVLink_actuator_output_status_message(self.clock.time_usec, 0x3F, values)
        if msg_id == AUTOPILOT_VERSION:
            caps = M.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            return M.MAVLink_autopilot_version_message(caps, 0x00010000, 0, 0, 0, [0] * 8,
                                                       [0] * 8, [0] * 8, 0, 0, 0)
        raise KeyError(msg_id)

    def _heartbeat(self) -> Any:
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base |= M.MAV_MODE_FLAG_SAFETY_ARMED
        if self.main_mode == MAIN_OFFBOARD:
            base |= (M.MAV_MODE_FLAG_AUTO_ENABLED | M.MAV_MODE_FLAG_GUIDED_ENABLED
                     | M.MAV_MODE_FLAG_STABILIZE_ENABLED)
        custom = (self.main_mode << 16) | (self.sub_mode << 24)
        if self.failsafe_active:
            status = M.MAV_STATE_CRITICAL
        else:
            status = M.MAV_STATE_ACTIVE if self.armed else M.MAV_STATE_STANDBY
        return M.MAVLink_heartbeat_message(M.MAV_TYPE_VTOL_TILTROTOR, M.MAV_AUTOPILOT_GENERIC,
                                           base, custom, status, 3)

    def _send_all(self, msg: Any) -> None:
        for peer in self.peers:
            peer.link.send(msg)

    def _statustext(self, severity: int, text: str) -> None:
        self._send_all(M.MAVLink_statustext_message(severity, text.encode()[:50], 0, 0))

    def signing_rejects(self) -> dict[str, int]:
        """Packets the links dropped for their signature, by reason, over every link."""
        out = dict.fromkeys(_SIGNING_NAMES, 0)
        for peer in self.peers:
            stats = peer.link.stats()
            for reason in out:
                out[reason] += stats[f"rejected_{reason}"]
        return out

    def _housekeeping(self) -> None:
        """Once a second of sim time: rejection counters when they changed."""
        self._report_signing()
        total = self.counters.rejected_total
        if total == self._reported_rejects:
            return
        self._reported_rejects = total
        parts = [f"{k} {v}" for k, v in self.counters.rejected.items() if v]
        self._statustext(M.MAV_SEVERITY_WARNING, f"Rejected {total} cmds: " + ", ".join(parts))
        ms = self.clock.time_boot_ms
        for reason, count in self.counters.rejected.items():
            if count:
                self._send_all(M.MAVLink_named_value_int_message(ms, _NAMED[reason].encode(),
                                                                 count))

    def _report_signing(self) -> None:
        rejects = self.signing_rejects()
        total = sum(rejects.values())
        if total == self._reported_signing:
            return
        self._reported_signing = total
        parts = [f"{_SIGNING_NAMES[k][4:]} {v}" for k, v in rejects.items()]  # fits 50 chars
        self._statustext(M.MAV_SEVERITY_WARNING, "Signing: dropped " + " ".join(parts))
        ms = self.clock.time_boot_ms
        for reason, count in rejects.items():
            self._send_all(M.MAVLink_named_value_int_message(ms, _SIGNING_NAMES[reason].encode(),
                                                             count))

    # -- incoming ------------------------------------------------------------------------

    def _handle(self, msg: Any, peer: Peer) -> None:
        mtype = msg.get_type()
        if mtype in _ACTUATOR_TYPES:
            self._actuator_message(mtype, msg, peer)
        elif mtype == "COMMAND_LONG":
            self._command(msg, peer, [msg.param1, msg.param2, msg.param3, msg.param4,
                                      msg.param5, msg.param6, msg.param7])
        elif mtype == "COMMAND_INT":
            self._command(msg, peer, [msg.param1, msg.param2, msg.param3, msg.param4,
                                      float(msg.x), float(msg.y), msg.z])
        elif mtype == "TIMESYNC" and msg.tc1 == 0:
            peer.link.send(M.MAVLink_timesync_message(self.clock.time_usec * 1000, msg.ts1))
        elif mtype == "MISSION_REQUEST_LIST" and self._for_us(msg):
            peer.link.send(M.MAVLink_mission_count_message(
                msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type))
        elif mtype == "PARAM_REQUEST_LIST" and self._for_us(msg):
            self._send_params(peer)

    def _handler_error(self, msg: Any, exc: Exception) -> None:
        """A message the handlers could not digest: count it, report each kind once."""
        self.counters.handler_errors += 1
        key = (msg.get_type(), type(exc).__name__)
        if key not in self._error_kinds:
            self._error_kinds.add(key)
            print(f"dualduct sitl: error handling {key[0]}: {exc!r}", file=sys.stderr)

    @staticmethod
    def _for_us(msg: Any) -> bool:
        return msg.target_system in (0, SYSTEM_ID) and msg.target_component in (0, COMPONENT_ID)

    def _send_params(self, peer: Peer) -> None:
        params = (("COM_OF_LOSS_T", self.fs.offboard_loss_timeout_s),
                  ("COM_OBL_RC_ACT", float(FAILSAFE_ACTIONS.index(self.fs.action))),
                  ("SIM_RATE_HZ", float(self.clock.rate_hz)))
        for i, (name, value) in enumerate(params):
            peer.link.send(M.MAVLink_param_value_message(
                name.encode(), value, M.MAV_PARAM_TYPE_REAL32, len(params), i))

    def _actuator_message(self, mtype: str, msg: Any, peer: Peer) -> None:
        if mtype == "SET_ACTUATOR_CONTROL_TARGET":
            if not self._for_us(msg):
                self._reject("target")
                return
            controls = tuple(msg.controls[:N_CONTROLS])
            reason = "group" if msg.group_mlx != 0 else None
            stamp = msg.time_usec
        elif mtype == "HIL_ACTUATOR_CONTROLS":
            controls = tuple(msg.controls[:N_CONTROLS])
            reason = None
            stamp = msg.time_usec
        else:  # RC_CHANNELS_OVERRIDE
            if not self._for_us(msg):
                self._reject("target")
                return
            controls, reason = self._rc_controls(msg)
            stamp = 0
        self._actuator_command(controls, reason, peer, stamp,
                               passthrough=mtype == "RC_CHANNELS_OVERRIDE")

    def _rc_controls(self, msg: Any) -> tuple[tuple[float, ...], str | None]:
        pwm: dict[int, float] = {}
        for ch in range(1, 19):
            v = getattr(msg, f"chan{ch}_raw")
            ignore = (0, 65535) if ch <= 8 else (0, 65534, 65535)
            if v not in ignore:
                pwm[ch] = float(v)
        controls = pwm_to_controls(pwm, self.airframe)
        if controls is None:
            return _CUT, "rc_missing"
        return controls, None

    def _actuator_command(self, controls: tuple[float, ...], reason: str | None,
                          peer: Peer, stamp: int = 0, passthrough: bool = False) -> None:
        """A command addressed to us: validate, maybe obey, and (from the companion, when it
        answers the published state) tick the lockstep clock.

        ``stamp`` is the command's ``time_usec`` (0: unstamped). ``passthrough``: an RC override,
        which drives RCIN-passthrough outputs in any mode once armed, as on ArduPilot; the other
        profiles need OFFBOARD, as on PX4.
        """
        if reason is None:
            if not all(math.isfinite(c) for c in controls):
                reason = "non_finite"
            elif not controls_valid(controls):
                reason = "range"
        if reason is not None:
            self._reject(reason)  # counted whether or not it answers the state
        ticks = self.lockstep and peer.companion and not self._fallback
        if ticks and (self._answered or (stamp and stamp != self._state_usec)):
            self.counters.stale += 1  # a duplicate, or the answer to an older state
            return
        if reason is None:
            self.last_valid = tuple(float(c) for c in controls)
            self.last_valid_step = self.clock.step
            if self.failsafe_active:
                self.failsafe_active = False
                self._statustext(M.MAV_SEVERITY_INFO, "Offboard control regained")
            if passthrough:
                self.rc_override = True
            if self.armed and (self.main_mode == MAIN_OFFBOARD or passthrough):
                self._apply(self.last_valid)
                self.counters.obeyed += 1
            else:
                self.counters.ignored += 1
        resumes = self._fallback and not self._answered and stamp in (0, self._state_usec)
        if self.lockstep and peer.companion and (ticks or resumes):
            self._answered = True
            self._tick()

    def _reject(self, reason: str) -> None:
        self.counters.rejected[reason] += 1

    def _apply(self, controls: tuple[float, ...]) -> None:
        """Set the plant's command from validated normalised controls."""
        self.applied = controls
        self.plant.set_command(denormalize(controls, self.airframe))

    # -- commands ------------------------------------------------------------------------

    def _ack(self, peer: Peer, msg: Any, command: int, result: int) -> None:
        peer.link.send(M.MAVLink_command_ack_message(command, result, 0, 0, msg.get_srcSystem(),
                                                     msg.get_srcComponent()))

    def _command(self, msg: Any, peer: Peer, p: list[float]) -> None:
        cmd = msg.command
        if cmd == M.MAV_CMD_DO_SET_ACTUATOR:
            if not self._for_us(msg):
                self._reject("target")
                return
            reason = None if p[6] == 0 else "index"
            self._actuator_command(from_actuator_set(p[:N_CONTROLS]), reason, peer)
            return  # streamed at the control rate: no COMMAND_ACK, like a setpoint
        if not self._for_us(msg):
            return  # not ours: no ACK (another component may answer)
        if not all(math.isfinite(v) for v in p[:2]) and cmd != M.MAV_CMD_DO_SET_MODE:
            self._ack(peer, msg, cmd, M.MAV_RESULT_DENIED)
            return
        if cmd == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self._set_interval(peer, p[0], p[1])
        elif cmd == M.MAV_CMD_REQUEST_MESSAGE:
            result = self._request_message(peer, p[0])
        elif cmd == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            result = self._request_message(peer, AUTOPILOT_VERSION)
        elif cmd == M.MAV_CMD_COMPONENT_ARM_DISARM:
            result = self._arm_disarm(p[0], p[1])
        elif cmd == M.MAV_CMD_DO_SET_MODE:
            result = self._set_mode(p[0], p[1], p[2])
        else:
            result = M.MAV_RESULT_UNSUPPORTED
        self._ack(peer, msg, cmd, result)
        if peer.one_shot:  # requested messages follow their ACK
            self._publish_one_shots(peer)

    def _publish_one_shots(self, peer: Peer) -> None:
        frozen = self._frozen(peer)
        for mid in peer.one_shot:
            if not (frozen and mid in STATE_IDS):
                peer.link.queue(self._message(mid))
        peer.one_shot.clear()
        peer.link.flush()

    def _set_interval(self, peer: Peer, msg_id: float, interval_us: float) -> int:
        stream = peer.streams.get(int(msg_id)) if float(msg_id).is_integer() else None
        if stream is None:
            return M.MAV_RESULT_DENIED
        if interval_us == -1:
            stream.steps = None
        elif interval_us == 0:
            stream.steps = stream.default_steps
        elif interval_us > 0:
            stream.steps = self.clock.steps(interval_us * 1e-6)
        else:
            return M.MAV_RESULT_DENIED
        stream.schedule(self.clock.step)
        self._refresh_next_pub()
        return M.MAV_RESULT_ACCEPTED

    def _request_message(self, peer: Peer, msg_id: float) -> int:
        mid = int(msg_id) if float(msg_id).is_integer() else -1
        if mid not in peer.streams and mid not in ONE_SHOT_IDS:
            return M.MAV_RESULT_DENIED
        peer.one_shot.append(mid)
        return M.MAV_RESULT_ACCEPTED

    def prearm_failure(self) -> str | None:
        """Why arming would be denied now, or None when every pre-arm check passes."""
        if self.failsafe_active:
            return "failsafe active"
        if not self.plant.on_ground:
            return "vehicle not landed"
        roll, pitch, _ = self.plant.vehicle_state().attitude
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch)))))
        if tilt > self.fs.max_arm_tilt_deg:
            return f"vehicle not level ({tilt:.0f} deg)"
        if self.main_mode == MAIN_OFFBOARD and not self._stream_fresh():
            return "no offboard actuator stream"
        return None

    def _stream_fresh(self) -> bool:
        return (self.last_valid_step is not None
                and self.clock.step - self.last_valid_step < self._timeout_steps)

    def _arm_disarm(self, arm: float, force: float) -> int:
        forced = force == FORCE_MAGIC
        if arm == 1:
            if self.armed:
                return M.MAV_RESULT_ACCEPTED
            reason = None if forced else self.prearm_failure()
            if reason is not None:
                self._statustext(M.MAV_SEVERITY_CRITICAL, f"Arming denied: {reason}")
                return M.MAV_RESULT_DENIED
            self.armed = True
            self._apply(self.last_valid if self.main_mode == MAIN_OFFBOARD else _CUT)
            self._statustext(M.MAV_SEVERITY_INFO, "Armed")
        elif arm == 0:
            if not self.armed:
                return M.MAV_RESULT_ACCEPTED
            if not self.plant.on_ground and not forced:
                self._statustext(M.MAV_SEVERITY_CRITICAL, "Disarming denied: not landed")
                return M.MAV_RESULT_DENIED
            self._disarm("Disarmed")
        else:
            return M.MAV_RESULT_DENIED
        self._send_heartbeat_now()
        return M.MAV_RESULT_ACCEPTED

    def _disarm(self, text: str, severity: int = M.MAV_SEVERITY_INFO) -> None:
        self.armed = False
        self.rc_override = False
        self._apply(_CUT)
        self._statustext(severity, text)

    def _send_heartbeat_now(self) -> None:
        self._send_all(self._heartbeat())

    def _set_mode(self, base: float, main: float, sub: float) -> int:
        if not all(math.isfinite(v) and float(v).is_integer() for v in (base, main, sub)):
            return M.MAV_RESULT_DENIED
        if not int(base) & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return M.MAV_RESULT_UNSUPPORTED
        main_i, sub_i = int(main), int(sub)
        if main_i not in PX4_MAIN_MODES:
            return M.MAV_RESULT_DENIED
        if main_i == MAIN_AUTO:
            sub_i = sub_i or SUB_LOITER
            if sub_i not in PX4_AUTO_SUB_MODES:
                return M.MAV_RESULT_DENIED
        else:
            sub_i = 0
        if main_i == MAIN_OFFBOARD and not self._stream_fresh():
            self._statustext(M.MAV_SEVERITY_CRITICAL,
                             "Offboard denied: no valid actuator stream")
            return M.MAV_RESULT_DENIED
        changed = (main_i, sub_i) != (self.main_mode, self.sub_mode)
        self.main_mode, self.sub_mode = main_i, sub_i
        if changed:
            name = PX4_MAIN_MODES[main_i] + (
                f".{PX4_AUTO_SUB_MODES[sub_i]}" if main_i == MAIN_AUTO else "")
            self._statustext(M.MAV_SEVERITY_INFO, f"Mode {name}")
            if self.armed:
                self._land_thrust = self._hover
                if main_i == MAIN_OFFBOARD:
                    self._apply(self.last_valid)
                elif self.plant.on_ground:
                    self._apply(_CUT)
            self._send_heartbeat_now()
        return M.MAV_RESULT_ACCEPTED

    # -- failsafe and the SITL's own hold/land loop --------------------------------------

    def _failsafe_deadline(self) -> int | None:
        """Offboard loss (PX4 COM_OF_LOSS_T) or RC override timeout (ArduPilot)."""
        driven = self.main_mode == MAIN_OFFBOARD or self.rc_override
        if not (self.armed and driven) or self.failsafe_active:
            return None
        last = self.last_valid_step if self.last_valid_step is not None else 0
        return last + self._timeout_steps

    def _trigger_failsafe(self) -> None:
        self.failsafe_active = True
        self.counters.failsafes += 1
        action = self.fs.action
        if action == "disarm":
            self._disarm("Failsafe: offboard lost, thrust cut, disarmed",
                         M.MAV_SEVERITY_CRITICAL)
        else:
            self._land_thrust = self._hover
            self._statustext(M.MAV_SEVERITY_CRITICAL, f"Failsafe: offboard lost, {action}")
            self._fc_next = self.clock.step
            self._own_control()
        self._send_heartbeat_now()

    def _own_control_active(self) -> bool:
        """The SITL itself drives the outputs: failsafe hold/land, or armed outside OFFBOARD
        without RC overrides."""
        if not self.armed:
            return False
        if self.failsafe_active:
            return self.fs.action != "disarm"
        return self.main_mode != MAIN_OFFBOARD and not self.rc_override and \
            not self.plant.on_ground

    def _own_control(self) -> None:
        """Open-loop level hover trim, or a descent-rate loop that lands and disarms."""
        landing = (self.failsafe_active and self.fs.action == "land") or (
            not self.failsafe_active and self.main_mode == MAIN_AUTO
            and self.sub_mode == SUB_LAND)
        if not landing:
            self._apply((self._hover, self._hover, 0.0, 0.0, 0.0, 0.0))
            return
        if self.plant.on_ground and self.clock.step > 0:
            self._disarm("Landed, disarmed")
            self._send_heartbeat_now()
            return
        vz = self.plant.vehicle_state().velocity[2]
        thrust = self._hover * (1.0 + 2.0 * (vz - self.fs.land_descent_m_s) / 9.8)
        thrust = min(1.0, max(0.0, thrust))
        self._apply((thrust, thrust, 0.0, 0.0, 0.0, 0.0))

    # -- summary -------------------------------------------------------------------------

    def summary(self) -> str:
        """One line: simulation time, packets, rejected commands."""
        p_in = sum(p.link.packets_in for p in self.peers)
        p_out = sum(p.link.packets_out for p in self.peers)
        bad = sum(p.link.bad_data for p in self.peers)
        unknown = sum(p.link.unknown for p in self.peers)
        signing = self.signing_rejects()
        c = self.counters
        parts = ", ".join(f"{k} {v}" for k, v in c.rejected.items() if v) or "none"
        wall = time.monotonic() - self._started_wall
        return (f"sitl: sim {self.clock.seconds:.3f} s in {wall:.1f} s wall, packets in "
                f"{p_in} out {p_out}, bad data {bad}, unknown ids {unknown}, rejected "
                f"{c.rejected_total} ({parts}), signing rejected {sum(signing.values())} ("
                + ", ".join(f"{k} {v}" for k, v in signing.items()) + f"), "
                f"ticks {c.ticks} (stale {c.stale}, resends {c.resends}), failsafes {c.failsafes}"
                + (f", handler errors {c.handler_errors}" if c.handler_errors else ""))
