"""The flight controller's setup parameters, read in setup before arming, and whether the
offboard profiles can fly with them.

PX4 without RC (docs/firmware/px4.md PX4-RC-1..5): v1.13 takes the RC-loss failsafe
(NAV_RCL_ACT) instead of OFFBOARD unless COM_RCL_EXCEPT has bit 2 (Offboard) set; the switch is
still ACKed ACCEPTED, so only the parameter tells in advance. v1.14 ignores RC loss with
COM_RC_IN_MODE = 4 or the same bit; whether it also ignores an RC already lost at arming depends
on the release (PX4-RC-5), so the cautious reading is taken: one of the two is required.
COM_RCL_EXCEPT is read with PARAM_REQUEST_READ (PX4 sends integers bytewise, PX4-PRM-3); a
parameter the flight controller never reports is noted and flown: a firmware without it has no
such rule.
"""

from __future__ import annotations

import struct
import time
from collections.abc import Callable
from typing import Any

from autopilot.flight.errors import SetupRefused
from autopilot.wire.endpoint import mavlink
from autopilot.wire.protocol import FirmwareVersion

M = mavlink
RCL_EXCEPT_OFFBOARD = 1 << 2  # COM_RCL_EXCEPT bit 2 "Offboard" (commander_params.c)
RC_IN_MODE_DISABLED = 4  # COM_RC_IN_MODE "stick input disabled" (v1.14)
PX4_SETUP_PARAMS = ("COM_RCL_EXCEPT", "COM_RC_IN_MODE")
PARAM_WAIT_S = 0.5  # s wall a request waits for its PARAM_VALUE ...
PARAM_REQUESTS = 3  # ... before asking again, this many times in all


def param_value(msg: Any) -> float:
    """PARAM_VALUE's value as PX4 carries it: integers bytewise in the float."""
    if msg.param_type in (M.MAV_PARAM_TYPE_INT32, M.MAV_PARAM_TYPE_UINT32,
                          M.MAV_PARAM_TYPE_INT16, M.MAV_PARAM_TYPE_INT8,
                          M.MAV_PARAM_TYPE_UINT16, M.MAV_PARAM_TYPE_UINT8):
        return float(struct.unpack("<i", struct.pack("<f", msg.param_value))[0])
    return float(msg.param_value)


def px4_rc_loss_refusal(version: FirmwareVersion | None,
                        values: dict[str, float]) -> str | None:
    """Why OFFBOARD would become the RC-loss failsafe with these parameters, or None.

    ``version`` None (not reported) is read as v1.13, the stricter rule.
    """
    rcl = values.get("COM_RCL_EXCEPT")
    if rcl is None or int(rcl) & RCL_EXCEPT_OFFBOARD:
        return None
    if version is None or version.release < (1, 14, 0):  # [PX4-RC-1, PX4-RC-2]
        return (f"PX4 1.13 takes the RC-loss failsafe (NAV_RCL_ACT) instead of OFFBOARD "
                f"whenever RC is missing: set COM_RCL_EXCEPT=4 (bit 2 Offboard; now "
                f"{int(rcl)})")
    rc_in_mode = values.get("COM_RC_IN_MODE")
    if rc_in_mode is not None and int(rc_in_mode) == RC_IN_MODE_DISABLED:  # [PX4-RC-5]
        return None
    return (f"PX4 may take the RC-loss failsafe (NAV_RCL_ACT) in OFFBOARD without RC: set "
            f"COM_RCL_EXCEPT=4 (bit 2 Offboard; now {int(rcl)}), or COM_RC_IN_MODE=4 with "
            f"no RC")


class SetupParams:
    """The PX4 setup parameters, asked once the firmware release is known, and the verdict.

    Parameters
    ----------
    send : callable
        ``send(msg)`` queues a message to the flight controller.
    target : (int, int)
        The flight controller's system and component.
    note : callable
        ``note(text)`` records the values (or that one is missing) as a flight event.
    clock : callable
        Wall clock [s].
    """

    def __init__(self, send: Callable[[Any], None], target: tuple[int, int],
                 note: Callable[[str], None], clock: Callable[[], float] = time.monotonic
                 ) -> None:
        self._send = send
        self.target = target
        self._note = note
        self._clock = clock
        self.values: dict[str, float] = {}
        self._requests = 0
        self._asked_at = 0.0
        self.done = False

    def on_param_value(self, msg: Any) -> None:
        """Take a PARAM_VALUE of the flight controller."""
        name = msg.param_id.rstrip("\x00") if isinstance(msg.param_id, str) else \
            msg.param_id.decode(errors="replace").rstrip("\x00")
        if name in PX4_SETUP_PARAMS:
            self.values[name] = param_value(msg)

    def _ask(self) -> None:
        self._requests += 1
        self._asked_at = self._clock()
        for name in PX4_SETUP_PARAMS:
            if name not in self.values:
                self._send(M.MAVLink_param_request_read_message(
                    self.target[0], self.target[1], name.encode(), -1))

    def settled(self, autopilot: int, version: FirmwareVersion | None) -> bool:
        """True once the parameters are read or stay unread (noted then, once).

        Raises
        ------
        SetupRefused
            A PX4 whose setup would turn OFFBOARD into the RC-loss failsafe.
        """
        if self.done or autopilot != M.MAV_AUTOPILOT_PX4:
            return True
        if self._requests == 0:
            self._ask()
        if len(self.values) < len(PX4_SETUP_PARAMS):
            if self._clock() - self._asked_at < PARAM_WAIT_S:
                return False
            if self._requests < PARAM_REQUESTS:
                self._ask()
                return False
        self.done = True
        missing = [n for n in PX4_SETUP_PARAMS if n not in self.values]
        shown = ", ".join(f"{n}={int(v)}" for n, v in self.values.items())
        self._note(f"FC parameters {shown or 'none'}" +
                   (f"; not reported: {', '.join(missing)}" if missing else ""))
        refusal = px4_rc_loss_refusal(version, self.values)
        if refusal is not None:
            raise SetupRefused(refusal)
        return True
