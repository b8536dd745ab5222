"""Lockstep closed loop over UDP vs the bare UDP ping-pong between two Python processes.

Run: ``python benchmarks/bench_lockstep.py [--repeats N]``. Prints one JSON line, then a
summary. Every number comes from the same run on the same machine:

* lockstep: ``dualduct sim mission_files/pitch_hover_30.yaml`` (250 Hz control, SITL child in
  lockstep), real-time factor = simulated time / wall time of the whole run, and the wall
  time per control period; with the waits as configured (``--spin-wait auto``) and, as the
  baseline, with blocking waits (``--spin-wait off``);
* ping-pong: one UDP datagram of a state's size echoed by a second Python process, median
  round trip, both processes blocking in ``recv`` and both spinning on a non-blocking
  socket; a control period needs at least one such round trip;
* with the ``fast`` extra installed, the lockstep run again with the plant's integrator
  compiled by numba (``DUALDUCT_JIT=on``).
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from sitl.jit import JIT_ENV, compiled_rk4_step  # noqa: E402 - after the checkout's path

ECHO = """
import socket, sys
spin = sys.argv[1] == "spin"
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 0))
s.setblocking(not spin)
print(s.getsockname()[1], flush=True)
while True:
    try:
        data, addr = s.recvfrom(2048)
    except BlockingIOError:
        continue
    if data == b"stop":
        break
    s.sendto(data, addr)
"""


def ping_pong(spin: bool, rounds: int = 20000) -> float:
    """Median round trip [us] of a 100-byte datagram through an echo process.

    With ``spin`` both sides poll a non-blocking socket instead of sleeping in ``recv``.
    """
    child = subprocess.Popen([sys.executable, "-c", ECHO, "spin" if spin else "block"],
                             stdout=subprocess.PIPE, text=True)
    port = int(child.stdout.readline())
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.connect(("127.0.0.1", port))
    s.setblocking(not spin)
    payload = b"x" * 100
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        s.send(payload)
        while True:
            try:
                s.recv(2048)
                break
            except BlockingIOError:
                continue
        times.append(time.perf_counter() - t0)
    s.send(b"stop")
    child.wait(timeout=10)
    return statistics.median(times) * 1e6


def lockstep(mission: Path, spin: str, jit: bool = False) -> dict:
    """One ``dualduct sim`` run: real-time factor, wall time per period, controller step."""
    env = {**os.environ, JIT_ENV: "on" if jit else "off"}
    with tempfile.TemporaryDirectory() as tmp:
        r = subprocess.run([sys.executable, "-m", "autopilot", "sim", str(mission), "--json",
                            "--no-report", "--log", tmp, "--spin-wait", spin],
                           capture_output=True, text=True, cwd=ROOT, env=env)
        summary = json.loads(r.stdout)
    ticks = summary["sim_time_s"] * summary["rate_hz"]
    return {"realtime_factor": summary["realtime_factor"],
            "period_us": summary["wall_time_s"] / ticks * 1e6,
            "controller_step_median_us": summary["metrics"]["controller_step_median_us"]}


def _medians(runs: list[dict]) -> dict[str, float]:
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    mission = ROOT / "mission_files" / "pitch_hover_30.yaml"
    fast = _medians([lockstep(mission, "auto") for _ in range(args.repeats)])
    base = _medians([lockstep(mission, "off") for _ in range(args.repeats)])
    jit = _medians([lockstep(mission, "auto", jit=True) for _ in range(args.repeats)]) \
        if compiled_rk4_step() is not None else None  # also compiles into the cache first
    rtt_block, rtt_spin = ping_pong(spin=False), ping_pong(spin=True)
    print(json.dumps({"benchmark": "lockstep", "control_rate_hz": 250, "repeats": args.repeats,
                      "realtime_factor_median": fast["realtime_factor"],
                      "wall_per_period_us_median": fast["period_us"],
                      "controller_step_us_median": fast["controller_step_median_us"],
                      "baseline_blocking_waits_realtime_factor_median": base["realtime_factor"],
                      "baseline_blocking_waits_period_us_median": base["period_us"],
                      "udp_ping_pong_us_median": rtt_block,
                      "udp_ping_pong_spinning_us_median": rtt_spin,
                      "period_over_ping_pong": fast["period_us"] / rtt_block,
                      "period_over_spinning_ping_pong": fast["period_us"] / rtt_spin,
                      "jit_plant_realtime_factor_median":
                          jit["realtime_factor"] if jit else None,
                      "jit_plant_period_us_median": jit["period_us"] if jit else None,
                      "cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                      else os.cpu_count()}))
    print(f"lockstep 250 Hz: {fast['realtime_factor']:.1f}x real time "
          f"({fast['period_us']:.0f} us wall per 4 ms period, controller "
          f"{fast['controller_step_median_us']:.0f} us); blocking waits "
          f"{base['realtime_factor']:.1f}x ({base['period_us']:.0f} us); bare UDP ping-pong "
          f"{rtt_block:.0f} us blocking, {rtt_spin:.0f} us spinning; period = "
          f"{fast['period_us'] / rtt_block:.1f} / {fast['period_us'] / rtt_spin:.1f} ping-pongs")
    if jit:
        print(f"  with the numba plant (DUALDUCT_JIT=on): {jit['realtime_factor']:.1f}x real time "
              f"({jit['period_us']:.0f} us per period)")


if __name__ == "__main__":
    main()
