"""ArduPilot DataFlash ``.bin`` flight logs read into series (pymavlink ``DFReader``).

Attitude from ATT (degrees), position and velocity from the first EKF core (XKF1, or NKF1 on
older firmware: PN, PE, PD, VN, VE, VD) or else from POS (latitude, longitude, altitude, made
local NED about the first fix), body rates from the first IMU. DFReader skips broken messages
itself and says so, one line per bad byte, on stdout and stderr (its Cython indexer writes
straight to file descriptor 2); those lines are caught and counted into the damage, so a file
of garbage gives one line with a count, not one per byte.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import sys
import tempfile
from collections import Counter
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from autopilot.frames import wrap_angle
from autopilot.geodesy import geodetic_to_local_ned
from autopilot.logs.resample import increasing, interpolated_states, rows
from autopilot.logs.series import Damage, FlightData, LogError, lacks


def read_dataflash(path: Path) -> FlightData:
    """Read a DataFlash log (see the module docstring).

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
        Unreadable header, or no attitude or position messages.
    """
    streams, counts, damage = _scan(path)
    att, imu, ekf, pos_msgs = (streams[k] for k in ("ATT", "IMU", "EKF", "POS"))
    present = ("ATT", "XKF1", "NKF1", "POS")
    if not att:
        raise lacks(path, "attitude: no ATT messages", counts, present, damage)
    a = rows(att, 4)
    a = a[increasing(a[:, 0])]
    t_att = a[:, 0] * 1e-6
    euler = np.column_stack([np.radians(a[:, 1]), np.radians(a[:, 2]),
                             [wrap_angle(math.radians(y)) for y in a[:, 3]]])
    rates = None
    if len(imu) >= 2:
        g = rows(imu, 4)
        g = g[increasing(g[:, 0])]
        rates = np.column_stack([np.interp(t_att, g[:, 0] * 1e-6, g[:, i]) for i in (1, 2, 3)])
    if ekf:
        e = rows(ekf, 7)
        e = e[increasing(e[:, 0])]
        t_pos, position, velocity = e[:, 0] * 1e-6, e[:, 1:4], e[:, 4:7]
    elif pos_msgs:
        p = rows(pos_msgs, 4)
        p = p[increasing(p[:, 0])]
        t_pos = p[:, 0] * 1e-6
        first_fix = (float(p[0, 1]), float(p[0, 2]), float(p[0, 3]))
        position = np.column_stack(geodetic_to_local_ned(p[:, 1], p[:, 2], p[:, 3], first_fix))
        velocity = np.gradient(position, t_pos, axis=0) if len(t_pos) > 1 else \
            np.zeros_like(position)
    else:
        raise lacks(path, "position: no XKF1, NKF1 or POS messages", counts, present, damage)
    states = interpolated_states(t_att, euler, rates, t_pos, position, velocity)
    return FlightData(path, "dataflash", states, False, None, None, {}, None, [], dict(counts),
                      damage)


def _scan(path: Path) -> tuple[dict[str, list[tuple]], Counter[str], Damage]:
    """The ATT, IMU, EKF (XKF1 or NKF1) and POS rows, messages by type, and the damage."""
    from pymavlink import DFReader

    sink = io.StringIO()
    damage = Damage()
    counts: Counter[str] = Counter()
    streams: dict[str, list[tuple]] = {"ATT": [], "IMU": [], "EKF": [], "POS": []}
    consumed = 0
    with _native_output_to(sink), contextlib.redirect_stdout(sink), \
            contextlib.redirect_stderr(sink):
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
                streams["ATT"].append((m.TimeUS, m.Roll, m.Pitch, m.Yaw))
            elif mtype == "IMU" and getattr(m, "I", 0) == 0:
                streams["IMU"].append((m.TimeUS, m.GyrX, m.GyrY, m.GyrZ))
            elif mtype in ("XKF1", "NKF1") and getattr(m, "C", 0) == 0:
                ekf_name = ekf_name or mtype  # the first EKF generation logged, core 0
                if mtype == ekf_name:
                    streams["EKF"].append((m.TimeUS, m.PN, m.PE, m.PD, m.VN, m.VE, m.VD))
            elif mtype == "POS":
                streams["POS"].append((m.TimeUS, m.Lat, m.Lng, m.Alt))
        end = reader.offset
        size = reader.data_len
    skipped = max(0, min(end, size) - consumed)
    lines = sink.getvalue().splitlines()
    if skipped:
        damage.skipped_bytes = skipped
        damage.skipped_regions = sum(1 for line in lines if line.startswith("Skipped")) or 1
    bad = sum(1 for line in lines if line.startswith(("bad header", "unknown msg type")))
    if bad:
        damage.notes.append(f"DFReader: {bad} bad headers or unknown message types")
    if size - end > 0:
        damage.truncated_bytes = size - end
    return streams, counts, damage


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
