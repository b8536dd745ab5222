"""Actuator channel mapping shared by the autopilot link and the SITL.

Normalised controls, in the order of SET_ACTUATOR_CONTROL_TARGET controls[0..5]:
[T1, T2, alpha1, alpha2, beta1, beta2], thrust 0..1 of its maximum, tilts -1..1 of their range
(-1 at the range minimum, +1 at its maximum, 0 at zero tilt). PWM follows the airframe's output
mapping: thrust 0 at pwm_min, tilts centred at pwm_trim.
"""

from __future__ import annotations

import math

from autopilot.types import ActuatorCommand
from autopilot.vehicle.airframe import Airframe, OutputChannel

N_CONTROLS = 6


def _tilt_to_unit(angle: float, lo: float, hi: float) -> float:
    return angle / hi if angle >= 0.0 else -angle / lo


def _unit_to_tilt(x: float, lo: float, hi: float) -> float:
    return x * hi if x >= 0.0 else -x * lo


def normalize(cmd: ActuatorCommand, airframe: Airframe) -> tuple[float, ...]:
    """Physical command -> six normalised controls (clamped to their ranges)."""
    tmax = airframe.thrust.maximum
    a, b = airframe.alpha, airframe.beta
    raw = (cmd.thrust[0] / tmax, cmd.thrust[1] / tmax,
           _tilt_to_unit(cmd.alpha[0], a.minimum, a.maximum),
           _tilt_to_unit(cmd.alpha[1], a.minimum, a.maximum),
           _tilt_to_unit(cmd.beta[0], b.minimum, b.maximum),
           _tilt_to_unit(cmd.beta[1], b.minimum, b.maximum))
    # clamp, but let NaN through (max(0.0, nan) is 0.0) so controls_valid rejects it
    return tuple(x if x != x else min(1.0, max(0.0 if i < 2 else -1.0, x))
                 for i, x in enumerate(raw))


def controls_valid(controls: tuple[float, ...] | list[float]) -> bool:
    """True when there are six finite controls inside their normalised ranges."""
    if len(controls) < N_CONTROLS:
        return False
    for i in range(N_CONTROLS):
        x = controls[i]
        if not math.isfinite(x):
            return False
        if (i < 2 and not 0.0 <= x <= 1.0) or (i >= 2 and not -1.0 <= x <= 1.0):
            return False
    return True


def denormalize(controls: tuple[float, ...] | list[float], airframe: Airframe) -> ActuatorCommand:
    """Six normalised controls -> physical command (no validation: see controls_valid)."""
    tmax = airframe.thrust.maximum
    a, b = airframe.alpha, airframe.beta
    return ActuatorCommand(
        thrust=(controls[0] * tmax, controls[1] * tmax),
        alpha=(_unit_to_tilt(controls[2], a.minimum, a.maximum),
               _unit_to_tilt(controls[3], a.minimum, a.maximum)),
        beta=(_unit_to_tilt(controls[4], b.minimum, b.maximum),
              _unit_to_tilt(controls[5], b.minimum, b.maximum)),
    )


def _unit_to_pwm(x: float, ch: OutputChannel, thrust: bool) -> int:
    if ch.reversed:
        x = (1.0 - x) if thrust else -x
    if thrust:
        pwm = ch.pwm_min + x * (ch.pwm_max - ch.pwm_min)
    elif x >= 0.0:
        pwm = ch.pwm_trim + x * (ch.pwm_max - ch.pwm_trim)
    else:
        pwm = ch.pwm_trim + x * (ch.pwm_trim - ch.pwm_min)
    return int(round(pwm))


def _pwm_to_unit(pwm: float, ch: OutputChannel, thrust: bool) -> float:
    if thrust:
        x = (pwm - ch.pwm_min) / (ch.pwm_max - ch.pwm_min)
        return 1.0 - x if ch.reversed else x
    if pwm >= ch.pwm_trim:
        x = (pwm - ch.pwm_trim) / (ch.pwm_max - ch.pwm_trim)
    else:
        x = (pwm - ch.pwm_trim) / (ch.pwm_trim - ch.pwm_min)
    return -x if ch.reversed else x


def controls_to_pwm(controls: tuple[float, ...] | list[float],
                    airframe: Airframe) -> dict[int, int]:
    """Normalised controls -> {channel (1-based): PWM [us]} by the airframe's output mapping."""
    return {ch.channel: _unit_to_pwm(controls[i], ch, i < 2)
            for i, ch in enumerate(airframe.outputs)}


def pwm_to_controls(pwm: dict[int, float], airframe: Airframe) -> tuple[float, ...] | None:
    """{channel: PWM} -> normalised controls, or None when a mapped channel is missing."""
    out = []
    for i, ch in enumerate(airframe.outputs):
        if ch.channel not in pwm:
            return None
        out.append(_pwm_to_unit(float(pwm[ch.channel]), ch, i < 2))
    return tuple(out)


def to_actuator_set(controls: tuple[float, ...] | list[float]) -> tuple[float, ...]:
    """Normalised controls -> MAV_CMD_DO_SET_ACTUATOR values, all -1..1 as PX4 expects.

    PX4 maps an "Actuator Set" output's -1..1 onto its PWM min..max, so zero thrust is -1.
    """
    return (2.0 * controls[0] - 1.0, 2.0 * controls[1] - 1.0, *controls[2:N_CONTROLS])


def from_actuator_set(values: tuple[float, ...] | list[float]) -> tuple[float, ...]:
    """MAV_CMD_DO_SET_ACTUATOR values -> normalised controls (inverse of to_actuator_set)."""
    return (0.5 * (values[0] + 1.0), 0.5 * (values[1] + 1.0), *values[2:N_CONTROLS])
