"""Actuator channel mappings: normalisation, PWM and PX4 Actuator Set, and NaN handling."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from autopilot.types import ActuatorCommand
from autopilot.vehicle.actuators import (
    controls_to_pwm,
    controls_valid,
    denormalize,
    from_actuator_set,
    normalize,
    pwm_to_controls,
    to_actuator_set,
)
from autopilot.vehicle.airframe import load_airframe

AF = load_airframe("default")
controls = st.tuples(st.floats(0, 1), st.floats(0, 1), *[st.floats(-1, 1)] * 4)


@settings(max_examples=200, deadline=None)
@given(controls)
def test_round_trips(c):
    assert normalize(denormalize(c, AF), AF) == pytest.approx(c, abs=1e-12)
    assert from_actuator_set(to_actuator_set(c)) == pytest.approx(c, abs=1e-12)
    back = pwm_to_controls(controls_to_pwm(c, AF), AF)
    assert back == pytest.approx(c, abs=1.0 / 500)  # 1 us of PWM resolution


def test_pwm_mapping_endpoints():
    assert controls_to_pwm((0, 0, 0, 0, 0, 0), AF) == {1: 1000, 2: 1000, 3: 1500, 4: 1500,
                                                      5: 1500, 6: 1500}
    assert controls_to_pwm((1, 1, 1, -1, 1, -1), AF) == {1: 2000, 2: 2000, 3: 2000, 4: 1000,
                                                        5: 2000, 6: 1000}
    assert to_actuator_set((0, 1, 0, 0, 0, 0))[:2] == (-1.0, 1.0)  # PX4: -1 is the minimum


def test_nan_command_is_never_valid():
    nan = math.nan
    for cmd in (ActuatorCommand((nan, 10.0), (0.0, 0.0), (0.0, 0.0)),
                ActuatorCommand((10.0, 10.0), (nan, 0.0), (0.0, 0.0)),
                ActuatorCommand((10.0, 10.0), (0.0, 0.0), (0.0, nan))):
        assert not controls_valid(normalize(cmd, AF))
    assert not controls_valid((0.5, 0.5, 0.0, 0.0, 0.0, math.inf))
    assert not controls_valid((0.5, 0.5, 0.0, 0.0, 0.0))  # too few
    assert not controls_valid((1.5, 0.5, 0.0, 0.0, 0.0, 0.0))  # out of range
    assert controls_valid(normalize(ActuatorCommand((99.0, -3.0), (9.0, -9.0), (2.0, -2.0)),
                                    AF))  # finite values are clamped into range
