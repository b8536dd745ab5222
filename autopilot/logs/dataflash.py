"""ArduPilot DataFlash ``.bin`` flight logs of every generation, read into series (pymavlink
``DFReader`` parses the messages; the layouts per era come from ArduPilot's source).

* Time [s since boot]: ``TimeUS`` [us] (ArduPilot since 2015,
  ``libraries/DataFlash/LogStructure.h`` at 21c60dbe) or ``TimeMS`` [ms] before it
  (``ArduCopter/Log.pde`` at 021485ff, ``libraries/DataFlash/DataFlash.h`` of that era). A
  TimeMS-era GPS message stamps boot time in ``T`` [ms]; its ``TimeMS`` is the GPS time of
  week (``log_GPS``: ``gps_week_ms`` then ``apm_time``).
* Attitude: ATT, else AHR2 (the backup AHRS); Roll, Pitch, Yaw. Units follow the field's
  format character (:func:`_degrees`).
* Position and velocity: the EKF's NED solution PN, PE, PD [m] and VN, VE, VD [m/s], core 0:
  XKF1 (EKF3), NKF1 (EKF2) or EKF1 (the first EKF; ``TimeMS,Roll,Pitch,Yaw,VN,VE,VD,PN,PE,PD``).
  The filter ``AHRS_EKF_TYPE`` names (2: EKF2, 3: EKF3, ``libraries/AP_AHRS/AP_AHRS.cpp``
  ``var_info``) when logged, else the newest logged. Failing those, POS, else GPS with a 3-D
  fix (Status >= 3, ``AP_GPS::GPS_OK_FIX_3D``): Lat, Lng [deg], Alt [m] made local NED about
  the first fix (:mod:`autopilot.geodesy`), velocity differentiated.
* Body rates: the first IMU's GyrX, GyrY, GyrZ [rad/s].

Damage is read around and counted, never fatal: DFReader skips broken messages itself and says
so, one line per bad byte, on stdout and stderr (its Cython indexer writes straight to file
descriptor 2); those lines are caught and counted, so a file of garbage gives one line with a
count. A message DFReader cannot decode is stepped over byte by byte; a message whose fields
do not read as numbers (a corrupted FMT) is counted and dropped; an FMT definition DFReader
refuses outright (its indexer would give up on the whole log) is taken out of a copy, and only
that type's messages are lost (:func:`refuse_bad_formats`).
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import struct
import sys
import tempfile
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from autopilot.frames import wrap_angle
from autopilot.geodesy import geodetic_to_local_ned
from autopilot.logs.resample import increasing, interpolated_states, rows
from autopilot.logs.series import Damage, FlightData, LogError, lacks

ATTITUDE = ("ATT", "AHR2")  # in order of preference
EKF = ("XKF1", "NKF1", "EKF1")  # EKF3, EKF2, the first EKF: newest first
GEODETIC = ("POS", "GPS")
_EKF_TYPE = {2: "NKF1", 3: "XKF1"}  # AHRS_EKF_TYPE value -> its EKF's message
_FIELDS = {  # the fields of a row, after its time
    **{name: ("Roll", "Pitch", "Yaw") for name in ATTITUDE},  # angles
    **{name: ("PN", "PE", "PD", "VN", "VE", "VD") for name in EKF},  # m NED, m/s NED
    **{name: ("Lat", "Lng", "Alt") for name in GEODETIC},  # deg (DFReader scales 'L'), m
    "IMU": ("GyrX", "GyrY", "GyrZ"),  # rad/s body
}
_INSTANCE = {"IMU": "I", "GPS": "I", **{name: "C" for name in EKF}}  # sensor or core index
_GPS_FIX_3D = 3  # AP_GPS::GPS_Status GPS_OK_FIX_3D (libraries/AP_GPS/AP_GPS.h)
_RAW_INTEGERS = frozenset("bBhHiIqQ")  # format characters DFReader hands over unscaled
_HEAD = (0xA3, 0x95)  # HEAD_BYTE1, HEAD_BYTE2 of every record (AP_Logger)
_FMT_TYPE = 0x80  # LOG_FORMAT_MSG
_FMT_BODY = struct.Struct("<BB4s16s64s")  # log_Format: type, length, name, format, labels
_FMT_LENGTH = 3 + _FMT_BODY.size
_READ_ERRORS = (AttributeError, IndexError, KeyError, OverflowError, TypeError, ValueError)


def read_dataflash(path: Path) -> FlightData:
    """Read a DataFlash log of any generation (see the module docstring).

    Parameters
    ----------
    path : Path

    Returns
    -------
    FlightData
        States only (no targets or commands).

    Raises
    ------
    LogError
        Unreadable header, or no attitude or position messages that can be read.
    """
    scan = _Scan(path)
    scan.run()
    streams, counts, damage = scan.streams, scan.counts, scan.damage
    att_name = next((n for n in ATTITUDE if streams[n]), None)
    if att_name is None:
        raise lacks(path, "attitude: the log has none of ATT, AHR2" + scan.unusable(ATTITUDE),
                    counts, (*ATTITUDE, *EKF, *GEODETIC), damage)
    a = _in_time_order(streams[att_name], 4)
    t_att = a[:, 0]
    euler = np.column_stack([np.radians(a[:, 1]), np.radians(a[:, 2]),
                             [wrap_angle(math.radians(y)) for y in a[:, 3]]])
    rates = None
    g = _in_time_order(streams["IMU"], 4)
    g = g[np.isfinite(g).all(axis=1)]  # a damaged gyro sample must not drop attitude states
    if len(g) >= 2:
        rates = np.column_stack([np.interp(t_att, g[:, 0], g[:, i]) for i in (1, 2, 3)])
    pos_name = _position_source(streams, scan.ekf_type)
    if pos_name is None:
        raise lacks(path, "position: the log has none of XKF1, NKF1, EKF1, POS, GPS"
                    + scan.unusable((*EKF, *GEODETIC)), counts, (*ATTITUDE, *EKF, *GEODETIC),
                    damage)
    if pos_name in EKF:
        e = _in_time_order(streams[pos_name], 7)
        t_pos, position, velocity = e[:, 0], e[:, 1:4], e[:, 4:7]
    else:
        t_pos, position, velocity = _local_track(_in_time_order(streams[pos_name], 4))
    states = interpolated_states(t_att, euler, rates, t_pos, position, velocity)
    sources = {"attitude": att_name, "position": pos_name}
    if rates is not None:
        sources["rates"] = "IMU"
    return FlightData(path, "dataflash", states, False, None, None, {}, None, [], dict(counts),
                      damage, sources)


def _in_time_order(values: list[tuple], width: int) -> np.ndarray:
    """Rows in time order (time resets and impossible times dropped)."""
    r = rows(values, width)
    return r[increasing(r[:, 0])]


def _position_source(streams: dict[str, list[tuple]], ekf_type: int | None) -> str | None:
    """The message position comes from: the EKF AHRS_EKF_TYPE names, the newest EKF logged,
    POS, GPS; None when none has a row."""
    named = _EKF_TYPE.get(ekf_type) if ekf_type is not None else None
    if named is not None and streams[named]:
        return named
    return next((n for n in (*EKF, *GEODETIC) if streams[n]), None)


def _local_track(p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Times, local NED positions about the first fix and differentiated velocities of
    (t, lat, lon, alt) rows."""
    finite = np.isfinite(p).all(axis=1)
    p = p[finite]
    t = p[:, 0]
    if not len(p):
        return t, np.zeros((0, 3)), np.zeros((0, 3))
    origin = (float(p[0, 1]), float(p[0, 2]), float(p[0, 3]))
    position = np.column_stack(geodetic_to_local_ned(p[:, 1], p[:, 2], p[:, 3], origin))
    velocity = np.gradient(position, t, axis=0) if len(t) > 1 else np.zeros_like(position)
    return t, position, velocity


def boot_time_s(m: Any) -> float | None:
    """A message's time since boot [s]: TimeUS, else (TimeMS-era GPS) T, else TimeMS; None
    when it has neither (the oldest logs)."""
    columns = m.fmt.colhash
    if "TimeUS" in columns:
        return float(m.TimeUS) * 1e-6
    if m.get_type() == "GPS" and "T" in columns:  # its TimeMS is GPS time of week
        return float(m.T) * 1e-3
    if "TimeMS" in columns:
        return float(m.TimeMS) * 1e-3
    return None


def _degrees(m: Any, field: str) -> float:
    """An angle field in degrees whatever the era: DFReader scales the centi-unit format
    characters c, C, e, E itself (``FORMAT_TO_STRUCT``), floats are degrees, and a plain
    integer angle is ArduPilot's centidegrees (``int16_t roll`` of ``log_Attitude``)."""
    value = float(getattr(m, field))
    return value * 0.01 if m.fmt.format[m.fmt.colhash[field]] in _RAW_INTEGERS else value


class _Scan:
    """One pass over a DataFlash log: the rows of the messages read, counts and damage."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.damage = Damage()
        self.counts: Counter[str] = Counter()
        self.streams: dict[str, list[tuple]] = {name: [] for name in _FIELDS}
        self.dropped: Counter[str] = Counter()  # messages whose fields did not read
        self.ekf_type: int | None = None  # AHRS_EKF_TYPE, when logged

    def run(self) -> None:
        """Read the whole log (DFReader's output caught and counted)."""
        sink = io.StringIO()
        consumed = stepped = 0
        with _native_output_to(sink), contextlib.redirect_stdout(sink), \
                contextlib.redirect_stderr(sink), contextlib.ExitStack() as keep:
            reader = self._open(keep)
            while True:
                start = reader.offset
                try:
                    m = reader.recv_msg()
                except Exception:  # noqa: BLE001 - a message DFReader cannot decode: step over
                    stepped += 1
                    reader.offset = max(start, min(reader.offset, reader.data_len)) + 1
                    reader.remaining = reader.data_len - reader.offset
                    continue
                if m is None:
                    break
                consumed += m.fmt.len
                self.add(m)
            end, size = reader.offset, reader.data_len
        self._count_damage(sink.getvalue().splitlines(), end, size, consumed, stepped)
        if sum(self.dropped.values()):
            self.damage.notes.append("unreadable fields: " + ", ".join(
                f"{k} {n}" for k, n in self.dropped.most_common()))

    def _open(self, keep: contextlib.ExitStack) -> Any:
        """DFReader on the log; if it refuses the log (a damaged FMT definition stops its
        indexer), on a copy without the definitions it refuses (:func:`refuse_bad_formats`),
        which lives as long as ``keep``."""
        from pymavlink import DFReader

        try:
            return DFReader.DFReader_binary(str(self.path), zero_time_base=False)
        except Exception as exc:  # noqa: BLE001 - DFReader raises anything on a broken header
            first = exc
        try:
            data = bytearray(self.path.read_bytes())
        except OSError as exc:
            raise LogError(f"{self.path}: cannot read log ({exc.strerror})") from None
        refused = refuse_bad_formats(data)
        if refused:
            copy = keep.enter_context(tempfile.NamedTemporaryFile(suffix=".bin"))
            copy.write(data)
            copy.flush()
            try:
                reader = DFReader.DFReader_binary(copy.name, zero_time_base=False)
            except Exception:  # noqa: BLE001 - still refused: say why it was first
                pass
            else:
                self.damage.notes.append(
                    f"{len(refused)} FMT definitions DFReader refuses ({', '.join(refused[:5])})"
                    ": their messages skipped")
                return reader
        raise LogError(f"{self.path}: not a readable DataFlash log ({first})")

    def add(self, m: Any) -> None:
        """Count one message and keep its row when it is one of ours."""
        mtype = m.get_type()
        self.counts[mtype] += 1
        if mtype == "PARM":
            self._parameter(m)
        fields = _FIELDS.get(mtype)
        if fields is None:
            return
        try:
            instance = _INSTANCE.get(mtype)
            if instance is not None and getattr(m, instance, 0) != 0:
                return  # a second sensor or EKF core
            if mtype == "GPS" and int(m.Status) < _GPS_FIX_3D:
                return
            t = boot_time_s(m)
            if t is None:
                self.dropped[f"{mtype} without TimeUS/TimeMS"] += 1
                return
            if mtype in ATTITUDE:
                values = tuple(_degrees(m, f) for f in fields)
            else:
                values = tuple(float(getattr(m, f)) for f in fields)
        except _READ_ERRORS:
            self.dropped[mtype] += 1
            return
        if mtype in GEODETIC and values[0] == 0.0 and values[1] == 0.0:
            return  # no position yet (ArduPilot logs 0, 0 before the first fix)
        self.streams[mtype].append((t, *values))

    def _parameter(self, m: Any) -> None:
        try:
            if m.Name == "AHRS_EKF_TYPE":
                self.ekf_type = int(m.Value)
        except _READ_ERRORS:
            pass  # a damaged parameter: the EKF is then chosen by generation

    def unusable(self, names: tuple[str, ...]) -> str:
        """'' or why messages of ``names`` that are there gave no rows."""
        bad = [f"{n} {self.counts[n]}" for n in names if self.counts.get(n)
               and not self.streams[n]]
        return f" that can be read ({', '.join(bad)} unreadable)" if bad else ""

    def _count_damage(self, lines: list[str], end: int, size: int, consumed: int,
                      stepped: int) -> None:
        damage = self.damage
        skipped = max(0, min(end, size) - consumed)
        if skipped:
            damage.skipped_bytes = skipped
            damage.skipped_regions = sum(1 for ln in lines if ln.startswith("Skipped")) or 1
        bad = sum(1 for ln in lines if ln.startswith(("bad header", "unknown msg type")))
        if bad:
            damage.notes.append(f"DFReader: {bad} bad headers or unknown message types")
        if stepped:
            damage.notes.append(f"{stepped} messages DFReader could not decode, stepped over")
        if size - end > 0:
            damage.truncated_bytes = size - end


def refuse_bad_formats(data: bytearray) -> list[str]:
    """Break the header of every FMT definition DFReader cannot take, walking the records as
    DFReader's indexer does: ``DFFormat`` raises on an unknown format character (its indexer
    then stops the whole log), and a length that is not the format's makes every message of
    the type fail to unpack (a run of them exhausts the recursion ``DFReader._parse_next``
    retries with). Those types' messages then read as unknown and are skipped. Returns the
    names of the refused definitions."""
    from pymavlink.DFReader import DFFormat, null_term

    lengths = {_FMT_TYPE: _FMT_LENGTH}  # message type -> record length, as defined so far
    refused: list[str] = []
    ofs, n = 0, len(data)
    while ofs + 3 <= n:
        mtype = data[ofs + 2]
        if data[ofs] != _HEAD[0] or data[ofs + 1] != _HEAD[1] or mtype not in lengths:
            ofs += 1
            continue
        if mtype == _FMT_TYPE:
            if ofs + _FMT_LENGTH > n:
                break
            ftype, flen, name, fmt, columns = _FMT_BODY.unpack_from(data, ofs + 3)
            try:
                body = DFFormat(ftype, null_term(name), flen, null_term(fmt), null_term(columns))
                if flen != 3 + struct.calcsize(body.msg_struct):  # no message of it unpacks
                    raise ValueError(f"length {flen}")
            except Exception:  # noqa: BLE001 - whatever DFReader would raise on it
                data[ofs] = 0  # no longer a record start: DFReader skips it as bad bytes
                refused.append(null_term(name) or f"type {ftype}")
                ofs += 1
                continue
            lengths[ftype] = flen
        ofs += lengths[mtype]
    return refused


@contextlib.contextmanager
def _native_output_to(sink: io.StringIO) -> Iterator[None]:
    """File descriptors 1 and 2 go to ``sink`` meanwhile (what compiled code prints there)."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = (os.dup(1), os.dup(2))
    with tempfile.TemporaryFile() as tmp:
        try:
            os.dup2(tmp.fileno(), 1)
            os.dup2(tmp.fileno(), 2)
            yield
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            tmp.seek(0)
            sink.write(tmp.read().decode(errors="replace"))
