"""What the autopilot publishes besides its commands: the reference and the adaptive estimate.

Every control step records the reference it tracked (POSITION_TARGET_LOCAL_NED and
ATTITUDE_TARGET, which ground stations plot against the state) and the adaptive law's estimate
(NAMED_VALUE_FLOAT ``rho_hat``, ``q_norm``) and the age of the position the state was made
with (``pos_age`` [s], :class:`~autopilot.link.state_input.StateAssembler`) in the autopilot's
own tlog, all stamped with the state's time, so the log holds the whole loop (shadow replay and
reports read them there). The flight controller does nothing with them and a serial link to it
has no bandwidth to spare (at 250 Hz they were four messages every period), so they go on the
wire only at :data:`REFERENCE_WIRE_HZ` of simulation time by default
(:attr:`~autopilot.flight.flight_config.FlightConfig.reference_wire_hz`, 0: never), enough for a
ground station behind it to plot them. The messages are built here, without a link.
"""

from __future__ import annotations

import math
from typing import Any

from autopilot.control.prediction import age_us
from autopilot.frames import euler_rates_to_body_rates, euler_to_quaternion
from autopilot.types import ControlOutput, Reference
from autopilot.vehicle.airframe import Airframe
from autopilot.wire.endpoint import mavlink

REFERENCE_WIRE_HZ = 2.0  # Hz, reference messages sent to the flight controller (all are logged)


def on_the_wire(t: float, previous_t: float | None, rate_hz: float = REFERENCE_WIRE_HZ) -> bool:
    """True when the step at state time ``t`` [s] sends its reference messages.

    The first step of each ``1 / rate_hz`` slot of simulation time does (and the first step
    ever, ``previous_t`` None), so the rate does not depend on the control rate or wall time;
    ``rate_hz`` 0 sends none.
    """
    if rate_hz <= 0.0:
        return False
    if previous_t is None:
        return True
    return math.floor(t * rate_hz) != math.floor(previous_t * rate_hz)


def reference_messages(t: float, ref: Reference, out: ControlOutput,
                       airframe: Airframe, position_age_s: float | None = None,
                       state_age_s: float | None = None) -> list[Any]:
    """The messages that publish one control step's reference and estimate.

    Parameters
    ----------
    t : float
        Time of the state the step answered [s]; sent as ``time_boot_ms``.
    ref : Reference
        The reference tracked (NED, Euler angles and their rates).
    out : ControlOutput
        The controller's output: its thrust and adaptive estimate.
    airframe : Airframe
        Its maximum thrust scales ATTITUDE_TARGET's thrust to 0..1.
    position_age_s : float, optional
        Age of the state's position [s]: NAMED_VALUE_FLOAT ``pos_age`` when given.
    state_age_s : float, optional
        The state's measured age (:attr:`autopilot.types.VehicleState.age_s`): NAMED_VALUE_FLOAT
        ``age_us`` [us] when given, what a shadow replay feeds the state prediction.

    Returns
    -------
    list of pymavlink MAVLink_message
        POSITION_TARGET_LOCAL_NED, ATTITUDE_TARGET, NAMED_VALUE_FLOAT ``rho_hat``, ``q_norm``
        and the optional ``pos_age`` and ``age_us``, in the order they are sent.
    """
    ms = int(round(t * 1000))
    p, v, a = ref.position, ref.velocity, ref.acceleration
    rates = euler_rates_to_body_rates(ref.attitude, ref.attitude_rate)
    thrust = (out.command.thrust[0] + out.command.thrust[1]) / (2.0 * airframe.thrust.maximum)
    rho = max(out.rho_hat) if out.rho_hat else 0.0
    msgs = [
        mavlink.MAVLink_position_target_local_ned_message(
            ms, mavlink.MAV_FRAME_LOCAL_NED, 0, p[0], p[1], p[2], v[0], v[1], v[2],
            a[0], a[1], a[2], ref.attitude[2], ref.attitude_rate[2]),
        mavlink.MAVLink_attitude_target_message(
            ms, 0, euler_to_quaternion(*ref.attitude), rates[0], rates[1], rates[2], thrust),
        mavlink.MAVLink_named_value_float_message(ms, b"rho_hat", rho),
        mavlink.MAVLink_named_value_float_message(ms, b"q_norm", out.q_norm),
    ]
    if position_age_s is not None:
        msgs.append(mavlink.MAVLink_named_value_float_message(ms, b"pos_age", position_age_s))
    if state_age_s is not None:
        msgs.append(mavlink.MAVLink_named_value_float_message(ms, b"age_us",
                                                              float(age_us(state_age_s))))
    return msgs
