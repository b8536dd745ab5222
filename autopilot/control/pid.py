"""A cascaded PID baseline of the kind users fly by default (PX4/ArduPilot style).

Position P -> velocity PID -> acceleration; angle P -> body-rate PID -> angular acceleration.
The wanted accelerations become a wrench with the airframe's mass and inertia only (no
Coriolis or Euler-rate terms of the model), then go through the same allocation.
"""

from __future__ import annotations

from dataclasses import dataclass

from autopilot.control.allocation import allocate
from autopilot.control.model import ControlModel, rotation
from autopilot.frames import (
    euler_rates_to_body_rates,
    reference_to_thesis,
    state_to_thesis,
    wrap_angle,
)
from autopilot.types import ControlOutput, Reference, Vec6, VehicleState


@dataclass(frozen=True)
class PidGains:
    """Cascaded PID gains, per axis (x, y, z in m; roll, pitch, yaw in rad)."""

    pos_p: tuple[float, float, float] = (1.0, 1.0, 1.5)  # 1/s
    vel_p: tuple[float, float, float] = (3.0, 3.0, 4.0)  # 1/s
    vel_i: tuple[float, float, float] = (1.0, 1.0, 1.5)  # 1/s^2
    vel_d: tuple[float, float, float] = (0.0, 0.0, 0.0)  # -
    att_p: tuple[float, float, float] = (4.0, 2.0, 3.0)  # 1/s
    rate_p: tuple[float, float, float] = (8.0, 4.0, 6.0)  # 1/s
    rate_i: tuple[float, float, float] = (2.0, 1.0, 1.0)  # 1/s^2
    rate_d: tuple[float, float, float] = (0.0, 0.0, 0.0)  # -
    integrator_limit: float = 5.0  # m/s^2 and rad/s^2, anti-windup clamp of each integral


class CascadedPid:
    """Cascaded PID controller behind the common ``update(t, state, reference)`` interface."""

    name = "pid"

    def __init__(self, model: ControlModel, gains: PidGains, limits: bool = True) -> None:
        self.model = model
        self.gains = gains
        self.limits = limits
        self.reset()

    def reset(self) -> None:
        self._i_vel = [0.0, 0.0, 0.0]
        self._i_rate = [0.0, 0.0, 0.0]
        self._prev_vel_err: list[float] | None = None
        self._prev_rate_err: list[float] | None = None
        self._t_prev: float | None = None

    def _pid(self, err: list[float], kp: tuple[float, ...], ki: tuple[float, ...],
             kd: tuple[float, ...], integ: list[float], prev: list[float] | None,
             dt: float, hold: bool = False) -> list[float]:
        lim = self.gains.integrator_limit
        out = []
        for j in range(3):
            if not hold:
                integ[j] = max(-lim, min(lim, integ[j] + ki[j] * err[j] * dt))
            deriv = 0.0 if prev is None or dt <= 0.0 else (err[j] - prev[j]) / dt
            out.append(kp[j] * err[j] + integ[j] + kd[j] * deriv)
        return out

    def update(self, t: float, state: VehicleState, reference: Reference) -> ControlOutput:
        g = self.gains
        dt = 0.0 if self._t_prev is None else min(max(t - self._t_prev, 0.0), 0.1)
        self._t_prev = t
        q, qdot = state_to_thesis(state)
        qd, qd_dot, qd_ddot = reference_to_thesis(reference)
        e = [wrap_angle(q[0] - qd[0]), wrap_angle(q[1] - qd[1]), wrap_angle(q[2] - qd[2]),
             q[3] - qd[3], q[4] - qd[4], q[5] - qd[5]]
        # translation: inertial (thesis axes)
        vel_sp = [qd_dot[3 + j] - g.pos_p[j] * e[3 + j] for j in range(3)]
        vel_err = [vel_sp[j] - qdot[3 + j] for j in range(3)]
        # on the ground the integrators restart from zero, as ArduCopter's once landed
        # (ArduCopter/mode.cpp Mode::make_safe_ground_handling resets the rate controller's I
        # terms): a torque learnt in flight is wrong against the gear, and this vehicle buys
        # torque with thrust. Ground contact: a reference near the ground that is not climbing
        # (a take-off needs its integrators from lift-off, its centre of mass off the pivots)
        hold = reference.near_ground and reference.velocity[2] >= 0.0
        if hold:
            self._i_vel, self._i_rate = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
        acc = self._pid(vel_err, g.vel_p, g.vel_i, g.vel_d, self._i_vel, self._prev_vel_err, dt,
                        hold)
        self._prev_vel_err = vel_err
        acc = [acc[j] + qd_ddot[3 + j] for j in range(3)]
        # rotation: angle error -> Euler-rate set-point -> body-rate set-point
        euler = (q[0], q[1], q[2])
        rate_sp_euler = (qd_dot[0] - g.att_p[0] * e[0], qd_dot[1] - g.att_p[1] * e[1],
                         qd_dot[2] - g.att_p[2] * e[2])
        rate_sp = euler_rates_to_body_rates(euler, rate_sp_euler)
        rates = euler_rates_to_body_rates(euler, (qdot[0], qdot[1], qdot[2]))
        rate_err = [rate_sp[j] - rates[j] for j in range(3)]
        ang_acc = self._pid(rate_err, g.rate_p, g.rate_i, g.rate_d, self._i_rate,
                            self._prev_rate_err, dt, hold)
        self._prev_rate_err = rate_err
        m, inertia = self.model.mass, self.model.inertia
        r = rotation(*euler)
        f = (m * acc[0], m * acc[1], m * (acc[2] + self.model.g))
        wrench: Vec6 = [inertia[0] * ang_acc[0], inertia[1] * ang_acc[1], inertia[2] * ang_acc[2],
                        r[0][0] * f[0] + r[0][1] * f[1] + r[0][2] * f[2],
                        r[1][0] * f[0] + r[1][1] * f[1] + r[1][2] * f[2],
                        r[2][0] * f[0] + r[2][1] * f[1] + r[2][2] * f[2]]
        u = self.model.wrench_to_input(wrench)
        alloc = allocate(u, self.model, euler, self.limits)
        edot = [a - b for a, b in zip(qdot, qd_dot, strict=True)]
        q_norm = sum((edot[j] + e[j]) ** 2 for j in range(6)) ** 0.5
        return ControlOutput(alloc.command, alloc.u, tuple(e), q_norm, (), alloc.saturated,
                             (alloc.torque_scale, alloc.force_scale))
