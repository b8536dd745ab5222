"""The six actuators of the plant: first-order lag, slew-rate and range limits, fan speeds.

The actuators are, in this order, the duct thrusts T1, T2 [N], the longitudinal tilts alpha1,
alpha2 [rad] and the lateral tilts beta1, beta2 [rad]; duct 1 is the right duct, 2 the left.
Their limits are the airframe's :class:`~autopilot.vehicle.airframe.ActuatorLimits`. Each step
an actuator follows its set-point by the exact discretisation of its first-order lag, the
change is slew-limited, then the result clipped to the range (:func:`lag_slew_clip`). The fan
speed follows from the thrust, T = k_t w^2 (:func:`fan_speed`).

:class:`Actuators` holds the actuator state and forms, each step, the actuator inputs of
:func:`sitl.dynamics.actuator_loads` (:data:`LoadInputs`); :meth:`Actuators.inputs_at` forms
the same inputs from any :class:`~sitl.plant_state.PlantState`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from autopilot.types import ActuatorCommand
from autopilot.vehicle.airframe import Airframe
from sitl.plant_state import PlantState

# (states [N, rad], rates [N/s, rad/s], tilt accelerations (alpha1, alpha2, beta1, beta2)
# [rad/s^2], fan speeds [rad/s], fan accelerations [rad/s^2]), as actuator_loads takes them
LoadInputs = tuple[Sequence[float], Sequence[float], tuple[float, ...], tuple[float, float],
                   tuple[float, float]]


def fan_speed(thrust: float, k_t: float) -> float:
    """Fan speed w = sqrt(T / k_t) [rad/s] of a thrust [N] (zero for T <= 0)."""
    return math.sqrt(max(thrust, 0.0) / k_t)


def lag_slew_clip(old: Sequence[float], cmd: Sequence[float], lo: Sequence[float],
                  hi: Sequence[float], max_step: Sequence[float],
                  decay: Sequence[float]) -> list[float]:
    """One step of each actuator towards its set-point.

    Parameters
    ----------
    old, cmd : sequence of float
        Actuator states and set-points [N, rad].
    lo, hi : sequence of float
        Range of each actuator [N, rad].
    max_step : sequence of float
        Largest change in one step, slew rate times the step [N, rad].
    decay : sequence of float
        exp(-dt / tau) of each first-order lag (0 for no lag).

    Returns
    -------
    list of float
        The actuator states after the step.
    """
    new = []
    for j in range(len(old)):
        x = old[j]
        d = cmd[j] + (x - cmd[j]) * decay[j] - x
        if d > max_step[j]:
            d = max_step[j]
        elif d < -max_step[j]:
            d = -max_step[j]
        x += d
        new.append(hi[j] if x > hi[j] else lo[j] if x < lo[j] else x)
    return new


class Actuators:
    """Actuator states, rates, set-points and fan speeds of the two ducts.

    Parameters
    ----------
    airframe : Airframe
        Actuator limits and the thrust coefficient k_t.
    dt : float
        Physics step [s].
    dynamics : bool
        False makes the actuators follow their set-points within one step (no lag, no slew).

    Attributes
    ----------
    state : list of float
        T1, T2, alpha1, alpha2, beta1, beta2 now [N, rad].
    rate : list of float
        Their rates over the last step [N/s, rad/s].
    setpoint : list of float
        The clipped set-points being tracked [N, rad].
    fan : list of float
        Fan speeds now [rad/s].
    """

    def __init__(self, airframe: Airframe, dt: float, dynamics: bool = True) -> None:
        self.k_t = airframe.k_t
        self.dt = dt
        self.dynamics = dynamics
        lims = (airframe.thrust, airframe.thrust, airframe.alpha, airframe.alpha,
                airframe.beta, airframe.beta)
        self.lo = [lim.minimum for lim in lims]
        self.hi = [lim.maximum for lim in lims]
        self.max_step = [lim.rate * dt for lim in lims]
        self.decay = [math.exp(-dt / lim.time_constant) if lim.time_constant > 0 else 0.0
                      for lim in lims]
        self.reset()

    def reset(self) -> None:
        """Fans stopped, ducts centred, set-points zero."""
        self.state = [0.0] * 6
        self.rate = [0.0] * 6
        self.setpoint = [0.0] * 6
        self.fan = [0.0, 0.0]

    def hold(self, state: Sequence[float], rate: Sequence[float]) -> None:
        """Set the actuator states and rates (not clipped) and hold them as set-points."""
        self.state = [float(v) for v in state]
        self.rate = [float(v) for v in rate]
        self.setpoint = list(self.state)
        self.fan = [fan_speed(self.state[0], self.k_t), fan_speed(self.state[1], self.k_t)]

    def set_command(self, cmd: ActuatorCommand) -> None:
        """Set the set-points (physical units), clipped to the airframe ranges.

        Raises
        ------
        ValueError
            A set-point is NaN or infinite.
        """
        raw = (*cmd.thrust, *cmd.alpha, *cmd.beta)
        if not all(math.isfinite(v) for v in raw):
            raise ValueError(f"actuator command must be finite, got {cmd}")
        self.setpoint = [min(hi, max(lo, float(v)))
                         for v, lo, hi in zip(raw, self.lo, self.hi, strict=True)]

    @property
    def command(self) -> ActuatorCommand:
        """The clipped set-points being tracked."""
        c = self.setpoint
        return ActuatorCommand(thrust=(c[0], c[1]), alpha=(c[2], c[3]), beta=(c[4], c[5]))

    def step(self) -> LoadInputs:
        """Advance one step; return the actuator inputs held over it.

        With actuator dynamics the actuators ramp over the step, so the states and fan speeds
        held are the midpoints; rates and accelerations are the differences over the step.
        """
        old = self.state
        cmd = self.setpoint
        if self.dynamics:
            new = lag_slew_clip(old, cmd, self.lo, self.hi, self.max_step, self.decay)
        else:
            new = list(cmd)
        inv_dt = 1.0 / self.dt
        rate = [(new[j] - old[j]) * inv_dt for j in range(6)]
        prev = self.rate
        acc = ((rate[2] - prev[2]) * inv_dt, (rate[3] - prev[3]) * inv_dt,
               (rate[4] - prev[4]) * inv_dt, (rate[5] - prev[5]) * inv_dt)
        w_old = self.fan
        w_new = [fan_speed(new[0], self.k_t), fan_speed(new[1], self.k_t)]
        mid: Sequence[float]
        if self.dynamics:
            mid = [0.5 * (old[j] + new[j]) for j in range(6)]
            fan = (0.5 * (w_old[0] + w_new[0]), 0.5 * (w_old[1] + w_new[1]))
        else:
            mid, fan = new, (w_new[0], w_new[1])
        dfan = ((w_new[0] - w_old[0]) * inv_dt, (w_new[1] - w_old[1]) * inv_dt)
        self.state, self.rate, self.fan = new, rate, w_new
        return mid, rate, acc, fan, dfan

    def inputs_at(self, s: PlantState, alpha_accel: tuple[float, float],
                  beta_accel: tuple[float, float],
                  fan_accel: tuple[float, float] | None) -> LoadInputs:
        """The actuator inputs of any truth state, for evaluating the loads there.

        Parameters
        ----------
        s : PlantState
            Actuator states and rates.
        alpha_accel, beta_accel : (float, float)
            Tilt accelerations [rad/s^2].
        fan_accel : (float, float), optional
            Fan accelerations [rad/s^2]; from ``thrust_rate`` when omitted.
        """
        act = [float(v) for v in (*s.thrust, *s.alpha, *s.beta)]
        rate = [float(v) for v in (*s.thrust_rate, *s.alpha_rate, *s.beta_rate)]
        acc = (float(alpha_accel[0]), float(alpha_accel[1]),
               float(beta_accel[0]), float(beta_accel[1]))
        fan = (fan_speed(act[0], self.k_t), fan_speed(act[1], self.k_t))
        if fan_accel is None:
            # w = sqrt(T / k_t) -> w' = T' / (2 k_t w)
            k_t = self.k_t
            fan_accel = (rate[0] / (2.0 * k_t * fan[0]) if fan[0] > 0.0 else 0.0,
                         rate[1] / (2.0 * k_t * fan[1]) if fan[1] > 0.0 else 0.0)
        return act, rate, acc, fan, (float(fan_accel[0]), float(fan_accel[1]))
