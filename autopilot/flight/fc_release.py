"""The flight controller's firmware release, asked in setup, and whether the output profile
flies it."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from autopilot.flight.errors import FirmwareRefused
from autopilot.flight.fc_setup import SetupParams
from autopilot.link.command_client import CommandClient
from autopilot.wire.endpoint import mavlink
from autopilot.wire.protocol import FirmwareVersion, autopilot_name, decode_flight_sw_version

M = mavlink
_VERSION = M.MAVLINK_MSG_ID_AUTOPILOT_VERSION
VERSION_WAIT_S = 0.5  # s wall an accepted request waits for its AUTOPILOT_VERSION ...
VERSION_REQUESTS = 3  # ... before asking again, this many times in all
# refusal(autopilot, version): why the output profile cannot fly that release, or None
FirmwareRefusal = Callable[[int, FirmwareVersion | None], str | None]


class FirmwareQuery:
    """The flight controller's firmware release, asked once in setup, and the verdict on it.

    MAV_CMD_REQUEST_MESSAGE for AUTOPILOT_VERSION, as QGroundControl and MAVSDK ask. PX4 sends
    the message before its COMMAND_ACK (mavlink_receiver.cpp ``handle_request_message_command``
    sends through the stream at once; ``acknowledge`` publishes the ACK to uORB, sent later),
    ArduPilot after it (GCS_Common.cpp ``handle_command_request_message`` queues it with
    ``send_message``), so the message is taken whenever it comes. Asked again after
    :data:`VERSION_WAIT_S` when accepted but not sent, up to :data:`VERSION_REQUESTS` times; a
    refusal, an unanswered request (the client's retries) or a zero version leave it unknown,
    which is flown: only a known release the profile does not support is refused.

    Parameters
    ----------
    commands : CommandClient
    note : callable
        ``note(text)`` records the version (or that it is unknown) as a flight event.
    refusal : callable, optional
        ``refusal(autopilot, version)``: why the output profile cannot fly it, or None
        (:meth:`~autopilot.wire.output_profiles.OutputProfile.firmware_refusal`).
    clock : callable
        Wall clock [s].
    check_setup : bool
        Then read the setup parameters the profile depends on (:class:`~autopilot.flight.
        fc_setup.SetupParams`: PX4's RC-loss exception for OFFBOARD) before settling.
    """

    def __init__(self, commands: CommandClient, note: Callable[[str], None],
                 refusal: FirmwareRefusal | None = None,
                 clock: Callable[[], float] = time.monotonic, check_setup: bool = False
                 ) -> None:
        self.commands = commands
        self._note = note
        self._refusal = refusal or (lambda _autopilot, _version: None)
        self._clock = clock
        self.version: FirmwareVersion | None = None
        self.raw: int | None = None  # flight_sw_version as it came
        self.unknown: str | None = None  # why the version stays unknown
        self.label: str | None = None  # "PX4 1.13.3" or "unknown", once settled
        self._requests = 0
        self._asked_at = 0.0  # s wall of the last request
        self.setup = SetupParams(commands.post, commands.target, note, clock)
        self._check_setup = check_setup

    def take(self, msg: Any) -> None:
        """Take an AUTOPILOT_VERSION or PARAM_VALUE of the flight controller."""
        if msg.get_type() == "AUTOPILOT_VERSION":
            self.on_autopilot_version(msg)
        else:
            self.setup.on_param_value(msg)

    def ask(self) -> None:
        """Request AUTOPILOT_VERSION (again)."""
        self._requests += 1
        self._asked_at = self._clock()
        self.commands.send(M.MAV_CMD_REQUEST_MESSAGE, _VERSION, required=False)

    def on_autopilot_version(self, msg: Any) -> None:
        """Take the flight controller's AUTOPILOT_VERSION."""
        self.raw = msg.flight_sw_version
        self.version = decode_flight_sw_version(msg.flight_sw_version)

    def settled(self, autopilot: int) -> bool:
        """True once the version is known or stays unknown (noted then, once), and with
        ``check_setup`` the setup parameters read too.

        Raises
        ------
        FirmwareRefused
            A known release of a firmware ``autopilot`` (HEARTBEAT.autopilot) the output
            profile does not fly.
        SetupRefused
            A setup the profile cannot fly with (:meth:`SetupParams.settled`).
        """
        if self.label is not None:
            return not self._check_setup or self.setup.settled(autopilot, self.version)
        if self.raw is not None:
            if self.version is None:
                self.unknown = f"flight_sw_version 0x{self.raw:08X}"
        elif (answer := self.commands.answer(M.MAV_CMD_REQUEST_MESSAGE, _VERSION)) is None:
            return False  # the client re-sends; never answered, it becomes NO_ACK
        elif not answer.accepted:
            self.unknown = f"REQUEST_MESSAGE AUTOPILOT_VERSION {answer.result.name}"
        elif self._clock() - self._asked_at < VERSION_WAIT_S:
            return False
        elif self._requests < VERSION_REQUESTS:
            self.ask()
            return False
        else:
            self.unknown = f"no AUTOPILOT_VERSION after {self._requests} accepted requests"
        name = autopilot_name(autopilot)
        self.label = "unknown" if self.version is None else f"{name} {self.version}"
        self._note(f"firmware version unknown ({self.unknown}): flying on" if self.version is None
                   else f"firmware {self.label}")
        refusal = self._refusal(autopilot, self.version)
        if refusal is not None:
            raise FirmwareRefused(refusal)
        return not self._check_setup or self.setup.settled(autopilot, self.version)
