"""pymavlink loaded as every module of the link speaks it: MAVLink 2, the common dialect.

pymavlink picks its wire protocol from ``MAVLINK20`` when first imported, so this module sets it
before the import; every other module takes ``mavlink`` (message classes and enums) and
``mavutil`` from here or from :mod:`autopilot.wire.endpoint`, which re-exports them.
"""

from __future__ import annotations

import os
from typing import Any

os.environ["MAVLINK20"] = "1"
os.environ.setdefault("MAVLINK_DIALECT", "common")

from pymavlink import mavutil  # noqa: E402 - must follow MAVLINK20

mavutil.set_dialect("common")
mavlink: Any = mavutil.mavlink
"""The pymavlink MAVLink 2 common dialect module (message classes and enums)."""

if float(mavlink.WIRE_PROTOCOL_VERSION) != 2.0:  # pragma: no cover - env misconfigured
    raise ImportError("pymavlink did not load the MAVLink 2 common dialect")

__all__ = ["mavlink", "mavutil"]
