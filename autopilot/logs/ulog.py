"""PX4 ULog ``.ulg`` flight logs read into series (``pyulog``, PX4's own reader).

Attitude from vehicle_attitude (quaternion, FRD body to NED), position and velocity from
vehicle_local_position (x, y, z, vx, vy, vz), body rates from vehicle_angular_velocity; the
first instance of each topic. pyulog reads around corruption and flags it, which is noted in
the damage.
"""

from __future__ import annotations

import contextlib
import io
from collections import Counter
from pathlib import Path

import numpy as np

from autopilot.frames import quaternion_to_euler
from autopilot.logs.resample import increasing, interpolated_states, rows
from autopilot.logs.series import Damage, FlightData, LogError, lacks

_TOPICS = ["vehicle_attitude", "vehicle_local_position", "vehicle_angular_velocity"]


def read_ulog(path: Path) -> FlightData:
    """Read a ULog (see the module docstring).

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
        Unreadable file, or no attitude or local position topic.
    """
    from pyulog import ULog

    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise LogError(f"{path}: cannot read log ({exc.strerror})") from None
    sink = io.StringIO()
    with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
        try:
            ulog = ULog(CompleteReads(raw), _TOPICS)
        except Exception as exc:  # noqa: BLE001 - pyulog raises anything on a broken file
            raise LogError(f"{path}: not a readable ULog file ({exc})") from None
    damage = Damage()
    if ulog.file_corruption:
        damage.notes.append("pyulog detected file corruption and read around it")
    data = {d.name: d.data for d in ulog.data_list if d.multi_id == 0}
    counts = {k: len(v["timestamp"]) for k, v in data.items()}
    present = tuple(_TOPICS[:2])
    if "vehicle_attitude" not in data:
        raise lacks(path, "attitude: no vehicle_attitude topic", Counter(counts), present,
                    damage)
    if "vehicle_local_position" not in data:
        raise lacks(path, "local position: no vehicle_local_position topic", Counter(counts),
                    present, damage)
    va = data["vehicle_attitude"]
    order = increasing(va["timestamp"].astype(float))
    t_att = va["timestamp"][order] * 1e-6
    quats = np.column_stack([va[f"q[{i}]"][order] for i in range(4)]).astype(float)
    euler = rows([quaternion_to_euler(tuple(q)) for q in quats])
    rates = None
    av = data.get("vehicle_angular_velocity")
    if av is not None and len(av["timestamp"]) >= 2:
        keep = increasing(av["timestamp"].astype(float))
        t_av = av["timestamp"][keep] * 1e-6
        rates = np.column_stack([np.interp(t_att, t_av, av[f"xyz[{i}]"][keep].astype(float))
                                 for i in range(3)])
    lp = data["vehicle_local_position"]
    keep = increasing(lp["timestamp"].astype(float))
    t_pos = lp["timestamp"][keep] * 1e-6
    position = np.column_stack([lp[k][keep] for k in ("x", "y", "z")]).astype(float)
    velocity = np.column_stack([lp[k][keep] for k in ("vx", "vy", "vz")]).astype(float)
    finite = np.isfinite(position).all(axis=1) & np.isfinite(velocity).all(axis=1)
    states = interpolated_states(t_att, euler, rates, t_pos[finite], position[finite],
                                 velocity[finite])
    sources = {"attitude": "vehicle_attitude", "position": "vehicle_local_position"}
    if rates is not None:
        sources["rates"] = "vehicle_angular_velocity"
    return FlightData(path, "ulog", states, False, None, None, {}, None, [], counts, damage,
                      sources)


class CompleteReads(io.BytesIO):
    """A file for pyulog whose relative seeks count from where a complete read would have
    ended: after a read cut short by the end of the file, ``seek(-2 - size, 1)`` (pyulog's
    "advance one byte past a corrupt header") lands one byte after that header, not before it.
    """

    def __init__(self, data: bytes) -> None:
        super().__init__(data)
        self._believed: int | None = None  # where pyulog thinks it is after a short read

    def read(self, size: int | None = -1, /) -> bytes:
        start = self.tell()
        out = super().read(size)
        short = size is not None and size >= 0 and len(out) < size
        self._believed = start + size if short and size is not None else None
        return out

    def seek(self, offset: int, whence: int = io.SEEK_SET, /) -> int:
        if whence == io.SEEK_CUR and self._believed is not None:
            offset, whence = self._believed + offset, io.SEEK_SET
        self._believed = None
        return super().seek(offset, whence)
