"""The autopilot's telemetry-loss failsafe: what to command while blind.

When the state is older than ``telemetry_timeout_s`` the controller cannot close the loop:
command the open-loop level-hover trim (thrust to carry the weight, tilts centred) and ramp the
thrust down slowly, so a vehicle that stays blind descends instead of climbing away or
dropping. Control resumes as soon as fresh state returns. (The SITL's own failsafe, for a
companion that falls silent, is :class:`sitl.firmware.core.FailsafeConfig`.)
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.types import ActuatorCommand
from autopilot.vehicle.actuators import normalize
from autopilot.vehicle.airframe import Airframe


@dataclass(frozen=True)
class TelemetryLossConfig:
    """Telemetry-loss settings."""

    telemetry_timeout_s: float = 0.3  # s (wall clock) without a new state before acting
    ramp_down_s: float = 20.0  # s from hover thrust to zero


def telemetry_loss_command(airframe: Airframe, elapsed: float,
                           config: TelemetryLossConfig) -> ActuatorCommand:
    """Level-hover trim with thrust ramped down over ``ramp_down_s``.

    Parameters
    ----------
    airframe : Airframe
    elapsed : float
        Time since the failsafe started [s].
    config : TelemetryLossConfig
    """
    scale = max(0.0, 1.0 - max(elapsed, 0.0) / config.ramp_down_s)
    t = 0.5 * airframe.weight * scale
    return ActuatorCommand((t, t), (0.0, 0.0), (0.0, 0.0))


def trim_controls(airframe: Airframe, elapsed: float = 0.0,
                  config: TelemetryLossConfig | None = None) -> tuple[float, ...]:
    """:func:`telemetry_loss_command` as the normalised controls sent: the telemetry-loss
    failsafe, the abort's hold-trim, and what replaces an invalid controller output."""
    cmd = telemetry_loss_command(airframe, elapsed, config or TelemetryLossConfig())
    return normalize(cmd, airframe)
