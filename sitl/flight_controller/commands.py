"""Commands and requests the flight controller answers (actuator commands aside).

COMMAND_LONG, and COMMAND_INT with x/y/z as params 5-7, addressed to us, each answered with a
COMMAND_ACK: SET_MESSAGE_INTERVAL (interval us, -1 off, 0 default; on the link it arrives on),
REQUEST_MESSAGE and REQUEST_AUTOPILOT_CAPABILITIES (the message follows its ACK, or comes
before it where the personality says so: :attr:`CommandHandler.message_before_ack`),
COMPONENT_ARM_DISARM and DO_SET_MODE (:mod:`sitl.flight_controller.commander`); anything else is
UNSUPPORTED, and a non-finite param1/param2 DENIED (DO_SET_MODE checks its own). A command for
another system or component gets no ACK (that one may answer). MAV_CMD_DO_SET_ACTUATOR is an
actuator command (:mod:`sitl.flight_controller.intake`), streamed without ACK.

Requests: TIMESYNC (:meth:`CommandHandler.timesync`: a request answered with the flight
controller's time now, docs/firmware/px4.md PX4-TS-1, PX4-TS-2 and ardupilot.md AP-TS-1,
AP-TS-2, alike on the wire), MISSION_REQUEST_LIST (no mission: count 0) and the parameter protocol
(PARAM_REQUEST_LIST, PARAM_REQUEST_READ, PARAM_SET: the personality's
:class:`~sitl.flight_controller.params.ParameterTable`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from autopilot.wire.endpoint import mavlink
from sitl.clock import SimClock
from sitl.flight_controller.commander import Commander
from sitl.flight_controller.identity import addressed_to_us
from sitl.flight_controller.params import ParameterTable
from sitl.flight_controller.streams import Peer, Publisher

M = mavlink
PARAM_REQUESTS = frozenset({"PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"})


def command_params(msg: Any) -> list[float]:
    """The seven params of a COMMAND_LONG, or of a COMMAND_INT (x, y, z as params 5-7)."""
    if msg.get_type() == "COMMAND_INT":
        return [msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y),
                msg.z]
    return [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]


class CommandHandler:
    """Answers COMMAND_LONG / COMMAND_INT and the parameter, mission and time requests.

    Parameters
    ----------
    commander : Commander
        Arming and mode switches.
    publisher : Publisher
        Stream schedule and requested messages.
    clock : SimClock
        Simulation time (intervals, TIMESYNC).
    params : ParameterTable
        The flight controller's parameters.
    interval_result : callable, optional
        ``interval_result(msg_id, interval_us)``: a MAV_RESULT when the firmware refuses a
        SET_MESSAGE_INTERVAL before looking at its streams (ArduPilot's rate cap), else None.
    fc_time_ns : callable, optional
        ``fc_time_ns()``: the flight controller's boot clock now [ns] (TIMESYNC answers);
        simulation time by default.
    """

    message_before_ack = False  # a requested message goes out after its COMMAND_ACK

    def __init__(self, commander: Commander, publisher: Publisher, clock: SimClock,
                 params: ParameterTable,
                 interval_result: Callable[[float, float], int | None] | None = None,
                 fc_time_ns: Callable[[], int] | None = None) -> None:
        self.commander = commander
        self.publisher = publisher
        self.clock = clock
        self.params = params
        self.interval_result = interval_result or (lambda _msg_id, _interval_us: None)
        self.fc_time_ns = fc_time_ns or (lambda: self.clock.time_usec * 1000)
        self.timesync_answers = 0  # TIMESYNC with tc1 != 0 heard: answers, never answered

    def command(self, msg: Any, peer: Peer, p: list[float]) -> None:
        """Handle a command (its params ``p`` from :func:`command_params`) and ACK it."""
        cmd = msg.command
        if not addressed_to_us(msg):
            return
        if not all(math.isfinite(v) for v in p[:2]) and cmd != M.MAV_CMD_DO_SET_MODE:
            self.ack(peer, msg, M.MAV_RESULT_DENIED)
            return
        if cmd == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            refused = self.interval_result(p[0], p[1])
            result = refused if refused is not None else peer.set_interval(p[0], p[1],
                                                                           self.clock)
            if result == M.MAV_RESULT_ACCEPTED:
                self.publisher.reschedule()
        elif cmd == M.MAV_CMD_REQUEST_MESSAGE:
            result = peer.request(p[0])
        elif cmd == M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            result = peer.request(M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        elif cmd == M.MAV_CMD_COMPONENT_ARM_DISARM:
            result = self.commander.arm_disarm(p[0], p[1])
        elif cmd == M.MAV_CMD_DO_SET_MODE:
            result = self.commander.set_mode(p[0], p[1], p[2])
        else:
            result = M.MAV_RESULT_UNSUPPORTED
        if peer.one_shot and self.message_before_ack:
            self.publisher.publish_requested(peer)
        self.ack(peer, msg, result)
        if peer.one_shot:
            self.publisher.publish_requested(peer)

    @staticmethod
    def ack(peer: Peer, msg: Any, result: int) -> None:
        """COMMAND_ACK of ``msg`` with ``result``, on the link it came on."""
        peer.link.send(M.MAVLink_command_ack_message(msg.command, result, 0, 0,
                                                     msg.get_srcSystem(),
                                                     msg.get_srcComponent()))

    def timesync(self, msg: Any, peer: Peer) -> None:
        """A TIMESYNC: a request (tc1 == 0) is answered at once on its link with tc1 = our
        boot time now [ns] and its ts1 echoed (PX4-TS-1: ``MavlinkTimesync::handle_message``;
        AP-TS-1: ``GCS_MAVLINK::handle_timesync``); anything else is an answer, which is never
        answered (PX4-TS-2, AP-TS-2) and only counted: the FCs' own offset filters (PX4) and
        round-trip logs (ArduPilot) would take it, and nothing in the SITL uses the
        companion's clock."""
        if msg.tc1 != 0:
            self.timesync_answers += 1
            return
        # at simulation time 0 the answer would read as a request (a real boot clock is past 0)
        peer.link.send(M.MAVLink_timesync_message(max(1, self.fc_time_ns()), msg.ts1))

    def request(self, msg: Any, peer: Peer) -> None:
        """TIMESYNC, MISSION_REQUEST_LIST or a parameter message; others are ignored."""
        mtype = msg.get_type()
        if mtype == "TIMESYNC":
            self.timesync(msg, peer)
        elif mtype == "MISSION_REQUEST_LIST" and addressed_to_us(msg):
            peer.link.send(M.MAVLink_mission_count_message(
                msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type))
        elif mtype in PARAM_REQUESTS and addressed_to_us(msg):
            self.params.handle(msg, peer.link.send)
