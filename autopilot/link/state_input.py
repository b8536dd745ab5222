"""State assembly from ATTITUDE + LOCAL_POSITION_NED, with validation and staleness.

Real flight controllers stamp the two messages from different estimator outputs and send
them at different rates: PX4 stamps ATTITUDE with its attitude estimate's sample time and
LOCAL_POSITION_NED with the EKF's local-position time (``MavlinkStreamAttitude`` and
``MavlinkStreamLocalPositionNED`` in PX4-Autopilot ``src/modules/mavlink/streams/``), ArduPilot
with the time of sending (``GCS_MAVLINK::send_attitude`` and ``send_local_position`` in
``libraries/GCS_MAVLink/GCS_Common.cpp``, both ``AP_HAL::millis()``). So a state is the latest
ATTITUDE with the latest LOCAL_POSITION_NED:

* one new state per new attitude stamp, stamped by the attitude; its position is the latest
  position extrapolated by its velocity to the attitude's stamp (at most
  ``max_position_age_s`` away, else no state: ``rejected["stale_position"]``, or
  ``rejected["no_position"]`` before any position came);
* an attitude with the stamp of the last state is a re-send (a lockstep SITL re-sends the
  state it waits for an answer to): :attr:`StateAssembler.repeats`, no state;
* an attitude older than the last state is ``rejected["old"]`` (reordered), unless it is more
  than :data:`REBOOT_BACKSTEP_S` older: then ``time_boot_ms`` restarted, the flight controller
  rebooted (:attr:`StateAssembler.reboots`), and the assembler starts over.

Messages from another system or component, or with non-finite fields, are rejected and
counted by reason; they never reach the controller.
"""

from __future__ import annotations

import math
from collections import Counter
from typing import Any

from autopilot.types import VehicleState

MAX_POSITION_AGE_S = 0.1  # s: default largest |attitude stamp - position stamp| of a state
REBOOT_BACKSTEP_S = 1.0  # s: an attitude stamp this much older than the last is a reboot
_ATTITUDE_FIELDS = ("roll", "pitch", "yaw", "rollspeed", "pitchspeed", "yawspeed")
_POSITION_FIELDS = ("x", "y", "z", "vx", "vy", "vz")


class StateAssembler:
    """Pairs the latest ATTITUDE with the latest LOCAL_POSITION_NED into :class:`VehicleState`.

    Parameters
    ----------
    system, component : int
        The flight controller whose state we fly on.
    max_position_age_s : float
        Largest age [s] of the position (either side of the attitude's stamp) that still
        makes a state.
    """

    def __init__(self, system: int = 1, component: int = 1,
                 max_position_age_s: float = MAX_POSITION_AGE_S) -> None:
        self.system = system
        self.component = component
        self.max_position_age_s = max_position_age_s
        self.rejected: Counter[str] = Counter()
        self._position: Any = None
        self.last_time_ms: int = -1  # time_boot_ms of the last state handed out
        self.repeats = 0  # attitudes that repeated the last state's stamp (lockstep re-sends)
        self.reboots = 0  # times time_boot_ms restarted
        self.position_age_s = 0.0  # s, attitude stamp - position stamp of the last state

    def _valid(self, msg: Any, fields: tuple[str, ...]) -> bool:
        if msg.get_srcSystem() != self.system or msg.get_srcComponent() != self.component:
            self.rejected["source"] += 1
            return False
        if not all(math.isfinite(getattr(msg, f)) for f in fields):
            self.rejected["non_finite"] += 1
            return False
        return True

    def add(self, msg: Any) -> VehicleState | None:
        """Feed one message; returns a new state (on a new attitude stamp), or None."""
        mtype = msg.get_type()
        if mtype == "LOCAL_POSITION_NED":
            if self._valid(msg, _POSITION_FIELDS) and not self._older_position(msg):
                self._position = msg
            return None
        if mtype != "ATTITUDE" or not self._valid(msg, _ATTITUDE_FIELDS):
            return None
        ms = msg.time_boot_ms
        if ms <= self.last_time_ms:
            if ms == self.last_time_ms:
                self.repeats += 1
                return None
            if self.last_time_ms - ms <= REBOOT_BACKSTEP_S * 1000.0:
                self.rejected["old"] += 1
                return None
            self.reboots += 1  # time_boot_ms restarted (a position of the old clock is stale)
            self.last_time_ms = -1
        p = self._position
        if p is None:
            self.rejected["no_position"] += 1
            return None
        age = (ms - p.time_boot_ms) / 1000.0
        if abs(age) > self.max_position_age_s:
            self.rejected["stale_position"] += 1
            return None
        self.last_time_ms = ms
        self.position_age_s = age
        return VehicleState(ms / 1000.0, (p.x + p.vx * age, p.y + p.vy * age, p.z + p.vz * age),
                            (p.vx, p.vy, p.vz), (msg.roll, msg.pitch, msg.yaw),
                            (msg.rollspeed, msg.pitchspeed, msg.yawspeed))

    def _older_position(self, msg: Any) -> bool:
        """True for a position older than the one held (reordered; a reboot's positions are
        taken once its first attitude restarted the assembler)."""
        p = self._position
        if p is None or msg.time_boot_ms >= p.time_boot_ms:
            return False
        if p.time_boot_ms - msg.time_boot_ms > REBOOT_BACKSTEP_S * 1000.0:
            return False  # a reboot: the new clock's position
        self.rejected["old_position"] += 1
        return True
