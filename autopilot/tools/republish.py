"""Re-publishing a tlog to a ground station (``dualduct replay LOG --to ENDPOINT``).

The logged packets go out unchanged (no re-framing, signatures kept) with their recorded
timing divided by ``speed``, so QGroundControl or MAVProxy sees the flight as it happened.
Damaged logs are read around as everywhere (:func:`autopilot.logs.read_packets`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from autopilot.logs import LogError, read_packets


def republish(path: str | Path, endpoint: str, speed: float = 1.0,
              progress: Callable[[float, float], None] | None = None,
              allow_remote: bool = False) -> dict[str, Any]:
    """Send a tlog's raw packets onto ``endpoint`` with the recorded timing divided by ``speed``.

    Parameters
    ----------
    path : str or Path
        The tlog (damaged ones are read around, as everywhere).
    endpoint : str
        pymavlink device string, e.g. ``udpout:127.0.0.1:14550`` for QGroundControl/MAVProxy.
    speed : float
        Time scale: 2 plays twice as fast.
    progress : callable, optional
        ``progress(elapsed_log_s, total_log_s)``, called a few times a second and at the end.
    allow_remote : bool
        Permit a non-loopback endpoint.

    Returns
    -------
    dict
        Packets sent, log span and wall time.

    Raises
    ------
    LogError
        Not a tlog, nothing readable, or a speed that is not positive.
    LinkError
        Unusable endpoint.
    """
    from autopilot.wire.endpoint import MavLink

    if not speed > 0:
        raise LogError(f"--speed must be > 0, got {speed:g}")
    records, damage = read_packets(path)
    link = MavLink(endpoint, 255, 0, allow_remote=allow_remote, name="replay")
    first = records[0][0]
    total = (records[-1][0] - first) * 1e-6
    wall0 = time.monotonic()
    next_progress = 0.0
    sent = 0
    try:
        for stamp, packet in records:
            elapsed = (stamp - first) * 1e-6
            delay = wall0 + elapsed / speed - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            try:
                link.conn.write(packet)  # the logged bytes as they are: no re-framing
                sent += 1
            except OSError:
                pass  # nobody listening yet: UDP drops it, as a live link would
            if progress is not None and time.monotonic() >= next_progress:
                next_progress = time.monotonic() + 0.2
                progress(elapsed, total)
    finally:
        link.close()
    wall = time.monotonic() - wall0
    if progress is not None:
        progress(total, total)
    return {"endpoint": endpoint, "speed": speed, "packets": len(records), "sent": sent,
            "log_span_s": total, "wall_s": wall, "damage": damage.as_dict()}
