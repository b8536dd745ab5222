"""Whether an airframe can fly a mission's reference within its actuator limits, with margin.

:func:`mission_feasibility` samples the whole reference (take-off, transitions, holds, helix,
waypoints, landing) every :data:`SAMPLE_STEP_S` and at every segment's ends, and at each
sample computes the set-points that follow the reference exactly
(:func:`autopilot.control.trim.reference_trim`, on the given airframe's model). The
reference's velocity and acceleration are included, not only its attitude: the take-off's
climb asks a few per cent more thrust than hover, and with it more lateral tilt where the
pivots are off the centre of mass. Each sample is measured against the margined limits
(:func:`autopilot.control.trim.margin`); the worst one binds.

Ground contact is ignored (the gear carries part of the weight at the take-off's start and
the landing's end): at lift-off the ducts carry all of it, which the samples include.

The airframe is the one flown. A campaign passes its perturbed plant (centre of mass, mass,
drag torque ratio c); the controller flies the mission's nominal model whatever the plant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from autopilot.control.model import ControlModel
from autopilot.control.trim import (
    THRUST_SHARE,
    TILT_MARGIN_DEG,
    Margin,
    hover_trim,
    margin,
    reference_trim,
)
from autopilot.mission.schema import Mission
from autopilot.types import Vec3
from autopilot.vehicle.airframe import Airframe

SAMPLE_STEP_S = 0.25  # s between samples of the reference; a minimum-jerk transition of a few
# seconds changes its attitude by a few per cent of the move per sample


@dataclass(frozen=True)
class Feasibility:
    """The worst sample of a mission's reference against the margined actuator limits."""

    feasible: bool  # every sample within the margins
    ratio: float  # need over margined limit at the worst sample (<= 1: feasible)
    binding: Margin  # the actuator that binds there
    t: float  # s, mission time of the worst sample
    segment: str  # kind of the segment it lies in (Mission.segment_kinds)
    attitude_deg: Vec3  # deg, the reference's roll, pitch, yaw there

    def text(self) -> str:
        """``beta2 55.1 deg of 50 deg at takeoff, t 3.2 s, roll/pitch 0.0/0.0 deg``."""
        roll, pitch, _ = self.attitude_deg
        return (f"{self.binding.text()} at {self.segment}, t {self.t:.1f} s, roll/pitch "
                f"{roll:.1f}/{pitch:.1f} deg")


def _times(duration: float, step: float) -> list[float]:
    n = max(1, math.ceil(duration / step))
    return [duration * k / n for k in range(n + 1)]


def mission_feasibility(mission: Mission, airframe: Airframe, *,
                        tilt_margin_deg: float = TILT_MARGIN_DEG,
                        thrust_share: float = THRUST_SHARE, dynamic: bool = True,
                        step_s: float = SAMPLE_STEP_S) -> Feasibility:
    """The worst need over margined limit along ``mission``'s reference, flown by ``airframe``.

    Parameters
    ----------
    mission : Mission
        Its trajectory is sampled (the reference as written, from its ``initial`` pose).
    airframe : Airframe
        The vehicle that flies it (a campaign's perturbed plant).
    tilt_margin_deg, thrust_share : float
        The margins (:func:`autopilot.control.trim.margin`); 0 and 1 measure against the
        actuator ranges themselves.
    dynamic : bool
        Include the reference's velocity and acceleration (True) or only hover trim at each
        sampled attitude (False).
    step_s : float
        Sample spacing [s].
    """
    model = ControlModel(airframe)
    traj = mission.trajectory
    worst: Feasibility | None = None
    for i, seg in enumerate(traj.segments):
        for tau in _times(seg.duration, step_s):
            ref = seg.at(tau)
            if dynamic:
                cmd = reference_trim(model, ref)
            else:
                cmd = hover_trim(airframe, *ref.attitude).command
            m = margin(cmd, airframe, tilt_margin_deg, thrust_share)
            if worst is None or m.ratio > worst.ratio:
                att = tuple(math.degrees(a) for a in ref.attitude)
                worst = Feasibility(m.ratio <= 1.0, m.ratio, m, traj.starts[i] + tau,
                                    mission.segment_kinds[i], (att[0], att[1], att[2]))
    assert worst is not None  # a trajectory has at least one segment
    return worst


__all__ = ["SAMPLE_STEP_S", "THRUST_SHARE", "TILT_MARGIN_DEG", "Feasibility",
           "mission_feasibility"]
