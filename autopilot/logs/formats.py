"""Which reader a log goes to: the format told from the file's first bytes, then dispatch.

The content decides, not the name (a renamed ``.tlog`` still reads); the suffix only breaks
ties for files too short or too damaged to tell.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator
from pathlib import Path

from autopilot.logs.dataflash import read_dataflash
from autopilot.logs.series import MIN_STATES, Damage, FlightData, LogError
from autopilot.logs.tlog import read_tlog
from autopilot.logs.tlog_records import MAGIC_BYTES, scan_tlog
from autopilot.logs.ulog import read_ulog
from autopilot.vehicle.airframe import Airframe

_ULOG_MAGIC = b"ULog\x01\x12\x35"  # file header magic (PX4 ULog file format)
_DATAFLASH_HEAD = (0xA3, 0x95)  # HEAD_BYTE1, HEAD_BYTE2 of every message (AP_Logger)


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
    if head.startswith(_ULOG_MAGIC):
        return "ulog"
    if len(head) >= 3 and (head[0], head[1]) == _DATAFLASH_HEAD:
        return "dataflash"
    if len(head) > 8 and head[8] in MAGIC_BYTES:  # after a tlog record's 8-byte timestamp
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
            data = read_tlog(path, airframe)
        elif kind == "dataflash":
            data = read_dataflash(path)
        else:
            data = read_ulog(path)
    if len(data.states) < MIN_STATES:
        raise LogError(f"{path}: too short: {len(data.states)} states with both attitude and "
                       f"position (at least {MIN_STATES} needed)")
    return data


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


@contextlib.contextmanager
def _gc_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector: reading creates ~10^5 live objects and no cycles,
    and repeated collections over them would triple the reading time."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
