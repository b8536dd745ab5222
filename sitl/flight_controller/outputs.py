"""The outputs the flight controller drives: the applied command and the plant's setpoint.

Whoever drives the outputs (the companion's obeyed commands, the SITL's own hold/land loop, a
disarm's thrust cut) goes through :class:`Outputs`, so the command the telemetry reports
(SERVO_OUTPUT_RAW, ACTUATOR_OUTPUT_STATUS) is always the one the plant tracks.
"""

from __future__ import annotations

from autopilot.vehicle.actuators import N_CONTROLS, denormalize
from autopilot.vehicle.airframe import Airframe
from sitl.plant import Plant

CUT = (0.0,) * N_CONTROLS  # thrust cut, tilts centred


class Outputs:
    """Normalised command [T1, T2, alpha1, alpha2, beta1, beta2] applied to the plant.

    Parameters
    ----------
    plant : Plant
        The simulated vehicle whose actuator command is set.
    airframe : Airframe
        Actuator ranges of the normalised controls.
    """

    def __init__(self, plant: Plant, airframe: Airframe) -> None:
        self.plant = plant
        self.airframe = airframe
        self.applied: tuple[float, ...] = CUT  # thrust 0..1, tilts -1..1

    def apply(self, controls: tuple[float, ...]) -> None:
        """Set the plant's command from validated normalised controls."""
        self.applied = controls
        self.plant.set_command(denormalize(controls, self.airframe))
