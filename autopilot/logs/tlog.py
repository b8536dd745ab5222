"""MAVLink ``.tlog`` flight logs (ours, MAVProxy's, QGroundControl's) read into series.

* States: ATTITUDE + LOCAL_POSITION_NED of the system sending most attitude, paired exactly
  as the autopilot pairs them in flight (:class:`~autopilot.link.state_input.StateAssembler`);
  when the streams do not pair up (foreign logs), position is interpolated onto the attitude
  times.
* References: POSITION_TARGET_LOCAL_NED joined with ATTITUDE_TARGET by ``time_boot_ms``, type
  masks honoured.
* Commands: whatever a registered output profile decodes
  (:data:`autopilot.wire.output_profiles.PROFILES`), keyed by the state they answer: the
  ``time_usec`` of SET_ACTUATOR_CONTROL_TARGET, else the control step the sender announced
  last (NAMED_VALUE_FLOAT ``q_norm``), else the latest state.
* NAMED_VALUE_FLOAT series (``rho_hat``, ``q_norm``).
* Servo feedback: the SITL's ACTUATOR_OUTPUT_STATUS (applied controls and actual actuator
  states, :data:`autopilot.wire.protocol.SERVO_FEEDBACK_ACTIVE`) from the state's sender;
  other firmwares' ACTUATOR_OUTPUT_STATUS (their commanded outputs) is not feedback, skipped.
* Control steps (what shadow replay re-runs): the ``q_norm`` marks of our autopilot and every
  state a command answered between the first mark and the last.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.frames import body_rates_to_euler_rates, quaternion_to_euler
from autopilot.link.state_input import StateAssembler
from autopilot.logs.resample import increasing, interpolated_states, rows
from autopilot.logs.series import (
    MIN_STATES,
    CommandSeries,
    FlightData,
    LogError,
    ServoFeedbackSeries,
    StateSeries,
    TargetSeries,
    lacks,
)
from autopilot.logs.tlog_records import scan_tlog
from autopilot.types import VehicleState
from autopilot.vehicle.actuators import N_CONTROLS
from autopilot.vehicle.airframe import Airframe, load_airframe
from autopilot.wire.endpoint import mavlink
from autopilot.wire.output_profiles import PROFILES, OutputProfile, output_profile
from autopilot.wire.protocol import (
    SERVO_FEEDBACK_ACTIVE,
    SERVO_FEEDBACK_ACTUAL,
    SERVO_FEEDBACK_APPLIED,
)

# type_mask bits of POSITION_TARGET_LOCAL_NED and ATTITUDE_TARGET: a set bit means "ignore"
_IGNORE_POSITION = (mavlink.POSITION_TARGET_TYPEMASK_X_IGNORE
                    | mavlink.POSITION_TARGET_TYPEMASK_Y_IGNORE
                    | mavlink.POSITION_TARGET_TYPEMASK_Z_IGNORE)
_IGNORE_VELOCITY = (mavlink.POSITION_TARGET_TYPEMASK_VX_IGNORE
                    | mavlink.POSITION_TARGET_TYPEMASK_VY_IGNORE
                    | mavlink.POSITION_TARGET_TYPEMASK_VZ_IGNORE)
_IGNORE_ACCELERATION = (mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
                        | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
                        | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE)
_IGNORE_YAW = mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
_IGNORE_YAW_RATE = mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
_IGNORE_BODY_RATES = (mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_ROLL_RATE_IGNORE
                      | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_PITCH_RATE_IGNORE
                      | mavlink.ATTITUDE_TARGET_TYPEMASK_BODY_YAW_RATE_IGNORE)
_IGNORE_ATTITUDE = mavlink.ATTITUDE_TARGET_TYPEMASK_ATTITUDE_IGNORE
_ZERO = (0.0, 0.0, 0.0)


class _Streams:
    """What one pass over a tlog's records collects, message by message."""

    def __init__(self, system: int, component: int, airframe: Airframe) -> None:
        self.source = (system, component)
        self.assembler = StateAssembler(system, component)
        self.paired: list[tuple[VehicleState, float, int]] = []  # state, received s, key ms
        self.att_rows: list[tuple] = []  # time_boot_ms, roll, pitch, yaw, p, q, r
        self.pos_rows: list[tuple] = []  # time_boot_ms, x, y, z, vx, vy, vz
        self.pt: dict[int, Any] = {}  # time_boot_ms -> first POSITION_TARGET_LOCAL_NED
        self.at: dict[int, Any] = {}  # time_boot_ms -> first ATTITUDE_TARGET
        self.named: dict[str, list[tuple[int, float]]] = {}
        self.feedback: list[tuple] = []  # time_usec, 6 applied, 6 actual
        self.cmds: dict[int, tuple[tuple, tuple, str, float]] = {}  # key -> wire, ctrl, profile
        self.last_step: dict[tuple[int, int], int] = {}  # sender -> step ms not yet answered
        self.last_state_ms = -1
        profiles = [output_profile(name, airframe) for name in PROFILES]
        self.decoders: dict[str, list[OutputProfile]] = {}  # message type -> its profiles
        for p in profiles:
            self.decoders.setdefault(p.message, []).append(p)

    def add(self, msg: Any) -> None:
        """Take one record (its log time is ``msg._timestamp`` [s], NaN when impossible)."""
        mtype = msg.get_type()
        if mtype in ("ATTITUDE", "LOCAL_POSITION_NED"):
            self._state(msg, mtype)
        elif mtype == "POSITION_TARGET_LOCAL_NED":
            self.pt.setdefault(msg.time_boot_ms, msg)
        elif mtype == "ATTITUDE_TARGET":
            self.at.setdefault(msg.time_boot_ms, msg)
        elif mtype == "NAMED_VALUE_FLOAT":
            name = msg.name.rstrip("\x00") if isinstance(msg.name, str) else str(msg.name)
            self.named.setdefault(name, []).append((msg.time_boot_ms, msg.value))
            if name == "q_norm":
                self.last_step[(msg.get_srcSystem(), msg.get_srcComponent())] = msg.time_boot_ms
        elif mtype == "ACTUATOR_OUTPUT_STATUS":
            if msg.active == SERVO_FEEDBACK_ACTIVE and \
                    (msg.get_srcSystem(), msg.get_srcComponent()) == self.source:
                self.feedback.append((msg.time_usec, *msg.actuator[SERVO_FEEDBACK_APPLIED],
                                      *msg.actuator[SERVO_FEEDBACK_ACTUAL]))
        elif mtype in self.decoders:
            self._command(msg, mtype)

    def _state(self, msg: Any, mtype: str) -> None:
        if (msg.get_srcSystem(), msg.get_srcComponent()) == self.source:
            if mtype == "ATTITUDE":
                self.att_rows.append((msg.time_boot_ms, msg.roll, msg.pitch, msg.yaw,
                                      msg.rollspeed, msg.pitchspeed, msg.yawspeed))
            else:
                self.pos_rows.append((msg.time_boot_ms, msg.x, msg.y, msg.z, msg.vx, msg.vy,
                                      msg.vz))
        state = self.assembler.add(msg)
        if state is not None:
            self.paired.append((state, msg._timestamp, self.assembler.last_time_ms))
            self.last_state_ms = self.assembler.last_time_ms

    def _command(self, msg: Any, mtype: str) -> None:
        decoded = self._decode(msg, mtype)
        if decoded is None:
            return
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if mtype == "SET_ACTUATOR_CONTROL_TARGET" and msg.time_usec > 0:
            key = msg.time_usec // 1000
        else:  # no time on the wire: the step its sender announced last, else latest state
            key = self.last_step.pop(src, self.last_state_ms)
        if key >= 0 and key not in self.cmds:
            self.cmds[key] = (*decoded, msg._timestamp)

    def _decode(self, msg: Any, mtype: str) -> tuple[tuple, tuple, str] | None:
        """(wire values, normalised controls, profile name) of a command message, or None."""
        for profile in self.decoders[mtype]:
            decoded = profile.decode(msg)
            if decoded is not None:
                return (*decoded, profile.name)
        return None

    def states(self) -> tuple[StateSeries, bool]:
        """States as the autopilot assembles them when the streams pair up, else interpolated."""
        paired = self.paired
        if len(paired) >= max(MIN_STATES, 0.5 * min(len(self.att_rows), len(self.pos_rows))):
            s = [p[0] for p in paired]
            return StateSeries(
                np.array([x.t for x in s]), rows([x.position for x in s]),
                rows([x.velocity for x in s]), rows([x.attitude for x in s]),
                rows([x.rates for x in s]), np.array([p[1] for p in paired]),
                np.array([p[2] for p in paired], dtype=np.int64)), True
        att = rows(self.att_rows, 7)
        pos = rows(self.pos_rows, 7)
        att = att[increasing(att[:, 0])]
        pos = pos[increasing(pos[:, 0])]
        return interpolated_states(att[:, 0] / 1000.0, att[:, 1:4], att[:, 4:7],
                                   pos[:, 0] / 1000.0, pos[:, 1:4], pos[:, 4:7]), False

    def commands(self) -> CommandSeries | None:
        """The first command answering each state, in key order."""
        cmds = self.cmds
        if not cmds:
            return None
        keys = np.array(sorted(cmds), dtype=np.int64)
        wire = rows([cmds[k][0] for k in keys], N_CONTROLS)
        ctrl = rows([cmds[k][1] for k in keys], N_CONTROLS)
        return CommandSeries(keys, wire, ctrl, np.array([cmds[k][3] for k in keys]),
                             cmds[int(keys[0])][2])

    def servo_feedback(self) -> ServoFeedbackSeries | None:
        """The feedback samples in time order, finite ones only (None: no sample)."""
        fb = rows(self.feedback, 13)
        fb = fb[np.all(np.isfinite(fb), axis=1)]
        fb = fb[increasing(fb[:, 0])]
        if not len(fb):
            return None
        return ServoFeedbackSeries(fb[:, 0] / 1e6, fb[:, 1:7], fb[:, 7:13])


def _state_source(records: list[tuple[int, Any, bytes]]) -> tuple[int, int]:
    """(system, component) sending most ATTITUDE messages (a GCS log may hold several)."""
    sources = Counter((m.get_srcSystem(), m.get_srcComponent()) for _, m, _ in records
                      if m.get_type() == "ATTITUDE")
    return sources.most_common(1)[0][0] if sources else (1, 1)


def read_tlog(path: Path, airframe: Airframe | None) -> FlightData:
    """Read a tlog (see the module docstring).

    Parameters
    ----------
    path : Path
    airframe : Airframe or None
        Output mapping for RC_CHANNELS_OVERRIDE commands (default airframe if None).

    Returns
    -------
    FlightData

    Raises
    ------
    LogError
        No readable record, no attitude or local position, or the two never overlap.
    """
    records, damage = scan_tlog(path)
    if not records:
        raise LogError(f"{path}: no readable MAVLink records in {path.stat().st_size} bytes "
                       "(not a tlog, or damaged beyond reading)")
    counts = Counter(m.get_type() for _, m, _ in records)
    present = ("ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT")
    if not counts.get("ATTITUDE"):
        raise lacks(path, "attitude: no ATTITUDE messages", counts, present, damage)
    if not counts.get("LOCAL_POSITION_NED"):
        raise lacks(path, "local position: no LOCAL_POSITION_NED messages", counts, present,
                    damage)
    if airframe is None:
        airframe = load_airframe("default")
    streams = _Streams(*_state_source(records), airframe)
    for _, msg, _ in records:
        streams.add(msg)
    states, is_paired = streams.states()
    if len(states) == 0:
        raise LogError(f"{path}: lacks states: ATTITUDE and LOCAL_POSITION_NED never overlap "
                       "in time")
    commands = streams.commands()
    return FlightData(
        path, "tlog", states, is_paired, _targets(streams.pt, streams.at), commands,
        {k: (np.array([r[0] for r in v], dtype=np.int64), np.array([r[1] for r in v]))
         for k, v in streams.named.items()},
        _control_steps(streams.named.get("q_norm"), commands),
        [(s, raw) for s, _, raw in records], dict(counts), damage,
        {"attitude": "ATTITUDE", "position": "LOCAL_POSITION_NED", "rates": "ATTITUDE"},
        streams.servo_feedback())


def _control_steps(marks: list[tuple[int, float]] | None,
                   commands: CommandSeries | None) -> np.ndarray | None:
    """time_boot_ms of our autopilot's control steps: its ``q_norm`` marks and, from the first
    mark to the last, every state a command answered (the flight controller's log receives the
    marks rate-limited, at the reference wire rate, but every command)."""
    if not marks:
        return None
    keys = {r[0] for r in marks}
    if commands is not None:
        first, last = min(keys), max(keys)
        keys.update(int(k) for k in commands.key if first <= k <= last)
    return np.array(sorted(keys), dtype=np.int64)


def _targets(pt: dict[int, Any], at: dict[int, Any]) -> TargetSeries | None:
    """Join POSITION_TARGET_LOCAL_NED and ATTITUDE_TARGET (type masks honoured)."""
    if not pt and not at:
        return None
    keys = sorted(set(pt) | set(at))
    pos, vel, acc, att, rate = [], [], [], [], []
    last_pos = last_att = None
    for k in keys:
        p, a = pt.get(k), at.get(k)
        yaw, yaw_rate = None, 0.0
        if p is not None:
            mask = p.type_mask
            if not mask & _IGNORE_POSITION:
                last_pos = (p.x, p.y, p.z)
            vel.append(_ZERO if mask & _IGNORE_VELOCITY else (p.vx, p.vy, p.vz))
            acc.append(_ZERO if mask & _IGNORE_ACCELERATION else (p.afx, p.afy, p.afz))
            yaw = None if mask & _IGNORE_YAW else p.yaw
            yaw_rate = 0.0 if mask & _IGNORE_YAW_RATE else p.yaw_rate
        else:
            vel.append(_ZERO)
            acc.append(_ZERO)
        pos.append(last_pos)
        if a is not None and not a.type_mask & _IGNORE_ATTITUDE:
            euler = quaternion_to_euler(tuple(a.q))
            body = _ZERO if a.type_mask & _IGNORE_BODY_RATES else (
                a.body_roll_rate, a.body_pitch_rate, a.body_yaw_rate)
            last_att = euler
            att.append(euler)
            rate.append(body_rates_to_euler_rates(euler, body))
        else:
            base = last_att if last_att is not None else _ZERO
            att.append((base[0], base[1], yaw if yaw is not None else base[2]))
            rate.append((0.0, 0.0, yaw_rate))
    first_pos = next((p for p in pos if p is not None), None)
    if first_pos is None:
        return None  # attitude-only targets cannot be tracked in position
    pos = [p if p is not None else first_pos for p in pos]
    t = np.array(keys, dtype=float) / 1000.0
    rate_arr = rows(rate)
    acc_att = np.gradient(rate_arr, t, axis=0) if len(t) > 1 else np.zeros_like(rate_arr)
    return TargetSeries(t, np.array(keys, dtype=np.int64), rows(pos), rows(vel), rows(acc),
                        rows(att), rate_arr, acc_att)
