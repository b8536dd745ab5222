"""Control allocation: virtual input u -> duct thrusts and tilts within the actuator limits.

The inverse map (3.61)-(3.71), written stably: per duct F_i = (F_ix, F_iy, F_iz) in thesis body
axes, T_i = |F_i|, alpha_i = atan2(F_ix, F_iz), beta_i = atan2(F_iy, hypot(F_ix, F_iz)).

When the wanted wrench is infeasible the allocation degrades predictably instead of clipping
each output: first the force's deviation from the hover force (gravity compensation) is scaled
down, keeping the full attitude torque; if even the hover force with full torque is infeasible
the torque is scaled down; only a vehicle that cannot carry its own weight ends in plain clipping.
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


def feasible(cmd: ActuatorCommand, airframe: Airframe) -> bool:
    """True when every set-point lies inside the airframe's actuator ranges."""
    t, a, b = airframe.thrust, airframe.alpha, airframe.beta
    return (cmd.thrust[0] <= t.maximum and cmd.thrust[1] <= t.maximum
            and a.minimum <= cmd.alpha[0] <= a.maximum and a.minimum <= cmd.alpha[1] <= a.maximum
            and b.minimum <= cmd.beta[0] <= b.maximum and b.minimum <= cmd.beta[1] <= b.maximum)


def clip(cmd: ActuatorCommand, airframe: Airframe) -> ActuatorCommand:
    """Clamp each set-point to its range (the last resort)."""
    t, a, b = airframe.thrust, airframe.alpha, airframe.beta

    def c(x: float, lo: float, hi: float) -> float:
        return lo if x < lo else hi if x > hi else x

    return ActuatorCommand(
        thrust=(c(cmd.thrust[0], t.minimum, t.maximum), c(cmd.thrust[1], t.minimum, t.maximum)),
        alpha=(c(cmd.alpha[0], a.minimum, a.maximum), c(cmd.alpha[1], a.minimum, a.maximum)),
        beta=(c(cmd.beta[0], b.minimum, b.maximum), c(cmd.beta[1], b.minimum, b.maximum)),
    )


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


def _largest_feasible(u0: Vec6, u1: Vec6, airframe: Airframe) -> float:
    """Largest k in [0, 1] with u0 + k (u1 - u0) feasible, given u0 feasible (bisection)."""
    lo, hi = 0.0, 1.0
    du = [b - a for a, b in zip(u0, u1, strict=True)]
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        if feasible(split([a + mid * d for a, d in zip(u0, du, strict=True)]), airframe):
            lo = mid
        else:
            hi = mid
    return lo


def allocate(u: Vec6, model: ControlModel, attitude: tuple[float, float, float] | None = None,
             limits: bool = True) -> Allocation:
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

    Returns
    -------
    Allocation
    """
    airframe = model.airframe
    cmd = split(u)
    if not limits or feasible(cmd, airframe):
        return Allocation(cmd, tuple(u), False, 1.0, 1.0)
    w = model.input_to_wrench(u)
    f0 = hover_force(model, attitude or (0.0, 0.0, 0.0))
    hover_torque = model.wrench_to_input([w[0], w[1], w[2], f0[0], f0[1], f0[2]])
    if feasible(split(hover_torque), airframe):
        k = _largest_feasible(hover_torque, u, airframe)
        ub = [a + k * (b - a) for a, b in zip(hover_torque, u, strict=True)]
        return Allocation(split(ub), tuple(ub), True, 1.0, k)
    hover = model.wrench_to_input([0.0, 0.0, 0.0, f0[0], f0[1], f0[2]])
    if feasible(split(hover), airframe):
        k = _largest_feasible(hover, hover_torque, airframe)
        ub = [a + k * (b - a) for a, b in zip(hover, hover_torque, strict=True)]
        return Allocation(split(ub), tuple(ub), True, k, 0.0)
    clipped = clip(split(hover), airframe)
    return Allocation(clipped, tuple(join(clipped)), True, 0.0, 0.0)
