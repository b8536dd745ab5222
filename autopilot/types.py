"""Plain data passed between trajectories, controllers, allocation and the link.

Everything here is in the MAVLink frames: local NED (x north, y east, z down) and body FRD,
ZYX Euler angles (roll, pitch positive nose-up, yaw positive clockwise from above).

Vectors: a 3-vector at a boundary (states, references, configuration) is an immutable
:data:`Vec3` tuple; the thesis 6-vectors inside the control model (q, q', u, e in the thesis
frame and order of :mod:`autopilot.frames`) are :data:`Vec6` lists of floats, built once per
step. Plain floats, not numpy arrays, keep a 250 Hz control step in tens of microseconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

Vec3 = tuple[float, float, float]
Vec6 = list[float]
ZERO3: Vec3 = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class VehicleState:
    """Measured vehicle state, as ATTITUDE + LOCAL_POSITION_NED give it."""

    t: float  # s, time of the measurement (sim or boot time)
    position: Vec3  # m, NED
    velocity: Vec3  # m/s, NED
    attitude: Vec3  # rad, (roll, pitch, yaw)
    rates: Vec3  # rad/s, body FRD (p, q, r)
    age_s: float = 0.0  # s, how old the measurement is when it reaches the controller: the
    # flight controller's clock at reception (TIMESYNC) minus the sample stamp; 0 if unknown


@dataclass(frozen=True)
class Reference:
    """Desired pose with first and second time derivatives (Euler-angle rates, not body rates)."""

    position: Vec3 = ZERO3  # m, NED
    velocity: Vec3 = ZERO3  # m/s, NED
    acceleration: Vec3 = ZERO3  # m/s^2, NED
    attitude: Vec3 = ZERO3  # rad, (roll, pitch, yaw)
    attitude_rate: Vec3 = ZERO3  # rad/s, Euler-angle rates
    attitude_acc: Vec3 = ZERO3  # rad/s^2, Euler-angle accelerations
    segment: int = 0  # index of the mission segment that produced it
    near_ground: bool = False  # it stands the vehicle on (or just above) the ground: no adapting


@dataclass(frozen=True)
class ActuatorCommand:
    """Physical actuator set-points of both ducts (1 = right, 2 = left)."""

    thrust: tuple[float, float]  # N
    alpha: tuple[float, float]  # rad, longitudinal tilt, positive tilts thrust forward
    beta: tuple[float, float]  # rad, lateral tilt, positive tilts thrust to the left


@dataclass(frozen=True)
class ControlOutput:
    """One control step's actuator command and what the law computed on the way."""

    command: ActuatorCommand
    u: tuple[float, ...]  # N, virtual input [F1x, F2x, F1z, F2z, F1y, F2y] (thesis body axes)
    error: tuple[float, ...]  # e = q - q_d, thesis order (rad, rad, rad, m, m, m)
    q_norm: float  # ||Q||, Q = e' + L1 e
    rho_hat: tuple[float, ...]  # adaptive bound estimate(s); empty for non-adaptive laws
    saturated: bool  # allocation had to degrade the wanted wrench
    wrench_scale: tuple[float, float] = (1.0, 1.0)  # (torque, force-deviation) kept by allocation
    bias: tuple[float, ...] = ()  # steady-disturbance estimate D_hat, thesis order (rad/s^2,
    # m/s^2); empty without it
    extra: dict[str, float] = field(default_factory=dict)
