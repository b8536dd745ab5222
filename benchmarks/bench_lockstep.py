"""Lockstep closed loop over UDP vs the bare UDP ping-pong between two Python processes.

Run: ``python benchmarks/bench_lockstep.py [--repeats N]``. Prints one JSON line, then a
summary. Both numbers come from the same run on the same machine:

* lockstep: ``dualduct sim mission_files/pitch_hover_30.yaml`` (250 Hz control, SITL child in
  lockstep), real-time factor = simulated time / wall time of the whole run, and the wall
  time per control period;
* ping-pong: one UDP datagram of a state's size echoed by a second Python process, median
  round trip; a control period needs at least one such round trip.
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ECHO = """
import socket, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 0))
print(s.getsockname()[1], flush=True)
while True:
    data, addr = s.recvfrom(2048)
    if data == b"stop":
        break
    s.sendto(data, addr)
"""


def ping_pong(rounds: int = 20000) -> float:
    """Median round trip [us] of a 100-byte datagram through an echo process."""
    child = subprocess.Popen([sys.executable, "-c", ECHO], stdout=subprocess.PIPE, text=True)
    port = int(child.stdout.readline())
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(("127.0.0.1", port))
    payload = b"x" * 100
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        s.send(payload)
        s.recv(2048)
        times.append(time.perf_counter() - t0)
    s.send(b"stop")
    child.wait(timeout=10)
    return statistics.median(times) * 1e6


def lockstep(mission: Path) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        r = subprocess.run([sys.executable, "-m", "autopilot", "sim", str(mission), "--json",
                            "--log", tmp], capture_output=True, text=True, cwd=ROOT)
        summary = json.loads(r.stdout)
    ticks = summary["sim_time_s"] * summary["rate_hz"]
    return {"realtime_factor": summary["realtime_factor"],
            "period_us": summary["wall_time_s"] / ticks * 1e6,
            "controller_step_median_us": summary["metrics"]["controller_step_median_us"]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    mission = ROOT / "mission_files" / "pitch_hover_30.yaml"
    runs = [lockstep(mission) for _ in range(args.repeats)]
    rtt = ping_pong()
    rtf = statistics.median(r["realtime_factor"] for r in runs)
    period = statistics.median(r["period_us"] for r in runs)
    step = statistics.median(r["controller_step_median_us"] for r in runs)
    print(json.dumps({"benchmark": "lockstep", "control_rate_hz": 250,
                      "realtime_factor_median": rtf, "wall_per_period_us_median": period,
                      "controller_step_us_median": step, "udp_ping_pong_us_median": rtt,
                      "period_over_ping_pong": period / rtt, "repeats": args.repeats}))
    print(f"lockstep 250 Hz: {rtf:.1f}x real time ({period:.0f} us wall per 4 ms period, "
          f"controller {step:.0f} us); bare UDP ping-pong {rtt:.0f} us; "
          f"period = {period / rtt:.1f} ping-pongs")


if __name__ == "__main__":
    main()
