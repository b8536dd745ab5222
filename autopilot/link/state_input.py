"""State assembly from ATTITUDE + LOCAL_POSITION_NED, with validation and staleness.

A state is complete when both messages of the same ``time_boot_ms`` have arrived (the SITL,
like PX4, publishes them together). Messages from another system or component, or with
non-finite fields, are rejected and counted by reason; they never reach the controller.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

from autopilot.types import VehicleState


class StateAssembler:
    """Pairs ATTITUDE and LOCAL_POSITION_NED into :class:`VehicleState`.

    Parameters
    ----------
    system, component : int
        The flight controller whose state we fly on.
    """

    def __init__(self, system: int = 1, component: int = 1) -> None:
        self.system = system
        self.component = component
        self.rejected: Counter[str] = Counter()
        self._attitude: Any = None
        self._position: Any = None
        self.last_time_ms: int = -1  # time_boot_ms of the last state handed out
        self.repeats = 0  # complete pairs that repeated the last state

    def _valid(self, msg: Any, fields: tuple[str, ...]) -> bool:
        if msg.get_srcSystem() != self.system or msg.get_srcComponent() != self.component:
            self.rejected["source"] += 1
            return False
        if not all(math.isfinite(getattr(msg, f)) for f in fields):
            self.rejected["non_finite"] += 1
            return False
        return True

    def add(self, msg: Any) -> VehicleState | None:
        """Feed one message; returns a new complete state, or None."""
        mtype = msg.get_type()
        if mtype == "ATTITUDE":
            if not self._valid(msg, ("roll", "pitch", "yaw", "rollspeed", "pitchspeed",
                                     "yawspeed")):
                return None
            self._attitude = msg
        elif mtype == "LOCAL_POSITION_NED":
            if not self._valid(msg, ("x", "y", "z", "vx", "vy", "vz")):
                return None
            self._position = msg
        else:
            return None
        a, p = self._attitude, self._position
        if a is None or p is None or a.time_boot_ms != p.time_boot_ms:
            return None
        if a.time_boot_ms <= self.last_time_ms:
            if a.time_boot_ms < self.last_time_ms:
                self.rejected["old"] += 1
            else:
                self.repeats += 1  # lockstep re-sent the state: our answer was lost
            return None
        self.last_time_ms = a.time_boot_ms
        return VehicleState(a.time_boot_ms / 1000.0, (p.x, p.y, p.z), (p.vx, p.vy, p.vz),
                            (a.roll, a.pitch, a.yaw), (a.rollspeed, a.pitchspeed, a.yawspeed))
