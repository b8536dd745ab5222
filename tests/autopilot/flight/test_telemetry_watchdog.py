"""The telemetry watchdog's clock: the wall against a flight controller in real time, the
simulator's own stamps against a lockstep SITL (:func:`autopilot.flight.telemetry_loss.blind`)."""

from __future__ import annotations

import pytest

from autopilot.flight.telemetry_loss import (
    TelemetryLossConfig,
    TelemetryWatchdog,
    blind,
    fc_time_ms,
)
from autopilot.wire.endpoint import mavlink

M = mavlink
CONFIG = TelemetryLossConfig(telemetry_timeout_s=0.3)


@pytest.mark.parametrize("wall, fc, lockstep, expected", [
    (0.31, 0.0, None, True),   # real time: the wall clock alone
    (0.29, 5.0, None, False),
    (0.9, 0.0, 1.0, False),    # lockstep, the SITL held up: no simulated time passed
    (0.9, 0.31, 1.0, True),    # lockstep, time passes without state (a telemetry freeze)
    (0.9, 0.29, 1.0, False),
    (1.31, 0.0, 1.0, True),    # lockstep, nothing at all: it may be pacing by the wall clock
    (1.29, 0.0, 1.0, False),
])
def test_blind_by_the_clock_of_the_flight_controller(wall, fc, lockstep, expected):
    assert blind(wall, fc, CONFIG, lockstep) is expected


def _msg(build):
    """A message as pymavlink decodes it from the wire."""
    mav = M.MAVLink(None, srcSystem=1, srcComponent=1)
    return mav.decode(bytearray(build(mav).pack(mav)))


def test_boot_stamps_of_the_streams_that_carry_one():
    attitude = _msg(lambda m: m.attitude_encode(123456, 0, 0, 0, 0, 0, 0))
    assert fc_time_ms(attitude, 0) == 123456
    status = _msg(lambda m: m.actuator_output_status_encode(7_200_000_123_456, 0, [0.0] * 32))
    assert fc_time_ms(status, 0) == 7_200_000_123  # uint64: two hours of boot as sent
    text = _msg(lambda m: m.statustext_encode(6, b"hello"))
    assert fc_time_ms(text, 5000) is None
    # SERVO_OUTPUT_RAW's uint32 time_usec wraps every 71.6 min: taken nearest the state's time
    boot_us = 2 * 3600 * 1_000_000 + 250_000  # 2 h 0.25 s after boot
    servo = _msg(lambda m: m.servo_output_raw_encode(boot_us % 2**32, 0, *[1500] * 8))
    assert fc_time_ms(servo, boot_us // 1000 - 40) == boot_us // 1000
    assert fc_time_ms(servo, boot_us // 1000 + 40) == boot_us // 1000


def test_the_watchdog_takes_the_clock_of_the_lockstep_simulator_only():
    servo = _msg(lambda m: m.actuator_output_status_encode(5_400_000, 0, [0.0] * 32))
    for lockstep, expected in ((1.0, True), (None, False)):
        dog = TelemetryWatchdog(CONFIG, lockstep)
        dog.fresh_state(100.0, 5000)  # the state of 5.0 s arrived at 100 s wall
        dog.heard(servo)  # the simulator is at 5.4 s: time passed without a state
        assert dog.blind(100.1) is expected  # 0.1 s wall: only the simulator's clock says so
