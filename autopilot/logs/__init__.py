"""Flight logs read into plain time series (SPEC section 8).

Formats, by what the file holds (not its name):

* MAVLink ``.tlog`` (ours, MAVProxy's, QGroundControl's): records of an 8-byte big-endian
  microsecond timestamp and one raw packet, decoded by pymavlink (ardupilotmega dialect, a
  superset of common, so ArduPilot's own messages are checked too). State from ATTITUDE +
  LOCAL_POSITION_NED, reference from POSITION_TARGET_LOCAL_NED + ATTITUDE_TARGET, actuator
  commands from SET_ACTUATOR_CONTROL_TARGET, COMMAND_LONG DO_SET_ACTUATOR or
  RC_CHANNELS_OVERRIDE, NAMED_VALUE_FLOAT series (``rho_hat``, ``q_norm``).
* ArduPilot DataFlash ``.bin`` (pymavlink ``DFReader``): ATT (degrees), position from
  XKF1/NKF1 (PN, PE, PD, VN, VE, VD) or else POS (latitude, longitude, altitude about the first
  fix), body rates from IMU.
* PX4 ULog ``.ulg`` (``pyulog``): vehicle_attitude (quaternion, FRD body to NED),
  vehicle_local_position (x, y, z, vx, vy, vz), body rates from vehicle_angular_velocity.

Damage is read around, never fatal: a tlog cut inside a packet keeps every whole record before
the cut; garbage spliced into a tlog is skipped up to the next record that decodes (CRC checked
by pymavlink, timestamp consistent with its neighbours) and counted in :class:`Damage`. A log
that lacks what replay and reports need raises :class:`LogError` naming what is missing.
"""

from __future__ import annotations

import contextlib
import gc
import io
import math
import struct
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.frames import (
    body_rates_to_euler_rates,
    euler_rates_to_body_rates,
    quaternion_to_euler,
    wrap_angle,
)
from autopilot.link.state_input import StateAssembler
from autopilot.types import Reference, VehicleState
from autopilot.vehicle.actuators import N_CONTROLS, from_actuator_set, pwm_to_controls
from autopilot.vehicle.airframe import Airframe

_STAMP = struct.Struct(">Q")
_MAGIC_V1, _MAGIC_V2 = 0xFE, 0xFD
_MAX_STAMP_STEP_US = 86_400 * 10**6  # neighbouring tlog records lie within a day of each other
_DO_SET_ACTUATOR = 187
_EARTH_RADIUS_M = 6_378_137.0  # WGS-84 equatorial radius, flat-earth local tangent plane
MIN_STATES = 10  # fewer states than this cannot be replayed or reported


class LogError(ValueError):
    """A log that cannot be read or lacks what is needed (one-line message)."""


@dataclass
class Damage:
    """What was read around in a damaged log."""

    skipped_bytes: int = 0  # garbage or broken records between good records
    skipped_regions: int = 0  # places where bytes were skipped
    truncated_bytes: int = 0  # incomplete record at the end of the file
    notes: list[str] = field(default_factory=list)  # reader messages (DFReader, pyulog)

    @property
    def damaged(self) -> bool:
        return bool(self.skipped_bytes or self.truncated_bytes or self.notes)

    def as_dict(self) -> dict[str, Any]:
        return {"damaged": self.damaged, "skipped_bytes": self.skipped_bytes,
                "skipped_regions": self.skipped_regions, "truncated_bytes": self.truncated_bytes,
                "notes": self.notes[:5]}

    def describe(self) -> str:
        """One line for humans ('' for an intact log)."""
        parts = []
        if self.skipped_bytes:
            parts.append(f"skipped {self.skipped_bytes} bad bytes in {self.skipped_regions} "
                         f"place{'s' if self.skipped_regions != 1 else ''}")
        if self.truncated_bytes:
            parts.append(f"{self.truncated_bytes} bytes of an incomplete record at the end")
        parts += self.notes[:2]
        return "; ".join(parts)


@dataclass
class StateSeries:
    """Measured states in time order (NED, FRD body rates)."""

    t: np.ndarray  # s, vehicle time (time_boot_ms, TimeUS, ULog timestamp)
    position: np.ndarray  # (N, 3) m NED
    velocity: np.ndarray  # (N, 3) m/s NED
    attitude: np.ndarray  # (N, 3) rad roll, pitch, yaw
    rates: np.ndarray  # (N, 3) rad/s body p, q, r
    received: np.ndarray  # s, log record time of the message completing each state (NaN: none)
    key: np.ndarray  # int, time_boot_ms for tlogs (matches targets and commands), else -1

    def __len__(self) -> int:
        return len(self.t)

    def state(self, i: int) -> VehicleState:
        """State ``i`` as the controller takes it."""
        return VehicleState(float(self.t[i]), _vec(self.position[i]), _vec(self.velocity[i]),
                            _vec(self.attitude[i]), _vec(self.rates[i]))


@dataclass
class TargetSeries:
    """Logged references: POSITION_TARGET_LOCAL_NED joined with ATTITUDE_TARGET by time."""

    t: np.ndarray  # s
    key: np.ndarray  # time_boot_ms
    position: np.ndarray  # (N, 3) m NED
    velocity: np.ndarray
    acceleration: np.ndarray
    attitude: np.ndarray  # (N, 3) rad
    attitude_rate: np.ndarray  # (N, 3) rad/s Euler-angle rates
    attitude_acc: np.ndarray  # (N, 3) rad/s^2, differentiated (not on the wire)

    def __len__(self) -> int:
        return len(self.t)

    def reference(self, i: int) -> Reference:
        return Reference(_vec(self.position[i]), _vec(self.velocity[i]),
                         _vec(self.acceleration[i]), _vec(self.attitude[i]),
                         _vec(self.attitude_rate[i]), _vec(self.attitude_acc[i]))


@dataclass
class CommandSeries:
    """Logged actuator commands, the first one answering each state."""

    key: np.ndarray  # time_boot_ms of the state answered
    wire: np.ndarray  # (N, 6) values as on the wire (controls, DO_SET_ACTUATOR -1..1, or PWM)
    controls: np.ndarray  # (N, 6) normalised [T1, T2, alpha1, alpha2, beta1, beta2]
    sent: np.ndarray  # s, log record time
    profile: str  # output profile of the messages (autopilot.outputs.PROFILES)

    def __len__(self) -> int:
        return len(self.key)


@dataclass
class FlightData:
    """Everything replay and reports use from one log."""

    path: Path
    kind: str  # "tlog", "dataflash", "ulog"
    states: StateSeries
    paired: bool  # states are exact ATTITUDE + LOCAL_POSITION_NED pairs (as we fly on them)
    targets: TargetSeries | None
    commands: CommandSeries | None
    named: dict[str, tuple[np.ndarray, np.ndarray]]  # NAMED_VALUE_FLOAT: key ms, value
    step_keys: np.ndarray | None  # time_boot_ms of our autopilot's control steps (q_norm)
    records: list[tuple[int, bytes]]  # tlog: (timestamp us, raw packet) in file order
    counts: dict[str, int]  # messages by type
    damage: Damage

    @property
    def duration(self) -> float:
        """Span of the state stream [s]."""
        return float(self.states.t[-1] - self.states.t[0]) if len(self.states) else 0.0

    def summary(self) -> dict[str, Any]:
        """Plain facts about the log for JSON output."""
        return {"path": str(self.path), "format": self.kind, "states": len(self.states),
                "paired_states": self.paired, "duration_s": self.duration,
                "targets": len(self.targets) if self.targets is not None else 0,
                "commands": len(self.commands) if self.commands is not None else 0,
                "command_profile": self.commands.profile if self.commands is not None else None,
                "records": len(self.records) or sum(self.counts.values()),
                "damage": self.damage.as_dict()}


def _vec(a: np.ndarray) -> tuple[float, float, float]:
    return (float(a[0]), float(a[1]), float(a[2]))


def _rows(values: list, width: int = 3) -> np.ndarray:
    return np.asarray(values, dtype=float).reshape(-1, width)


# -- format detection --------------------------------------------------------------------------

def log_format(path: str | Path) -> tuple[Path, str]:
    """The path and its log format (from its first bytes); LogError when unreadable or empty."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            head = f.read(16)
    except OSError as exc:
        raise LogError(f"{path}: cannot read log ({exc.strerror})") from None
    if not head:
        raise LogError(f"{path}: empty file")
    return path, detect_format(path, head)


def detect_format(path: Path, head: bytes) -> str:
    """``tlog``, ``dataflash`` or ``ulog`` from the first bytes (the suffix only breaks ties)."""
    if head.startswith(b"ULog\x01\x12\x35"):
        return "ulog"
    if len(head) >= 3 and head[0] == 0xA3 and head[1] == 0x95:
        return "dataflash"
    if len(head) > 8 and head[8] in (_MAGIC_V1, _MAGIC_V2):
        return "tlog"
    suffix = path.suffix.lower()
    if suffix == ".ulg":
        return "ulog"
    if suffix in (".bin", ".log"):
        return "dataflash"
    if suffix == ".tlog":
        return "tlog"
    raise LogError(f"{path}: not a MAVLink .tlog, DataFlash .bin or ULog .ulg file")


def read_log(path: str | Path, airframe: Airframe | None = None) -> FlightData:
    """Read a flight log.

    Parameters
    ----------
    path : str or Path
        ``.tlog``, ArduPilot ``.bin`` or PX4 ``.ulg`` (detected from the content).
    airframe : Airframe, optional
        Output mapping for logged RC_CHANNELS_OVERRIDE commands (default airframe if omitted).

    Returns
    -------
    FlightData

    Raises
    ------
    LogError
        Unreadable, unknown format, or lacking attitude, position or enough states.
    """
    path, kind = log_format(path)
    with _gc_paused():
        if kind == "tlog":
            data = _read_tlog(path, airframe)
        elif kind == "dataflash":
            data = _read_dataflash(path)
        else:
            data = _read_ulog(path)
    if len(data.states) < MIN_STATES:
        raise LogError(f"{path}: too short: {len(data.states)} states with both attitude and "
                       f"position (at least {MIN_STATES} needed)")
    return data


@contextlib.contextmanager
def _gc_paused() -> Any:
    """Pause the cyclic garbage collector: reading creates ~10^5 live objects and no cycles,
    and repeated collections over them would triple the reading time."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _missing(path: Path, what: str, counts: Counter, present: tuple[str, ...],
             damage: Damage) -> LogError:
    have = [f"{k} {counts[k]}" for k in present if counts.get(k)]
    extra = f" (it has {', '.join(have)})" if have else ""
    dmg = f"; {damage.describe()}" if damage.damaged else ""
    return LogError(f"{path}: lacks {what}{extra}{dmg}")


# -- MAVLink tlog ------------------------------------------------------------------------------

def _parser() -> Any:
    from pymavlink.dialects.v20 import ardupilotmega

    mav = ardupilotmega.MAVLink(None)
    mav.robust_parsing = True
    return mav


def _packet_length(data: bytes, start: int) -> int:
    """Length of the packet whose magic byte is at ``start`` (from its header), 0 if none."""
    if start + 3 > len(data):
        return 0
    magic = data[start]
    if magic == _MAGIC_V2:
        return 12 + data[start + 1] + (13 if data[start + 2] & 0x01 else 0)
    if magic == _MAGIC_V1:
        return 8 + data[start + 1]
    return 0


def _record_at(data: bytes, pos: int, mav: Any, prev_stamp: int | None,
               strict: bool) -> tuple[int, Any, int] | None:
    """Decode the record at ``pos``: (timestamp us, message, record length) or None.

    ``strict`` (resynchronising): the message must be of a known type, so pymavlink checks its
    CRC; otherwise unknown message ids are kept as they are.
    """
    length = _packet_length(data, pos + 8)
    if not length or pos + 8 + length > len(data):
        return None
    stamp = _STAMP.unpack_from(data, pos)[0]
    if prev_stamp is not None and abs(stamp - prev_stamp) > _MAX_STAMP_STEP_US:
        return None
    try:
        msg = mav.decode(bytearray(data[pos + 8:pos + 8 + length]))
    except Exception:  # noqa: BLE001 - pymavlink raises MAVError, struct.error, ...: bad record
        return None
    if msg.get_type().startswith("UNKNOWN"):
        # an id this dialect lacks: no CRC to check, so the next record must line up
        nxt = pos + 8 + length
        if strict or (nxt < len(data) and not _plausible_start(data, nxt, stamp)):
            return None
    return stamp, msg, 8 + length


def _plausible_start(data: bytes, pos: int, prev_stamp: int) -> bool:
    """A record could start at ``pos``: a magic byte after a timestamp near the previous one."""
    if pos + 9 > len(data) or data[pos + 8] not in (_MAGIC_V1, _MAGIC_V2):
        return False
    return abs(_STAMP.unpack_from(data, pos)[0] - prev_stamp) <= _MAX_STAMP_STEP_US


def _next_record(data: bytes, pos: int, mav: Any, prev_stamp: int | None) -> int:
    """Offset of the next record after ``pos`` that decodes, or ``len(data)``."""
    n = len(data)
    cand = pos + 1
    while cand + 8 < n:
        a = data.find(b"\xfd", cand + 8)
        b = data.find(b"\xfe", cand + 8)
        hits = [h for h in (a, b) if h >= 0]
        if not hits:
            return n
        cand = min(hits) - 8
        if _record_at(data, cand, mav, prev_stamp, strict=True) is not None:
            return cand
        cand += 1
    return n


def scan_tlog(path: str | Path) -> tuple[list[tuple[int, Any, bytes]], Damage]:
    """Every readable record of a tlog: (timestamp us, message, raw packet), and the damage.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    records : list of (int, MAVLink_message, bytes)
    damage : Damage
    """
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise LogError(f"{path}: cannot read log ({exc.strerror})") from None
    mav = _parser()
    damage = Damage()
    out: list[tuple[int, Any, bytes]] = []
    pos, n, prev = 0, len(data), None
    while pos < n:
        rec = _record_at(data, pos, mav, prev, strict=False)
        if rec is None:
            nxt = _next_record(data, pos, mav, prev)
            if nxt >= n:  # nothing readable follows: an incomplete last record
                damage.truncated_bytes = n - pos
                break
            damage.skipped_bytes += nxt - pos
            damage.skipped_regions += 1
            pos = nxt
            continue
        stamp, msg, length = rec
        msg._timestamp = stamp * 1e-6
        out.append((stamp, msg, data[pos + 8:pos + length]))
        prev = stamp
        pos += length
    return out, damage


def read_packets(path: str | Path) -> tuple[list[tuple[int, bytes]], Damage]:
    """A tlog's raw packets with their timestamps [us] (for re-publishing), and the damage.

    Raises
    ------
    LogError
        Not a tlog, or no readable record.
    """
    path, kind = log_format(path)
    if kind != "tlog":
        raise LogError(f"{path}: re-publishing needs MAVLink packets; a {kind} log holds none "
                       "(use a .tlog)")
    with _gc_paused():
        records, damage = scan_tlog(path)
    if not records:
        raise LogError(f"{path}: no readable MAVLink records in {path.stat().st_size} bytes")
    return [(stamp, raw) for stamp, _, raw in records], damage


def _state_source(records: list[tuple[int, Any, bytes]]) -> tuple[int, int]:
    """(system, component) sending most ATTITUDE messages (a GCS log may hold several)."""
    sources = Counter((m.get_srcSystem(), m.get_srcComponent()) for _, m, _ in records
                      if m.get_type() == "ATTITUDE")
    return sources.most_common(1)[0][0] if sources else (1, 1)


def _read_tlog(path: Path, airframe: Airframe | None) -> FlightData:
    records, damage = scan_tlog(path)
    if not records:
        raise LogError(f"{path}: no readable MAVLink records in {path.stat().st_size} bytes "
                       "(not a tlog, or damaged beyond reading)")
    counts = Counter(m.get_type() for _, m, _ in records)
    present = ("ATTITUDE", "ATTITUDE_QUATERNION", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT")
    if not counts.get("ATTITUDE"):
        raise _missing(path, "attitude: no ATTITUDE messages", counts, present, damage)
    if not counts.get("LOCAL_POSITION_NED"):
        raise _missing(path, "local position: no LOCAL_POSITION_NED messages", counts, present,
                       damage)
    system, component = _state_source(records)
    assembler = StateAssembler(system, component)
    paired: list[tuple[VehicleState, float, int]] = []
    att_rows: list[tuple] = []
    pos_rows: list[tuple] = []
    pt: dict[int, Any] = {}
    at: dict[int, Any] = {}
    named: dict[str, list[tuple[int, float]]] = {}
    cmds: dict[int, tuple[tuple[float, ...], float, str]] = {}
    last_step: dict[tuple[int, int], int] = {}  # sender -> latest step ms not yet answered
    last_state_ms = -1
    for stamp, msg, _ in records:
        mtype = msg.get_type()
        if mtype in ("ATTITUDE", "LOCAL_POSITION_NED"):
            src = (msg.get_srcSystem(), msg.get_srcComponent())
            if src == (system, component):
                if mtype == "ATTITUDE":
                    att_rows.append((msg.time_boot_ms, msg.roll, msg.pitch, msg.yaw,
                                     msg.rollspeed, msg.pitchspeed, msg.yawspeed))
                else:
                    pos_rows.append((msg.time_boot_ms, msg.x, msg.y, msg.z, msg.vx, msg.vy,
                                     msg.vz))
            state = assembler.add(msg)
            if state is not None:
                paired.append((state, stamp * 1e-6, assembler.last_time_ms))
                last_state_ms = assembler.last_time_ms
        elif mtype == "POSITION_TARGET_LOCAL_NED":
            pt.setdefault(msg.time_boot_ms, msg)
        elif mtype == "ATTITUDE_TARGET":
            at.setdefault(msg.time_boot_ms, msg)
        elif mtype == "NAMED_VALUE_FLOAT":
            name = msg.name.rstrip("\x00") if isinstance(msg.name, str) else str(msg.name)
            named.setdefault(name, []).append((msg.time_boot_ms, msg.value))
            if name == "q_norm":
                last_step[(msg.get_srcSystem(), msg.get_srcComponent())] = msg.time_boot_ms
        else:
            cmd = _command(msg, airframe)
            if cmd is None:
                continue
            src = (msg.get_srcSystem(), msg.get_srcComponent())
            if mtype == "SET_ACTUATOR_CONTROL_TARGET" and msg.time_usec > 0:
                key = msg.time_usec // 1000
            else:  # no time on the wire: the step its sender announced last, else latest state
                key = last_step.pop(src, last_state_ms)
            if key >= 0 and key not in cmds:
                cmds[key] = (*cmd, stamp * 1e-6)
    states, is_paired = _tlog_states(paired, att_rows, pos_rows)
    if len(states) == 0:
        raise LogError(f"{path}: lacks states: ATTITUDE and LOCAL_POSITION_NED never overlap "
                       "in time")
    commands = None
    if cmds:
        keys = np.array(sorted(cmds), dtype=np.int64)
        wire = _rows([cmds[k][0] for k in keys], N_CONTROLS)
        ctrl = _rows([cmds[k][1] for k in keys], N_CONTROLS)
        commands = CommandSeries(keys, wire, ctrl, np.array([cmds[k][3] for k in keys]),
                                 cmds[int(keys[0])][2])
    steps = named.get("q_norm")
    return FlightData(
        path, "tlog", states, is_paired, _targets(pt, at), commands,
        {k: (np.array([r[0] for r in v], dtype=np.int64), np.array([r[1] for r in v]))
         for k, v in named.items()},
        np.array(sorted({r[0] for r in steps}), dtype=np.int64) if steps else None,
        [(s, raw) for s, _, raw in records], dict(counts), damage)


def _command(msg: Any, airframe: Airframe | None) -> tuple[tuple, tuple, str] | None:
    """(wire values, normalised controls, profile) of an actuator command message, or None."""
    mtype = msg.get_type()
    if mtype == "SET_ACTUATOR_CONTROL_TARGET" and msg.group_mlx == 0:
        wire = tuple(float(x) for x in msg.controls[:N_CONTROLS])
        return wire, wire, "actuator-target"
    if mtype == "COMMAND_LONG" and msg.command == _DO_SET_ACTUATOR:
        wire = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6)
        return wire, from_actuator_set(wire), "px4-actuator-set"
    if mtype == "RC_CHANNELS_OVERRIDE":
        if airframe is None:
            from autopilot.vehicle.airframe import load_airframe

            airframe = load_airframe("default")
        pwm = {ch: getattr(msg, f"chan{ch}_raw") for ch in range(1, 19)}
        mapped = [ch.channel for ch in airframe.outputs]
        wire = tuple(float(pwm[ch]) for ch in mapped)
        controls = pwm_to_controls({ch: pwm[ch] for ch in mapped}, airframe)
        return (wire, controls, "ardupilot-rc-override") if controls is not None else None
    return None


def _tlog_states(paired: list[tuple[VehicleState, float, int]], att_rows: list[tuple],
                 pos_rows: list[tuple]) -> tuple[StateSeries, bool]:
    """States as the autopilot assembles them when the streams pair up, else interpolated."""
    if len(paired) >= max(MIN_STATES, 0.5 * min(len(att_rows), len(pos_rows))):
        s = [p[0] for p in paired]
        return StateSeries(
            np.array([x.t for x in s]), _rows([x.position for x in s]),
            _rows([x.velocity for x in s]), _rows([x.attitude for x in s]),
            _rows([x.rates for x in s]), np.array([p[1] for p in paired]),
            np.array([p[2] for p in paired], dtype=np.int64)), True
    att = _rows(att_rows, 7)
    pos = _rows(pos_rows, 7)
    att = att[_increasing(att[:, 0])]
    pos = pos[_increasing(pos[:, 0])]
    return _interpolated(att[:, 0] / 1000.0, att[:, 1:4], att[:, 4:7], pos[:, 0] / 1000.0,
                         pos[:, 1:4], pos[:, 4:7]), False


def _increasing(t: np.ndarray) -> np.ndarray:
    """Mask keeping samples whose time is later than every earlier one (drops resets/dupes)."""
    if len(t) == 0:
        return np.zeros(0, dtype=bool)
    prior = np.maximum.accumulate(np.concatenate(([-np.inf], t[:-1])))
    return t > prior


def _interpolated(t_att: np.ndarray, attitude: np.ndarray, rates: np.ndarray | None,
                  t_pos: np.ndarray, position: np.ndarray, velocity: np.ndarray) -> StateSeries:
    """States at the attitude times inside the position span, position interpolated."""
    ok = np.isfinite(attitude).all(axis=1) & np.isfinite(t_att)
    if rates is not None:
        ok &= np.isfinite(rates).all(axis=1)
        rates = rates[ok]
    t_att, attitude = t_att[ok], attitude[ok]
    good = np.isfinite(position).all(axis=1) & np.isfinite(velocity).all(axis=1)
    t_pos, position, velocity = t_pos[good], position[good], velocity[good]
    sel = (t_att >= t_pos[0]) & (t_att <= t_pos[-1]) if len(t_pos) else np.zeros(0, bool)
    t = t_att[sel]
    att = attitude[sel]
    if rates is None:
        rates = _body_rates_from_euler(t, att)
    else:
        rates = rates[sel]

    def interp(v: np.ndarray) -> np.ndarray:
        return np.column_stack([np.interp(t, t_pos, v[:, i]) for i in range(3)])

    n = len(t)
    return StateSeries(t, interp(position), interp(velocity), att, rates,
                       np.full(n, np.nan), np.full(n, -1, dtype=np.int64))


def _body_rates_from_euler(t: np.ndarray, att: np.ndarray) -> np.ndarray:
    """Body rates from differentiated Euler angles (logs without rate data)."""
    if len(t) < 2:
        return np.zeros((len(t), 3))
    unwrapped = np.unwrap(att, axis=0)
    d = np.gradient(unwrapped, t, axis=0)
    return _rows([euler_rates_to_body_rates(_vec(a), _vec(r)) for a, r in zip(att, d,
                                                                             strict=True)])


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
            if not mask & 0b111:
                last_pos = (p.x, p.y, p.z)
            vel.append((0.0, 0.0, 0.0) if mask & 0b111000 else (p.vx, p.vy, p.vz))
            acc.append((0.0, 0.0, 0.0) if mask & 0b111000000 else (p.afx, p.afy, p.afz))
            yaw = None if mask & 0x400 else p.yaw
            yaw_rate = 0.0 if mask & 0x800 else p.yaw_rate
        else:
            vel.append((0.0, 0.0, 0.0))
            acc.append((0.0, 0.0, 0.0))
        pos.append(last_pos)
        if a is not None and not a.type_mask & 0x80:
            euler = quaternion_to_euler(tuple(a.q))
            body = (0.0, 0.0, 0.0) if a.type_mask & 0b111 else (
                a.body_roll_rate, a.body_pitch_rate, a.body_yaw_rate)
            last_att = euler
            att.append(euler)
            rate.append(body_rates_to_euler_rates(euler, body))
        else:
            base = last_att if last_att is not None else (0.0, 0.0, 0.0)
            att.append((base[0], base[1], yaw if yaw is not None else base[2]))
            rate.append((0.0, 0.0, yaw_rate))
    first_pos = next((p for p in pos if p is not None), None)
    if first_pos is None:
        return None  # attitude-only targets cannot be tracked in position
    pos = [p if p is not None else first_pos for p in pos]
    t = np.array(keys, dtype=float) / 1000.0
    rate_arr = _rows(rate)
    acc_att = np.gradient(rate_arr, t, axis=0) if len(t) > 1 else np.zeros_like(rate_arr)
    return TargetSeries(t, np.array(keys, dtype=np.int64), _rows(pos), _rows(vel), _rows(acc),
                        _rows(att), rate_arr, acc_att)


# -- ArduPilot DataFlash -----------------------------------------------------------------------

def _read_dataflash(path: Path) -> FlightData:
    from pymavlink import DFReader

    sink = io.StringIO()
    damage = Damage()
    counts: Counter[str] = Counter()
    att, imu, ekf, pos_msgs = [], [], [], []
    consumed = 0
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        try:
            reader = DFReader.DFReader_binary(str(path), zero_time_base=False)
        except Exception as exc:  # noqa: BLE001 - DFReader raises anything on a broken header
            raise LogError(f"{path}: not a readable DataFlash log ({exc})") from None
        ekf_name = None
        while True:
            try:
                m = reader.recv_msg()
            except Exception:  # noqa: BLE001 - a broken message mid-file: stop reading there
                damage.notes.append(f"reading stopped at byte {reader.offset}")
                break
            if m is None:
                break
            mtype = m.get_type()
            counts[mtype] += 1
            consumed += m.fmt.len
            if mtype == "ATT":
                att.append((m.TimeUS, m.Roll, m.Pitch, m.Yaw))
            elif mtype == "IMU" and getattr(m, "I", 0) == 0:
                imu.append((m.TimeUS, m.GyrX, m.GyrY, m.GyrZ))
            elif mtype in ("XKF1", "NKF1") and getattr(m, "C", 0) == 0:
                ekf_name = ekf_name or mtype
                if mtype == ekf_name:
                    ekf.append((m.TimeUS, m.PN, m.PE, m.PD, m.VN, m.VE, m.VD))
            elif mtype == "POS":
                pos_msgs.append((m.TimeUS, m.Lat, m.Lng, m.Alt))
        end = reader.offset
        size = reader.data_len
    skipped = max(0, min(end, size) - consumed)
    if skipped:
        damage.skipped_bytes = skipped
        damage.skipped_regions = sum(1 for line in sink.getvalue().splitlines()
                                     if line.startswith("Skipped")) or 1
    if size - end > 0:
        damage.truncated_bytes = size - end
    present = ("ATT", "XKF1", "NKF1", "POS")
    if not att:
        raise _missing(path, "attitude: no ATT messages", counts, present, damage)
    a = _rows(att, 4)
    a = a[_increasing(a[:, 0])]
    t_att = a[:, 0] * 1e-6
    euler = np.column_stack([np.radians(a[:, 1]), np.radians(a[:, 2]),
                             [wrap_angle(math.radians(y)) for y in a[:, 3]]])
    rates = None
    if len(imu) >= 2:
        g = _rows(imu, 4)
        g = g[_increasing(g[:, 0])]
        rates = np.column_stack([np.interp(t_att, g[:, 0] * 1e-6, g[:, i]) for i in (1, 2, 3)])
    if ekf:
        e = _rows(ekf, 7)
        e = e[_increasing(e[:, 0])]
        t_pos, position, velocity = e[:, 0] * 1e-6, e[:, 1:4], e[:, 4:7]
    elif pos_msgs:
        p = _rows(pos_msgs, 4)
        p = p[_increasing(p[:, 0])]
        t_pos = p[:, 0] * 1e-6
        position = geodetic_to_local_ned(p[:, 1], p[:, 2], p[:, 3])
        velocity = np.gradient(position, t_pos, axis=0) if len(t_pos) > 1 else \
            np.zeros_like(position)
    else:
        raise _missing(path, "position: no XKF1, NKF1 or POS messages", counts, present, damage)
    states = _interpolated(t_att, euler, rates, t_pos, position, velocity)
    return FlightData(path, "dataflash", states, False, None, None, {}, None, [], dict(counts),
                      damage)


def geodetic_to_local_ned(lat_deg: np.ndarray, lon_deg: np.ndarray,
                          alt_m: np.ndarray) -> np.ndarray:
    """Flat-earth local NED [m] about the first fix (fine over a flight's few kilometres)."""
    lat0, lon0, alt0 = math.radians(lat_deg[0]), math.radians(lon_deg[0]), alt_m[0]
    north = (np.radians(lat_deg) - lat0) * _EARTH_RADIUS_M
    east = (np.radians(lon_deg) - lon0) * _EARTH_RADIUS_M * math.cos(lat0)
    return np.column_stack([north, east, -(np.asarray(alt_m) - alt0)])


# -- PX4 ULog ----------------------------------------------------------------------------------

def _read_ulog(path: Path) -> FlightData:
    from pyulog import ULog

    sink = io.StringIO()
    topics = ["vehicle_attitude", "vehicle_local_position", "vehicle_angular_velocity"]
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        try:
            ulog = ULog(str(path), topics)
        except Exception as exc:  # noqa: BLE001 - pyulog raises anything on a broken file
            raise LogError(f"{path}: not a readable ULog file ({exc})") from None
    damage = Damage()
    if ulog.file_corruption:
        damage.notes.append("pyulog detected file corruption and read around it")
    data = {d.name: d.data for d in ulog.data_list if d.multi_id == 0}
    counts = {k: len(v["timestamp"]) for k, v in data.items()}
    present = tuple(topics[:2])
    if "vehicle_attitude" not in data:
        raise _missing(path, "attitude: no vehicle_attitude topic", Counter(counts), present,
                       damage)
    if "vehicle_local_position" not in data:
        raise _missing(path, "local position: no vehicle_local_position topic", Counter(counts),
                       present, damage)
    va = data["vehicle_attitude"]
    order = _increasing(va["timestamp"].astype(float))
    t_att = va["timestamp"][order] * 1e-6
    quats = np.column_stack([va[f"q[{i}]"][order] for i in range(4)]).astype(float)
    euler = _rows([quaternion_to_euler(tuple(q)) for q in quats])
    rates = None
    av = data.get("vehicle_angular_velocity")
    if av is not None and len(av["timestamp"]) >= 2:
        keep = _increasing(av["timestamp"].astype(float))
        t_av = av["timestamp"][keep] * 1e-6
        rates = np.column_stack([np.interp(t_att, t_av, av[f"xyz[{i}]"][keep].astype(float))
                                 for i in range(3)])
    lp = data["vehicle_local_position"]
    keep = _increasing(lp["timestamp"].astype(float))
    t_pos = lp["timestamp"][keep] * 1e-6
    position = np.column_stack([lp[k][keep] for k in ("x", "y", "z")]).astype(float)
    velocity = np.column_stack([lp[k][keep] for k in ("vx", "vy", "vz")]).astype(float)
    finite = np.isfinite(position).all(axis=1) & np.isfinite(velocity).all(axis=1)
    states = _interpolated(t_att, euler, rates, t_pos[finite], position[finite],
                           velocity[finite])
    return FlightData(path, "ulog", states, False, None, None, {}, None, [], counts, damage)
