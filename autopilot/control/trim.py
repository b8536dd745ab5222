"""Hover trim: actuator set-points that hold a wanted attitude at rest, and whether they fit.

At rest (q' = 0, nu = 0) the law's command (4.23) reduces to u = N^-1 R_f^-1 G: the body
force that carries the weight, with zero torque.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.control.allocation import feasible, split
from autopilot.control.model import ControlModel
from autopilot.frames import flip
from autopilot.types import ActuatorCommand
from autopilot.vehicle.airframe import Airframe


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
