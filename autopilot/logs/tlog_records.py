"""The records of a MAVLink ``.tlog``, read around damage.

A tlog record is an 8-byte big-endian microsecond timestamp (:data:`TLOG_STAMP`) and one raw
MAVLink packet, decoded by pymavlink's ardupilotmega dialect (a superset of common, so
ArduPilot's own messages are CRC-checked too). A record cut at the end of the file is counted
as truncated; garbage between records is skipped up to the next record that decodes (CRC
checked by pymavlink, timestamp within a day of its predecessor) and counted in
:class:`~autopilot.logs.series.Damage`.

The timestamp is outside the packet's CRC, so a flipped byte there goes unnoticed by the
decoder. A writer logs its records in time order (a received packet may carry its receive time,
a little before the send logged ahead of it), so a record (not the first or last) whose
timestamp lies more than :data:`STAMP_ORDER_TOLERANCE_US` outside the interval of its
neighbours, while they are in order, cannot be true. Its message is kept, its
timestamp is replaced by its predecessor's (re-publishing keeps the log's pace), its
``_timestamp`` becomes NaN (timing statistics drop it) and it is counted
(``Damage.impossible_timestamps``).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from autopilot.logs.series import Damage, LogError
from autopilot.wire.endpoint import mavlink
from autopilot.wire.tlog_writer import TLOG_STAMP

_MAGIC_V1, _MAGIC_V2 = mavlink.PROTOCOL_MARKER_V1, mavlink.PROTOCOL_MARKER_V2
MAGIC_BYTES = (_MAGIC_V1, _MAGIC_V2)  # first byte of a MAVLink 1 or 2 packet
_MAGIC_NEEDLES = tuple(bytes((m,)) for m in MAGIC_BYTES)
_MAX_STAMP_STEP_US = 86_400 * 10**6  # neighbouring tlog records lie within a day of each other
STAMP_ORDER_TOLERANCE_US = 50_000  # us: how far out of order a writer's records may be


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
    if magic == _MAGIC_V2:  # 10-byte header + payload + CRC, 13 more when signed
        return 12 + data[start + 1] + (13 if data[start + 2] & mavlink.MAVLINK_IFLAG_SIGNED
                                       else 0)
    if magic == _MAGIC_V1:  # 6-byte header + payload + CRC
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
    stamp = TLOG_STAMP.unpack_from(data, pos)[0]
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
    if pos + 9 > len(data) or data[pos + 8] not in MAGIC_BYTES:
        return False
    return abs(TLOG_STAMP.unpack_from(data, pos)[0] - prev_stamp) <= _MAX_STAMP_STEP_US


def _next_record(data: bytes, pos: int, mav: Any, prev_stamp: int | None) -> int:
    """Offset of the next record after ``pos`` that decodes, or ``len(data)``."""
    n = len(data)
    cand = pos + 1
    while cand + 8 < n:
        hits = [h for h in (data.find(m, cand + 8) for m in _MAGIC_NEEDLES) if h >= 0]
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

    Raises
    ------
    LogError
        The file cannot be read.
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
    damage.impossible_timestamps = _drop_impossible_stamps(out)
    return out, damage


def _drop_impossible_stamps(records: list[tuple[int, Any, bytes]]) -> int:
    """Replace the timestamps that cannot be true (module docstring); returns how many."""
    tol = STAMP_ORDER_TOLERANCE_US
    bad = 0
    for i in range(1, len(records) - 1):
        stamp, msg, raw = records[i]
        before, after = records[i - 1][0], records[i + 1][0]
        if after >= before - tol and not before - tol <= stamp <= after + tol:
            bad += 1
            msg._timestamp = math.nan
            records[i] = (before, msg, raw)
    return bad
