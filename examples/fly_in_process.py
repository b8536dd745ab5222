"""Fly a shipped mission in this process and print its metrics.

The in-process engine (``harness.inprocess.fly_in_process``) runs the simulated vehicle and the
autopilot's control step in one process, without sockets, period for period as the lockstep
MAVLink flight of ``dualduct sim`` does: its metrics are that flight's.

Run from the repository root (a 48 s mission flies in a few seconds)::

    python examples/fly_in_process.py [--mission mission_files/helix.yaml]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from autopilot.mission.schema import load_mission
from harness.inprocess import fly_in_process
from sitl.plant import Plant
from sitl.scenario import SimConfig

ROOT = Path(__file__).resolve().parents[1]
SHOWN = ("rms_position_m", "max_position_m", "rms_attitude_deg", "tilt_rate_rms_share")


def main() -> int:
    parser = argparse.ArgumentParser(description="Fly a mission in process, print its metrics.")
    parser.add_argument("--mission", type=Path,
                        default=ROOT / "mission_files" / "pitch_hover_30.yaml")
    args = parser.parse_args()
    mission = load_mission(args.mission)
    # the plant reads the file's sim: and initial: blocks (effects, sensors, seed)
    plant = Plant(mission.airframe, SimConfig.from_mission(args.mission))
    result = fly_in_process(mission, plant)
    print(f"{mission.name}: {result.reason}, {result.sim_time_s:.1f} s flown in "
          f"{result.wall_time_s:.1f} s, {'passed' if result.passed else 'FAILED'}")
    for key in SHOWN:
        print(f"{key} = {result.metrics[key]:.6g}")
    for failure in result.failures:
        print(f"failure: {failure}")
    return 0 if result.passed else 1


if __name__ == "__main__":
    raise SystemExit(main())
