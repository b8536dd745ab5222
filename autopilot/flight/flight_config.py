"""The settings of one flight: output, flight controller, watchdogs, touchdown, failsafe.

Link-level settings; the mission file says what to fly, :class:`FlightConfig` how to talk to
the flight controller while flying it. Wall-clock times bound what the flight controller must
answer; touchdown is judged in simulation time on the state it sends.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from autopilot.flight.publish import REFERENCE_WIRE_HZ
from autopilot.flight.telemetry_loss import TelemetryLossConfig
from autopilot.link.state_input import MAX_POSITION_AGE_S
from autopilot.wire.output_profiles import DEFAULT_PROFILE


@dataclass(frozen=True)
class FlightConfig:
    """Link-level settings of a flight."""

    output: str = DEFAULT_PROFILE  # output profile (autopilot.wire.output_profiles)
    target_system: int = 1
    target_component: int = 1
    connect_timeout_s: float = 20.0  # s wall to wait for the flight controller
    command_retry_s: float = 0.5  # s wall between retries of an unacknowledged command
    command_retries: int = 6
    max_position_age_s: float = MAX_POSITION_AGE_S  # s, oldest position a state is made with
    position_rate_hz: float | None = None  # Hz, LOCAL_POSITION_NED asked for (None: control rate)
    # Hz, ACTUATOR_OUTPUT_STATUS asked for (None: not asked): servo feedback, which only the
    # SITL sends (autopilot.wire.protocol.SERVO_FEEDBACK_ACTIVE), so `dualduct sim` asks for it
    servo_feedback_hz: float | None = None
    reference_wire_hz: float = REFERENCE_WIRE_HZ  # Hz, reference/debug messages on the link
    landed_speed_m_s: float = 0.15  # touchdown: |v| below this ...
    landed_height_m: float = 0.08  # ... within this of the start height ...
    landed_hold_s: float = 0.5  # ... with thrust below the weight, for this long
    land_timeout_s: float = 15.0  # s after the last segment: no touchdown is reported (no disarm)
    link_lost_s: float = 5.0  # s wall with nothing from the FC in flight: abort (FC dead)
    # s wall: the FC is a lockstep SITL that paces physics by the wall clock after this much
    # silence of ours; the telemetry timeout then runs on its clock (None: an FC in real time)
    lockstep_timeout_s: float | None = None
    failsafe: TelemetryLossConfig = field(default_factory=TelemetryLossConfig)
