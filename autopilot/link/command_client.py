"""Commands to the flight controller: COMMAND_LONG out, COMMAND_ACK back, typed answers.

After MAVSDK-Python's ``action`` plugin: :class:`CommandClient` sends a COMMAND_LONG, sends it
again every ``retry_s`` until the flight controller answers (``confirmation`` counts the
retransmissions, as the MAVLink command protocol asks) and keeps the answer as a
:class:`CommandAnswer`: a :class:`CommandResult` and the firmware's own STATUSTEXT heard while
the command was pending, which is where PX4 and ArduPilot say *why* they refused. A refusal or a
command that is never answered becomes a :class:`CommandError` naming both.

The reason is every STATUSTEXT heard while the command was pending (the last
:data:`REASON_TEXTS`, joined by "; "; PX4 v1.14 names the failing check, then "Arming denied:
Resolve system health failures first"), chunked STATUSTEXTs (MAVLink 2 ``id``/``chunk_seq``,
PX4's texts over 50 characters) joined back into one. Where the reason is one a user fixes on
the flight controller, :func:`remedy` says what to change, and the error carries it.

A command is known by ``(command, param1)``: SET_MESSAGE_INTERVAL of ATTITUDE and of
LOCAL_POSITION_NED are two commands, arm and disarm too. COMMAND_ACK carries no param1, so an
ACK answers the oldest unanswered command of its id (flight controllers answer in order). ACKs
addressed to another system or component (a ground station's, seen through a router) and
IN_PROGRESS reports are ignored.

The client does no I/O of its own: it hands messages to a ``send`` callable and reads the wall
clock from a ``clock`` callable, so it runs and is tested without sockets.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Any

from autopilot.wire.endpoint import mavlink

REASON_TEXTS = 4  # STATUSTEXTs kept as a command's reason, the latest
# What to change for a firmware's refusal, by a fragment of its STATUSTEXT: PX4 v1.13/v1.14's
# own texts (docs/firmware/px4.md PX4-ARM-6 GCS link, PX4-ARM-5 offboard signal and health
# checks, PX4-ARM-3 OFFBOARD switch).
REMEDIES = (
    ("No connection to the ground control station",
     "PX4 arms only with a GCS link or RC: connect QGroundControl, or set COM_RC_IN_MODE=4 "
     "(no RC) and NAV_DLL_ACT=0"),
    ("No offboard signal",
     "PX4 v1.14+ needs a setpoint stream in OFFBOARD: fly --output px4-actuator-set (it "
     "streams the SET_POSITION_TARGET_LOCAL_NED keepalive); actuator-target needs PX4 <= 1.13"),
    ("Switching to Offboard is currently not available",
     "PX4 sees no offboard setpoint stream: on PX4 v1.14+ fly --output px4-actuator-set, on "
     "v1.13 --output actuator-target; COM_OF_LOSS_T must exceed the stream's period"),
    ("Resolve system health failures first",
     "PX4's health checks failed: QGroundControl lists which (PX4 reports them as events)"),
    # ArduCopter's texts, docs/firmware/ardupilot.md AP-ARM-3
    ("Motors: Check frame class and type",
     "ArduCopter: set FRAME_CLASS 1 and Motor1..4 on spare outputs (SERVO9..12_FUNCTION "
     "33..36), SERVO1..6_FUNCTION 59..64 (firmware_params/ardupilot-rc-override.parm); or "
     "--output ardupilot-lua with FRAME_CLASS 15"),
    ("no SERVOx_FUNCTION set to Motor",
     "ArduCopter arms only when every motor of FRAME_CLASS has an output: SERVO9..12_FUNCTION "
     "33..36 (Motor1..4) on spare outputs (firmware_params/ardupilot-rc-override.parm)"),
    ("RC not found", "ArduCopter without an RC receiver: set FS_THR_ENABLE 0"),
    ("Throttle below failsafe",
     "ArduCopter sees no throttle on RC3: set FS_THR_ENABLE 0, or keep a receiver, throttle down"),
    ("Throttle too high", "ArduCopter: RC3 (throttle) must be down to arm; the companion must "
     "not drive channels 1..8 (ardupilot-rc-override sends RCIN9..14)"),
    ("mode not armable", "ArduCopter: switch to STABILIZE (mode 0) before arming"),
    ("Need Position Estimate",
     "ArduCopter: arm in STABILIZE, or wait for the EKF origin (GPS fix)"),
)


def remedy(text: str | None) -> str | None:
    """What to change on the flight controller for a refusal whose reason is ``text``."""
    for fragment, advice in REMEDIES:
        if text and fragment in text:
            return advice
    return None


class CommandResult(IntEnum):
    """The outcome of a command: MAV_RESULT, plus what MAV_RESULT cannot say."""

    ACCEPTED = mavlink.MAV_RESULT_ACCEPTED
    TEMPORARILY_REJECTED = mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    DENIED = mavlink.MAV_RESULT_DENIED
    UNSUPPORTED = mavlink.MAV_RESULT_UNSUPPORTED
    FAILED = mavlink.MAV_RESULT_FAILED
    IN_PROGRESS = mavlink.MAV_RESULT_IN_PROGRESS
    CANCELLED = 6  # MAV_RESULT_CANCELLED of MAVLink's common.xml; pymavlink 2.4.50 lacks it
    COMMAND_LONG_ONLY = mavlink.MAV_RESULT_COMMAND_LONG_ONLY
    COMMAND_INT_ONLY = mavlink.MAV_RESULT_COMMAND_INT_ONLY
    NO_ACK = -1  # every try went unanswered
    UNKNOWN = -2  # an ACK with a result MAVLink does not define

    @classmethod
    def _missing_(cls, value: object) -> CommandResult:
        return cls.UNKNOWN


class CommandError(RuntimeError):
    """A command the flight controller refused or never answered.

    The message reads ``"<action>: <RESULT> (FC: <STATUSTEXT>)"``, e.g. ``"arming refused:
    TEMPORARILY_REJECTED (FC: Arming denied: no offboard actuator stream)"``.

    Parameters
    ----------
    result : CommandResult
    command : int
        MAV_CMD id.
    text : str, optional
        The flight controller's last STATUSTEXT while the command was pending.
    action : str, optional
        What failed, in words (default: the command's MAV_CMD name).
    """

    def __init__(self, result: CommandResult, command: int, text: str | None = None,
                 action: str | None = None) -> None:
        self.result = result
        self.command = command
        self.text = text
        self.remedy = remedy(text)  # what to change on the FC, None when not known
        reason = f" (FC: {text})" if text else ""
        fix = f"; to fix: {self.remedy}" if self.remedy else ""
        super().__init__(f"{action or command_name(command)}: {result.name}{reason}{fix}")


def command_name(command: int) -> str:
    """The dialect's name of a MAV_CMD id (``"MAV_CMD_COMPONENT_ARM_DISARM"``)."""
    entry = mavlink.enums["MAV_CMD"].get(command)
    return entry.name if entry is not None else f"command {command}"


@dataclass(frozen=True)
class CommandAnswer:
    """The flight controller's answer to one command."""

    command: int  # MAV_CMD id
    result: CommandResult
    text: str | None = None  # the FC's last STATUSTEXT while the command was pending

    @property
    def accepted(self) -> bool:
        """True for MAV_RESULT_ACCEPTED."""
        return self.result == CommandResult.ACCEPTED

    def refusal(self, action: str) -> CommandError:
        """The error to raise for this answer, ``action`` saying what failed."""
        return CommandError(self.result, self.command, self.text, action)


@dataclass
class _Pending:
    """A command sent and not yet answered."""

    msg: Any  # the COMMAND_LONG, re-sent as it is but for ``confirmation``
    sent: float  # s, clock() of the last transmission
    tries: int  # transmissions so far
    texts: list[str] = field(default_factory=list)  # the FC's STATUSTEXTs since then
    chunk: int = 0  # STATUSTEXT.id of the last text, 0 when not chunked
    required: bool = True  # unanswered after every try: an error (False: a NO_ACK answer)

    @property
    def text(self) -> str | None:
        """The reason: the latest STATUSTEXTs, joined; None when there was none."""
        return "; ".join(self.texts[-REASON_TEXTS:]) or None


class CommandClient:
    """COMMAND_LONG with acknowledgement and retries, for one flight controller.

    Parameters
    ----------
    send : callable
        ``send(msg)`` queues a pymavlink message on the link.
    target_system, target_component : int
        The flight controller the commands go to.
    system, component : int
        Our own identity: ACKs must be addressed to it (or broadcast, 0).
    retry_s : float
        Wall time between transmissions of an unanswered command [s].
    tries : int
        Transmissions before the command counts as unanswered.
    clock : callable
        Wall clock [s], :func:`time.monotonic` by default.
    """

    def __init__(self, send: Callable[[Any], None], *, target_system: int,
                 target_component: int, system: int, component: int, retry_s: float = 0.5,
                 tries: int = 6, clock: Callable[[], float] = time.monotonic) -> None:
        self._send = send
        self.target = (target_system, target_component)
        self.own = (system, component)
        self.retry_s = retry_s
        self.tries = tries
        self._clock = clock
        self._pending: dict[tuple[int, float], _Pending] = {}  # (command, param1) -> pending
        self._answers: dict[tuple[int, float], CommandAnswer] = {}

    def post(self, msg: Any) -> None:
        """Queue a message that is no command (no ACK, no retry), e.g. a PARAM_REQUEST_READ."""
        self._send(msg)

    def send(self, command: int, *params: float, required: bool = True) -> None:
        """Send a COMMAND_LONG (up to seven params, the rest 0); forget its previous answer.

        A command not ``required`` that goes unanswered every try gets the answer NO_ACK
        instead of raising from :meth:`retry` (a question the flight goes on without).
        """
        p = list(params) + [0.0] * (7 - len(params))
        msg = mavlink.MAVLink_command_long_message(*self.target, command, 0, *p)
        key = (command, float(p[0]))
        self._pending[key] = _Pending(msg, self._clock(), 1, required=required)
        self._answers.pop(key, None)
        self._send(msg)

    def answer(self, command: int, param1: float) -> CommandAnswer | None:
        """The answer to the last such command, None while it is unanswered or never sent."""
        return self._answers.get((command, float(param1)))

    def waiting(self, command: int) -> bool:
        """True while a command of this id (any param1) is unanswered."""
        return any(key[0] == command for key in self._pending)

    def on_ack(self, msg: Any) -> None:
        """Take a COMMAND_ACK from the flight controller."""
        if msg.result == CommandResult.IN_PROGRESS:
            return
        if msg.target_system not in (0, self.own[0]) or \
                msg.target_component not in (0, self.own[1]):
            return  # another component's command (a GCS through a router)
        for key, pending in self._pending.items():  # ACKs come in order: the oldest such
            if key[0] == msg.command:
                del self._pending[key]
                self._answers[key] = CommandAnswer(key[0], CommandResult(msg.result),
                                                   pending.text)
                return

    def on_text(self, text: str, chunk_id: int = 0, chunk_seq: int = 0) -> None:
        """Take a STATUSTEXT from the flight controller: the reason of what it answers next.

        ``chunk_id`` and ``chunk_seq`` are STATUSTEXT's ``id`` and ``chunk_seq``: a chunk after
        the first of the same id continues the previous text.
        """
        for pending in self._pending.values():
            if chunk_id and chunk_seq > 0 and pending.chunk == chunk_id and pending.texts:
                pending.texts[-1] += text
            else:
                pending.texts.append(text)
            pending.chunk = chunk_id

    def retry(self) -> None:
        """Send again every command unanswered for ``retry_s``.

        Raises
        ------
        CommandError
            NO_ACK: a required command went unanswered ``tries`` times.
        """
        now = self._clock()
        for key, pending in list(self._pending.items()):
            if now - pending.sent < self.retry_s:
                continue
            if pending.tries >= self.tries and not pending.required:
                del self._pending[key]
                self._answers[key] = CommandAnswer(key[0], CommandResult.NO_ACK, pending.text)
                continue
            if pending.tries >= self.tries:
                raise CommandError(CommandResult.NO_ACK, key[0], pending.text,
                                   f"no COMMAND_ACK for {command_name(key[0])} after "
                                   f"{pending.tries} tries")
            pending.msg.confirmation = pending.tries  # retransmissions so far
            pending.sent = now
            pending.tries += 1
            self._send(pending.msg)
