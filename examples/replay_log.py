"""Replay a flight log through the controller (shadow mode) and compare the commands.

Shadow replay re-runs the controller on the log's state stream and compares what it commands
with what was logged: a log of our own flight reproduces every command to 1e-9. Without
``--log``, a short pitched hover is flown first with ``dualduct sim`` (the MAVLink SITL, in a
child process) into a temporary folder, and its ``autopilot.tlog`` is replayed.

Run from the repository root::

    python examples/replay_log.py [--log FLIGHT.tlog --mission MISSION.yaml]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

from autopilot.analysis.replay import compare_commands, shadow
from autopilot.flight.metrics import tracking_metrics

ROOT = Path(__file__).resolve().parents[1]
SHORT = [{"takeoff": {"altitude_m": 1.0, "duration_s": 2.0}},  # a 10 s pitch_hover_30
         {"hold": {"position_m": [0.0, 0.0, -1.0], "attitude_deg": [0.0, 10.0, 0.0],
                   "transition_s": 1.5, "duration_s": 4.0}},
         {"land": {"duration_s": 3.0, "level_s": 1.0}}]


def fly_short(folder: Path) -> Path:
    """Fly the short mission in the SITL; returns the autopilot's tlog."""
    mission = yaml.safe_load((ROOT / "mission_files" / "pitch_hover_30.yaml").read_text())
    path = folder / "short_hover.yaml"
    path.write_text(yaml.safe_dump({**mission, "name": "short_hover", "segments": SHORT}))
    subprocess.run([sys.executable, "-m", "autopilot", "sim", str(path), "--log",
                    str(folder / "run"), "--json", "--no-report"], check=True,
                   stdout=subprocess.DEVNULL, timeout=300)
    return folder / "run" / "autopilot.tlog"  # its summary.json names the mission


def main() -> int:
    parser = argparse.ArgumentParser(description="Shadow-replay a log through the controller.")
    parser.add_argument("--log", type=Path, help="a tlog, ULog or DataFlash log")
    parser.add_argument("--mission", type=Path, help="the mission it flew (reference, law)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        run = shadow(args.log or fly_short(Path(tmp)), args.mission)
    c, m = compare_commands(run), tracking_metrics(run.mission, run.log)
    print(f"{run.mission.name}: {len(run.index)} states replayed, reference {run.reference}")
    print(f"compared = {c['compared']}, match {c.get('match')}")
    if c["compared"]:
        print(f"max_abs_diff_wire = {c['max_abs_diff_wire']:.3g}")
    print(f"rms_position_m = {m['rms_position_m']:.6g}")
    print(f"rms_attitude_deg = {m['rms_attitude_deg']:.6g}")
    return 0 if c.get("match", True) else 1


if __name__ == "__main__":
    raise SystemExit(main())
