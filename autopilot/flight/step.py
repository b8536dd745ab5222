"""The control step shared by flight and shadow replay, and the log of what it did.

:func:`control_step` is pure apart from timing itself: given a controller, a state and a
reference it returns the normalised controls to send, never NaN. The flight process and
:mod:`autopilot.analysis.replay` both call it, so a replay of our own log reproduces every
command exactly.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from autopilot.control.laws import Controller
from autopilot.flight.telemetry_loss import trim_controls
from autopilot.types import ControlOutput, Reference, VehicleState
from autopilot.vehicle.actuators import controls_valid, normalize
from autopilot.vehicle.airframe import Airframe


@dataclass
class FlightLog:
    """What the autopilot saw and did at each control step (for metrics and the summary)."""

    t: list[float] = field(default_factory=list)  # s, mission time
    position: list[tuple] = field(default_factory=list)  # m NED, measured
    attitude: list[tuple] = field(default_factory=list)  # rad, measured
    ref_position: list[tuple] = field(default_factory=list)
    ref_attitude: list[tuple] = field(default_factory=list)
    error: list[tuple] = field(default_factory=list)  # thesis e
    controls: list[tuple] = field(default_factory=list)  # normalised, as sent
    saturated: list[bool] = field(default_factory=list)
    rho_hat: list[float] = field(default_factory=list)  # max over channels
    rho_channels: list[tuple] = field(default_factory=list)  # per channel (thesis order) or ()
    stamp: list[float] = field(default_factory=list)  # s, the state's stamp: its sample's
    # time on the FC's boot clock (the send time on ArduPilot)
    age_s: list[float] = field(default_factory=list)  # s, the state's age when it came
    step_time_us: list[float] = field(default_factory=list)  # controller wall time


    def record(self, tm: float, state: VehicleState, ref: Reference, out: ControlOutput,
               controls: tuple[float, ...], dt_us: float) -> None:
        """Append one control step."""
        self.t.append(tm)
        self.position.append(state.position)
        self.attitude.append(state.attitude)
        self.ref_position.append(ref.position)
        self.ref_attitude.append(ref.attitude)
        self.error.append(out.error)
        self.controls.append(controls)
        self.saturated.append(out.saturated)
        self.rho_hat.append(max(out.rho_hat) if out.rho_hat else 0.0)
        self.rho_channels.append(out.rho_hat)
        self.stamp.append(state.t)
        self.age_s.append(state.age_s)
        self.step_time_us.append(dt_us)


def control_step(controller: Controller, airframe: Airframe, tm: float, state: VehicleState,
                 ref: Reference, log: FlightLog | None = None,
                 ) -> tuple[tuple[float, ...], ControlOutput, bool]:
    """One mission control step, as flown and as replayed: the normalised controls to send.

    Never NaN: an invalid controller output becomes the level-hover trim (``valid`` False).

    Returns
    -------
    controls, output, valid
    """
    w0 = time.perf_counter()
    out = controller.update(tm, state, ref)
    dt_us = (time.perf_counter() - w0) * 1e6
    controls = normalize(out.command, airframe)
    valid = controls_valid(controls)
    if not valid:
        controls = trim_controls(airframe)
    if log is not None:
        log.record(tm, state, ref, out, controls, dt_us)
    return controls, out, valid
