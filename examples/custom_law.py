"""Write a control law of your own and fly it in process.

This law keeps the thesis tracking structure (``autopilot.control.base``) with a rejection term
u2 of its own: integral action on the composite error Q, frozen while the allocation saturates
or the vehicle stands on the ground. A whole law (``update``, ``reset``) flies the same way:
``autopilot/control/law_template.py`` states that interface with its units.

Run from the repository root::

    python examples/custom_law.py [--mission FILE] [--ki 0.5]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from autopilot.control.base import TrackingController
from autopilot.control.model import ControlModel
from autopilot.mission.schema import load_mission
from harness.inprocess import fly_in_process
from sitl.plant import Plant
from sitl.scenario import SimConfig

ROOT = Path(__file__).resolve().parents[1]


class IntegralTerm:
    """u2 = -ki * integral of Q dt, per channel (rad/s^2, m/s^2), thesis order."""

    integral: list[float]  # of Q dt per channel [rad, m]
    t: float  # s, mission time of the last step

    def __init__(self, ki: float) -> None:
        self.ki = ki  # 1/s
        self.reset()

    def u2(self, t: float, q_err: list[float], q: list[float], segment: int) -> list[float]:
        return [-self.ki * s for s in self.integral]

    def adapt(self, t: float, q_err: list[float], q: list[float], saturated: bool,
              on_ground: bool = False) -> None:
        dt, self.t = t - self.t, t  # s, since the last step
        if not (saturated or on_ground):  # no wind-up against the limits or the ground
            self.integral = [s + x * dt for s, x in zip(self.integral, q_err, strict=True)]

    def estimate(self) -> tuple[float, ...]:
        return ()  # no adaptive estimate to log

    def reset(self) -> None:
        self.integral, self.t = [0.0] * 6, 0.0


def main() -> int:
    parser = argparse.ArgumentParser(description="Fly a custom law in process.")
    parser.add_argument("--mission", type=Path, default=ROOT / "mission_files/pitch_hover_30.yaml")
    parser.add_argument("--ki", type=float, default=0.5, help="integral gain [1/s]")
    args = parser.parse_args()
    mission = load_mission(args.mission)
    c = mission.controller  # the mission's gains and nu filter, our u2
    law = TrackingController("integral", ControlModel(mission.airframe), list(c.l1),
                             list(c.l2), IntegralTerm(args.ki),
                             accel_filter_hz=list(c.accel_filter_hz))
    plant = Plant(mission.airframe, SimConfig.from_mission(args.mission))
    result = fly_in_process(mission, plant, controller=law)
    print(f"{mission.name} with law {law.name}: {result.reason}, "
          f"{'passed' if result.passed else 'FAILED'} {' '.join(result.failures)}")
    print("\n".join(f"{k} = {result.metrics[k]:.6g}" for k in ("rms_position_m",
                                                              "rms_attitude_deg")))
    return 0 if result.passed else 1


if __name__ == "__main__":
    raise SystemExit(main())
