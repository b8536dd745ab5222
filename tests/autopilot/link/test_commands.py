"""autopilot.link.command_client: COMMAND_LONG out, COMMAND_ACK matched back, retries, typed
answers.

No sockets: the client sends into a list and reads a clock the test sets; ACKs are built with
pymavlink's dialect, and what goes on the wire is packed and decoded with pymavlink's codec.
"""

from __future__ import annotations

from typing import Any

import pytest

from autopilot.link.command_client import CommandClient, CommandError, CommandResult
from autopilot.wire.endpoint import mavlink
from autopilot.wire.protocol import FORCE_ARM_DISARM

pytestmark = pytest.mark.unit

M = mavlink
ARM, INTERVAL = M.MAV_CMD_COMPONENT_ARM_DISARM, M.MAV_CMD_SET_MESSAGE_INTERVAL
ATTITUDE, POSITION = M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_LOCAL_POSITION_NED


class Clock:
    """A wall clock the test moves by hand."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture
def clock() -> Clock:
    return Clock()


@pytest.fixture
def sent() -> list:
    return []


@pytest.fixture
def client(sent: list, clock: Clock) -> CommandClient:
    return CommandClient(sent.append, target_system=1, target_component=1, system=1,
                         component=M.MAV_COMP_ID_ONBOARD_COMPUTER, retry_s=0.5, tries=6,
                         clock=clock)


def ack(command: int, result: int, system: int = 1,
        component: int = M.MAV_COMP_ID_ONBOARD_COMPUTER) -> Any:
    return M.MAVLink_command_ack_message(command, result, 0, 0, system, component)


def packed(msg: Any) -> bytes:
    """The packet a fresh autopilot link would send for ``msg``."""
    return bytes(msg.pack(M.MAVLink(None, 1, M.MAV_COMP_ID_ONBOARD_COMPUTER)))


def on_wire(msg: Any) -> Any:
    """The message as the flight controller decodes it (pymavlink's parser)."""
    return M.MAVLink(None, 1, 1).decode(bytearray(packed(msg)))


def test_a_command_goes_out_as_pymavlink_would_encode_it(client, sent) -> None:
    client.send(INTERVAL, ATTITUDE, 4000)
    mav = M.MAVLink(None, 1, M.MAV_COMP_ID_ONBOARD_COMPUTER)
    expected = mav.command_long_encode(1, 1, INTERVAL, 0, ATTITUDE, 4000, 0, 0, 0, 0, 0)
    assert len(sent) == 1 and packed(sent[0]) == packed(expected)
    got = on_wire(sent[0])
    assert (got.command, got.param1, got.param2, got.confirmation) == (INTERVAL, 30, 4000, 0)


def test_an_ack_answers_the_oldest_unanswered_command_of_its_id(client) -> None:
    client.send(INTERVAL, ATTITUDE, 4000)
    client.send(INTERVAL, POSITION, 4000)
    assert client.waiting(INTERVAL) and client.answer(INTERVAL, ATTITUDE) is None
    client.on_ack(ack(INTERVAL, M.MAV_RESULT_ACCEPTED))
    client.on_ack(ack(INTERVAL, M.MAV_RESULT_DENIED))
    assert not client.waiting(INTERVAL)
    assert client.answer(INTERVAL, ATTITUDE).accepted
    refused = client.answer(INTERVAL, POSITION)
    assert refused.result is CommandResult.DENIED and not refused.accepted


def test_acks_to_others_and_in_progress_reports_are_ignored(client) -> None:
    client.send(ARM, 1)
    client.on_ack(ack(ARM, M.MAV_RESULT_ACCEPTED, system=255, component=190))  # a GCS's
    client.on_ack(ack(ARM, M.MAV_RESULT_ACCEPTED, system=2))  # another system's companion
    client.on_ack(ack(ARM, M.MAV_RESULT_ACCEPTED, component=M.MAV_COMP_ID_CAMERA))
    client.on_ack(ack(ARM, M.MAV_RESULT_IN_PROGRESS))
    client.on_ack(ack(M.MAV_CMD_DO_SET_MODE, M.MAV_RESULT_ACCEPTED))  # another command
    assert client.answer(ARM, 1) is None and client.waiting(ARM)
    client.on_ack(ack(ARM, M.MAV_RESULT_ACCEPTED, system=0, component=0))  # broadcast
    assert client.answer(ARM, 1).accepted


def test_unanswered_commands_are_resent_counting_confirmation_then_fail(client, sent,
                                                                        clock) -> None:
    client.send(ARM, 1)
    clock.now += 0.49
    client.retry()
    assert len(sent) == 1  # not due yet
    for n in range(1, 6):
        clock.now += 0.5
        client.retry()
        assert len(sent) == n + 1 and sent[-1] is sent[0]  # the same command again ...
        assert on_wire(sent[-1]).confirmation == n  # ... counting its retransmissions
    clock.now += 0.5
    with pytest.raises(CommandError) as err:
        client.retry()
    assert err.value.result is CommandResult.NO_ACK and err.value.command == ARM
    assert str(err.value) == "no COMMAND_ACK for MAV_CMD_COMPONENT_ARM_DISARM after 6 tries: " \
        "NO_ACK"


def test_an_unanswered_command_not_required_gets_no_ack_as_its_answer(client, sent,
                                                                       clock) -> None:
    """A question the flight goes on without (the firmware version): resent as any command,
    then answered NO_ACK instead of failing the flight; a required one still fails."""
    request = M.MAV_CMD_REQUEST_MESSAGE
    client.send(request, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION, required=False)
    client.send(ARM, 1)
    for _ in range(5):
        clock.now += 0.5
        client.retry()
    assert len(sent) == 12 and client.answer(request, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION) is None
    clock.now += 0.5
    with pytest.raises(CommandError) as err:  # the arming command: required
        client.retry()
    assert err.value.command == ARM
    answer = client.answer(request, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert answer is not None and answer.result is CommandResult.NO_ACK
    assert not client.waiting(request)


def test_a_refusal_names_the_result_and_the_firmwares_own_text(client) -> None:
    client.on_text("Mode OFFBOARD")  # before the command: not its reason
    client.send(ARM, 1)
    client.on_text("Arming denied: no offboard actuator stream")
    client.on_ack(ack(ARM, M.MAV_RESULT_TEMPORARILY_REJECTED))
    answer = client.answer(ARM, 1)
    assert answer.text == "Arming denied: no offboard actuator stream"
    err = answer.refusal("arming refused")
    assert isinstance(err, CommandError) and err.result is CommandResult.TEMPORARILY_REJECTED
    assert str(err) == ("arming refused: TEMPORARILY_REJECTED "
                        "(FC: Arming denied: no offboard actuator stream)")


def test_a_silent_refusal_and_an_undefined_result(client) -> None:
    client.send(ARM, 0)
    client.on_ack(ack(ARM, 42))
    answer = client.answer(ARM, 0)
    assert answer.result is CommandResult.UNKNOWN and answer.text is None
    assert str(answer.refusal("disarm refused")) == "disarm refused: UNKNOWN"


def test_sending_again_forgets_the_previous_answer(client) -> None:
    client.send(ARM, 0)
    client.on_ack(ack(ARM, M.MAV_RESULT_DENIED))
    assert client.answer(ARM, 0).result is CommandResult.DENIED
    client.send(ARM, 0, FORCE_ARM_DISARM)
    assert client.answer(ARM, 0) is None and client.waiting(ARM)
    client.on_ack(ack(ARM, M.MAV_RESULT_ACCEPTED))
    assert client.answer(ARM, 0).accepted


def test_results_mirror_mav_result() -> None:
    for name, value in ((e.name, v) for v, e in M.enums["MAV_RESULT"].items()
                        if e.name != "MAV_RESULT_ENUM_END"):
        assert CommandResult(value).name == name.removeprefix("MAV_RESULT_")
