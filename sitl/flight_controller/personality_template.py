"""A flight-controller personality to copy: the interface one implements, with its units.

A personality is a :class:`~sitl.flight_controller.core.FlightController` subclass that imitates one
firmware's rules on the wire (:mod:`sitl.flight_controller.personalities` lists the shipped ones:
``ideal``, ``px4-1.13``, ``px4-1.14``, ``ardupilot-copter``). The core owns the main loop, the
plant, the lockstep clock and the streams; a personality changes only the seams that
:class:`Personality` lists: class attributes the core reads when it is built, and methods it
calls while it runs. Everything else (arming, offboard, failsafe, actuator intake) is swapped
by naming another class in ``commander_type``, ``acceptance_type``, ``stream_type`` or
``failsafe_type`` (:mod:`sitl.flight_controller.commander`, :mod:`~sitl.flight_controller.intake`,
:mod:`~sitl.flight_controller.failsafe`; :mod:`sitl.flight_controller.px4` shows each in use).

Messages carry the MAVLink units: stream rates in Hz, intervals in us, stamps in ms since boot;
the plant underneath is NED/FRD in SI units. A new personality is made selectable with
``dualduct sitl --firmware NAME`` by an entry ``NAME: "module:Class"`` in
:data:`sitl.flight_controller.personalities.FIRMWARES`; each rule should cite the firmware source it
follows (file, function, version read), as px4.py and ardupilot.py do.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

from autopilot.wire.endpoint import mavlink
from sitl.flight_controller.commander import Commander
from sitl.flight_controller.core import FlightController
from sitl.flight_controller.failsafe import Failsafe
from sitl.flight_controller.intake import ActuatorAcceptance, SetpointStream
from sitl.flight_controller.params import Parameter, ParameterTable, int_type
from sitl.flight_controller.streams import COMPANION_RATES_HZ, Peer

M = mavlink


@runtime_checkable
class Personality(Protocol):
    """The seams of :class:`~sitl.flight_controller.core.FlightController` a personality sets."""

    name: str  # the --firmware choice
    mav_type: int  # HEARTBEAT.type (MAV_TYPE)
    mav_autopilot: int  # HEARTBEAT.autopilot (MAV_AUTOPILOT): whose modes it speaks
    companion_rates_hz: dict[int, float]  # Hz per message id, companion link default
    gcs_rates_hz: dict[int, float]  # Hz per message id, ground-station links
    stream_phases_ms: dict[int, float]  # ms, offset of a stream's publication grid
    timer_ids: frozenset[int]  # message ids whose rate is the FC's timer, not a stream
    param_encoding: str  # integers in PARAM_VALUE: "bytewise" (PX4), "c_cast" (AP)
    commander_type: type[Commander]  # arming checks and mode switches
    acceptance_type: type[ActuatorAcceptance]  # which actuator messages are valid
    stream_type: type[SetpointStream]  # what keeps the offboard signal fresh
    failsafe_type: type[Failsafe]  # offboard loss and the FC's own hold/land

    def parameters(self) -> ParameterTable:
        """The parameter table, under the firmware's names and units (built once)."""
        ...

    def interval_result(self, msg_id: float, interval_us: float) -> int | None:
        """A MAV_RESULT refusing SET_MESSAGE_INTERVAL(``msg_id``, ``interval_us`` [us])
        outright, or None to let the stream table decide."""
        ...

    def stream_available(self, msg_id: int) -> bool:
        """False while the firmware has nothing to publish for ``msg_id``."""
        ...

    def handle(self, msg: Any, peer: Peer) -> None:
        """One received message (``peer``: the link it came on; ``peer.companion`` for the
        lockstep partner); what the personality does not treat itself goes to
        ``super().handle``."""
        ...


class TemplatePersonality(FlightController):
    """A generic-autopilot flight controller: the core's rules with each seam written out."""

    name = "template"
    mav_autopilot = M.MAV_AUTOPILOT_GENERIC
    # the companion's state at 50 Hz until it asks otherwise (the lockstep control period is
    # the faster of ATTITUDE and LOCAL_POSITION_NED)
    companion_rates_hz = {**COMPANION_RATES_HZ, M.MAVLINK_MSG_ID_ATTITUDE: 50.0,
                          M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 50.0}
    stream_phases_ms = {M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 0.0}  # ms, both on one grid
    fastest_interval_us = 2000.0  # us: streams faster than 500 Hz are refused

    def parameters(self) -> ParameterTable:
        config = self.config
        return ParameterTable([
            Parameter("OFFB_LOSS_T", config.offboard_loss_timeout_s, minimum=0.0),  # s
            Parameter("ARM_MAX_TILT", config.max_arm_tilt_deg, minimum=0.0),  # deg
            Parameter("SIM_RATE_HZ", float(self.clock.rate_hz)),  # Hz, physics rate
            Parameter("SYSID", 1.0, int_type("uint8"), 1, 255),
        ], self.param_encoding)

    def interval_result(self, msg_id: float, interval_us: float) -> int | None:
        if 0.0 < interval_us < self.fastest_interval_us:
            return M.MAV_RESULT_DENIED
        return None

    def handle(self, msg: Any, peer: Peer) -> None:
        if msg.get_type() == "MANUAL_CONTROL":
            return  # no joystick input on this firmware (an actuator message must still reach
            # super().handle: its answer ticks the lockstep clock)
        super().handle(msg, peer)
