"""Control allocation: virtual input u -> duct thrusts and tilts within the actuator limits.

The inverse map (3.61)-(3.71), written stably: per duct F_i = (F_ix, F_iy, F_iz) in thesis body
axes, T_i = |F_i|, alpha_i = atan2(F_ix, F_iz), beta_i = atan2(F_iy, hypot(F_ix, F_iz)).

When the wanted wrench is infeasible the allocation degrades predictably instead of clipping
each output: first the force's deviation from the hover force (gravity compensation) is scaled
down, keeping the full attitude torque; if even the hover force with full torque is infeasible
the torque is scaled down; only a vehicle that cannot carry its own weight ends in plain clipping.

Feasible means inside an :class:`ActuatorBox`: the actuator ranges, and with the previous
command and the control period also what each actuator can reach in one period at its slew
rate (rate-aware allocation), so a command never asks more of a servo than it can do and the
rate limit is met with the same priorities as the range limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.control.model import ControlModel, rotation
from autopilot.types import ActuatorCommand, Vec6
from autopilot.vehicle.airframe import Airframe

_BISECTION_STEPS = 12  # resolution 2^-12 of the kept fraction


@dataclass(frozen=True)
class Allocation:
    """Result of one allocation."""

    command: ActuatorCommand
    u: tuple[float, ...]  # N, the virtual input actually realised
    saturated: bool  # the wanted wrench was degraded
    torque_scale: float  # fraction of the wanted torque kept
    force_scale: float  # fraction of the wanted force deviation from hover kept


def split(u: Vec6) -> ActuatorCommand:
    """Inverse map (3.61)-(3.71): virtual input -> (T_i, alpha_i, beta_i), no limits."""
    f1x, f2x, f1z, f2z, f1y, f2y = u
    h1, h2 = math.hypot(f1x, f1z), math.hypot(f2x, f2z)
    return ActuatorCommand(
        thrust=(math.hypot(h1, f1y), math.hypot(h2, f2y)),
        alpha=(math.atan2(f1x, f1z), math.atan2(f2x, f2z)),
        beta=(math.atan2(f1y, h1), math.atan2(f2y, h2)),
    )


@dataclass(frozen=True)
class ActuatorBox:
    """Where each set-point may lie this step: (low, high) per actuator, in the order
    T1, T2, alpha1, alpha2, beta1, beta2 [N, N, rad, rad, rad, rad]."""

    low: tuple[float, ...]
    high: tuple[float, ...]
    origin: tuple[float, ...] | None = None  # N, a virtual input inside the box (the last
    # command), from which the allocation can always step toward the wanted one

    @classmethod
    def ranges(cls, airframe: Airframe) -> ActuatorBox:
        """The actuator ranges alone."""
        t, a, b = airframe.thrust, airframe.alpha, airframe.beta
        return cls((t.minimum, t.minimum, a.minimum, a.minimum, b.minimum, b.minimum),
                   (t.maximum, t.maximum, a.maximum, a.maximum, b.maximum, b.maximum))

    def contains(self, cmd: ActuatorCommand) -> bool:
        """True when every set-point lies inside the box."""
        lo, hi = self.low, self.high
        t, a, b = cmd.thrust, cmd.alpha, cmd.beta
        return (lo[0] <= t[0] <= hi[0] and lo[1] <= t[1] <= hi[1]
                and lo[2] <= a[0] <= hi[2] and lo[3] <= a[1] <= hi[3]
                and lo[4] <= b[0] <= hi[4] and lo[5] <= b[1] <= hi[5])

    def clip(self, cmd: ActuatorCommand) -> ActuatorCommand:
        """Clamp each set-point into the box (the last resort)."""
        x = [min(h, max(lo, v)) for v, lo, h in
             zip((*cmd.thrust, *cmd.alpha, *cmd.beta), self.low, self.high, strict=True)]
        return ActuatorCommand((x[0], x[1]), (x[2], x[3]), (x[4], x[5]))


class SlewLimit:
    """The last commanded set-points and their time, for rate-aware allocation.

    Parameters
    ----------
    airframe : Airframe
        Ranges and slew rates.
    enabled : bool
        False: :meth:`box` is always the ranges alone.
    """

    def __init__(self, airframe: Airframe, enabled: bool = True) -> None:
        self.enabled = enabled
        self._ranges = ActuatorBox.ranges(airframe)
        a, b = airframe.alpha.rate, airframe.beta.rate
        self._rates = (airframe.thrust.rate, airframe.thrust.rate, a, a, b, b)  # N/s, rad/s
        self._last: tuple[float, tuple[float, ...], tuple[float, ...]] | None = None

    def reset(self) -> None:
        """Forget the last command (the next step may go anywhere in the ranges)."""
        self._last = None

    def box(self, t: float) -> ActuatorBox:
        """Where the set-points may lie at time ``t`` [s]: the ranges intersected with what
        each actuator reaches from the last command (which the allocation kept inside the
        ranges) at its slew rate; an infinite rate leaves the range."""
        last = self._last
        if not self.enabled or last is None or t <= last[0]:
            return self._ranges
        dt = t - last[0]
        rng, prev, rates = self._ranges, last[1], self._rates
        return ActuatorBox(
            tuple([max(lo, x - r * dt) for lo, x, r in zip(rng.low, prev, rates, strict=True)]),
            tuple([min(hi, x + r * dt) for hi, x, r in zip(rng.high, prev, rates, strict=True)]),
            last[2])

    def record(self, t: float, cmd: ActuatorCommand, u: tuple[float, ...]) -> None:
        """The command sent at time ``t`` [s] and the virtual input ``u`` [N] it realises
        (nothing to keep while disabled: the control step calls this every period)."""
        if self.enabled:
            self._last = (t, (*cmd.thrust, *cmd.alpha, *cmd.beta), u)


def feasible(cmd: ActuatorCommand, airframe: Airframe) -> bool:
    """True when every set-point lies inside the airframe's actuator ranges."""
    return ActuatorBox.ranges(airframe).contains(cmd)


def join(cmd: ActuatorCommand) -> Vec6:
    """Forward map (3.32): (T_i, alpha_i, beta_i) -> virtual input u."""
    out = [0.0] * 6
    for i in range(2):
        t, a, b = cmd.thrust[i], cmd.alpha[i], cmd.beta[i]
        cb = math.cos(b)
        out[i] = t * math.sin(a) * cb
        out[2 + i] = t * math.cos(a) * cb
        out[4 + i] = t * math.sin(b)
    return out


def hover_force(model: ControlModel, attitude: tuple[float, float, float]) -> Vec6:
    """Body force [N] (thesis axes) that holds the weight at a thesis-frame attitude: R m g e_z."""
    r = rotation(*attitude)
    w = model.airframe.weight
    return [r[0][2] * w, r[1][2] * w, r[2][2] * w]


def _largest_feasible(u0: Vec6, u1: Vec6, box: ActuatorBox) -> float:
    """Largest k in [0, 1] with u0 + k (u1 - u0) in the box, given u0 in it (bisection)."""
    lo, hi = 0.0, 1.0
    du = [b - a for a, b in zip(u0, u1, strict=True)]
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        if box.contains(split([a + mid * d for a, d in zip(u0, du, strict=True)])):
            lo = mid
        else:
            hi = mid
    return lo


def allocate(u: Vec6, model: ControlModel, attitude: tuple[float, float, float] | None = None,
             limits: bool = True, box: ActuatorBox | None = None) -> Allocation:
    """Map a wanted virtual input to actuator set-points, degrading it when infeasible.

    Parameters
    ----------
    u : list of 6 float
        Wanted virtual input [F1x, F2x, F1z, F2z, F1y, F2y] [N], thesis body axes.
    model : ControlModel
        Gives N, N^-1 and the airframe limits.
    attitude : (phi, theta, psi), optional
        Thesis-frame attitude [rad]; the body force holding the weight there is the baseline
        kept when the wanted force must be scaled. Defaults to level.
    limits : bool
        False for ideal actuators (thesis reproduction): the inverse map only.
    box : ActuatorBox, optional
        Where the set-points may lie (e.g. :meth:`SlewLimit.box` for rate-aware
        allocation); default: the actuator ranges.

    Returns
    -------
    Allocation
    """
    cmd = split(u)
    if not limits:
        return Allocation(cmd, tuple(u), False, 1.0, 1.0)
    box = box or ActuatorBox.ranges(model.airframe)
    if box.contains(cmd):
        return Allocation(cmd, tuple(u), False, 1.0, 1.0)
    w = model.input_to_wrench(u)
    f0 = hover_force(model, attitude or (0.0, 0.0, 0.0))
    hover_torque = model.wrench_to_input([w[0], w[1], w[2], f0[0], f0[1], f0[2]])
    if box.contains(split(hover_torque)):
        k = _largest_feasible(hover_torque, u, box)
        ub = [a + k * (b - a) for a, b in zip(hover_torque, u, strict=True)]
        return Allocation(split(ub), tuple(ub), True, 1.0, k)
    if box.origin is not None and box.contains(split(list(box.origin))):
        # slew-limited: step from the last command toward full torque as far as the rates
        # allow; dropping to the zero-torque hover here would throw the attitude away
        k = _largest_feasible(list(box.origin), hover_torque, box)
        ub = [a + k * (b - a) for a, b in zip(box.origin, hover_torque, strict=True)]
        return Allocation(split(ub), tuple(ub), True, k, 0.0)
    hover = model.wrench_to_input([0.0, 0.0, 0.0, f0[0], f0[1], f0[2]])
    if box.contains(split(hover)):
        k = _largest_feasible(hover, hover_torque, box)
        ub = [a + k * (b - a) for a, b in zip(hover, hover_torque, strict=True)]
        return Allocation(split(ub), tuple(ub), True, k, 0.0)
    clipped = box.clip(split(hover))
    return Allocation(clipped, tuple(join(clipped)), True, 0.0, 0.0)
