"""Hover trim: actuator set-points that hold a wanted attitude at rest, and whether they fit.

At rest (q' = 0, nu = 0) the law's command (4.23) reduces to u = N^-1 R_f^-1 G: the body
force that carries the weight, with zero torque. :func:`reference_trim` is the same command
along a moving reference, u = N^-1 R_f^-1 (M q_d'' + C(q_d, q_d') q_d' + G): what the actuators
must give to follow it exactly.

:func:`margin` says how close set-points come to the actuator limits less a margin
(:data:`TILT_MARGIN_DEG`, :data:`THRUST_SHARE`): a trim inside the ranges but at their edge
leaves the controller nothing to correct errors and disturbances with.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.control.allocation import feasible, split
from autopilot.control.model import ControlModel
from autopilot.frames import flip, reference_to_thesis
from autopilot.types import ActuatorCommand, Reference
from autopilot.vehicle.airframe import ActuatorLimits, Airframe

TILT_MARGIN_DEG = 10.0  # deg kept clear of each end of the alpha and beta ranges (default
# airframe: |beta| <= 50 of 60 deg, |alpha| <= 90 of 100 deg): the tilt the law has left to
# correct errors about trim; beta is also the pitch channel's only torque (SPEC 6)
THRUST_SHARE = 0.9  # share of each duct's maximum thrust a trim may use (54 of 60 N)


@dataclass(frozen=True)
class Trim:
    """Hover trim at one attitude."""

    airframe: str
    attitude_deg: tuple[float, float, float]  # (roll, pitch, yaw), FRD/NED convention
    command: ActuatorCommand
    u: tuple[float, ...]  # N, virtual input
    feasible: bool
    violations: tuple[str, ...]  # what is out of range, with needed value and limit
    pitch_authority: float  # N m, pitch torque available from opposite lateral tilts at trim

    def as_dict(self) -> dict:
        c = self.command
        return {
            "airframe": self.airframe,
            "attitude_deg": {"roll": self.attitude_deg[0], "pitch": self.attitude_deg[1],
                             "yaw": self.attitude_deg[2]},
            "thrust_n": list(c.thrust),
            "alpha_deg": [math.degrees(a) for a in c.alpha],
            "beta_deg": [math.degrees(b) for b in c.beta],
            "feasible": self.feasible,
            "violations": list(self.violations),
            "pitch_authority_n_m": self.pitch_authority,
        }


def hover_trim(airframe: Airframe, roll: float, pitch: float, yaw: float = 0.0) -> Trim:
    """Trim for hover at an attitude given in radians (NED/FRD convention).

    Parameters
    ----------
    airframe : Airframe
    roll, pitch, yaw : float
        Wanted attitude [rad], ZYX Euler angles, pitch positive nose-up.

    Returns
    -------
    Trim
    """
    model = ControlModel(airframe)
    phi, theta, psi = flip((roll, pitch, yaw))
    q = [phi, theta, psi, 0.0, 0.0, 0.0]
    u = model.virtual_input(q, [0.0] * 6, [0.0] * 6)
    cmd = split(u)
    violations = []
    tmax = airframe.thrust.maximum
    for i in range(2):
        if cmd.thrust[i] > tmax:
            violations.append(f"T{i + 1} needs {cmd.thrust[i]:.1f} N, limit {tmax:.1f} N "
                              f"({cmd.thrust[i] / tmax:.1f}x)")
        for key, lim, val in (("alpha", airframe.alpha, cmd.alpha[i]),
                              ("beta", airframe.beta, cmd.beta[i])):
            if not lim.minimum <= val <= lim.maximum:
                violations.append(f"{key}{i + 1} needs {math.degrees(val):.1f} deg, range "
                                  f"{math.degrees(lim.minimum):.0f}..{math.degrees(lim.maximum):.0f}"
                                  " deg")
    authority = airframe.c * math.sin(airframe.beta.maximum) * (cmd.thrust[0] + cmd.thrust[1])
    ok = feasible(cmd, airframe)
    return Trim(airframe.name, (math.degrees(roll), math.degrees(pitch), math.degrees(yaw)), cmd,
                tuple(u), ok, tuple(violations), authority)


@dataclass(frozen=True)
class Margin:
    """How close actuator set-points come to their limits less the margins."""

    ratio: float  # worst need over its margined limit (<= 1: within the margins; inf: a tilt
    # whose margined range leaves no room on that side)
    actuator: str  # the one that binds: T1, T2, alpha1, alpha2, beta1 or beta2
    need: float  # its set-point [N for thrust, deg for tilts]
    limit: float  # its margined limit on the side of the need [N or deg]

    def text(self) -> str:
        """``beta2 55.1 deg of 50 deg`` (need of margined limit)."""
        unit = "N" if self.actuator.startswith("T") else "deg"
        return f"{self.actuator} {self.need:.1f} {unit} of {self.limit:.0f} {unit}"


def _tilt_ratio(value: float, lim: ActuatorLimits, margin_rad: float) -> tuple[float, float]:
    """Need over margined limit of one tilt, and that limit [rad] (zero tilt is level)."""
    limit = lim.maximum - margin_rad if value >= 0.0 else lim.minimum + margin_rad
    if limit * value > 0.0:
        return value / limit, limit
    inside = lim.minimum + margin_rad <= value <= lim.maximum - margin_rad  # value 0 or limit
    return (0.0 if inside else math.inf), limit  # on the wrong side of zero


def margin(command: ActuatorCommand, airframe: Airframe,
           tilt_margin_deg: float = TILT_MARGIN_DEG, thrust_share: float = THRUST_SHARE,
           ) -> Margin:
    """The worst ratio of a set-point to its margined limit, and which one it is.

    Thrust is measured against ``thrust_share`` of the maximum; each tilt against its range
    narrowed by ``tilt_margin_deg`` at both ends, on the side of its sign. ``tilt_margin_deg``
    0 and ``thrust_share`` 1 measure against the ranges themselves.
    """
    worst = Margin(-math.inf, "", 0.0, 0.0)
    tmax = thrust_share * airframe.thrust.maximum
    m = math.radians(tilt_margin_deg)
    for i in range(2):
        t = command.thrust[i]
        candidates = [(t / tmax if tmax > 0.0 else math.inf, f"T{i + 1}", t, tmax)]
        for key, lim, val in (("alpha", airframe.alpha, command.alpha[i]),
                              ("beta", airframe.beta, command.beta[i])):
            ratio, limit = _tilt_ratio(val, lim, m)
            candidates.append((ratio, f"{key}{i + 1}", math.degrees(val), math.degrees(limit)))
        for ratio, name, need, limit in candidates:
            if ratio > worst.ratio:
                worst = Margin(ratio, name, need, limit)
    return worst


def reference_trim(model: ControlModel, reference: Reference) -> ActuatorCommand:
    """The set-points that follow ``reference`` exactly on ``model``'s airframe, no errors:
    the law's command (4.23) with q = q_d, q' = q_d', nu = q_d'' (no limits applied)."""
    qd, qd_dot, qd_ddot = reference_to_thesis(reference)
    return split(model.virtual_input(qd, qd_dot, qd_ddot))
