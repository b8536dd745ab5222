"""Median time of one 1 kHz SITL plant step with every effect on (README, Performance).

Effects: actuator dynamics and limits, gyroscopic and duct reaction moments, body drag, wind
(mean, a gust, Dryden turbulence), the disturbance d(t) on all six axes, ground contact.
The vehicle hovers near trim while actuators keep moving, so no branch is skipped.

Usage: ``python benchmarks/bench_plant.py [--steps N] [--airframe NAME]``. Prints one JSON
line, then one human-readable line, per integrator: pure Python, and numba's compilation of the
same source when the ``fast`` extra is installed.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import time

from autopilot.types import ActuatorCommand
from autopilot.vehicle.airframe import load_airframe
from sitl.jit import JIT_ENV, compiled_rk4_step
from sitl.plant import Plant
from sitl.scenario import (
    DisturbanceConfig,
    Gust,
    InitialState,
    SensorConfig,
    SimConfig,
    TurbulenceConfig,
    WindConfig,
)

TARGET_US = 20.0  # us; four 1 kHz steps of a 250 Hz period at 20x real time use 80 of its 200


def full_config() -> SimConfig:
    """Every effect on, with the disturbed missions' scaled disturbance (0.2 N m, 5 N, sin t)."""
    return SimConfig(
        wind=WindConfig(mean_m_s=(3.0, 1.0, 0.0),
                        gusts=(Gust(start_s=0.0, duration_s=1e6, amplitude_m_s=(1.0, 0.0, 0.0)),),
                        turbulence=TurbulenceConfig(sigma_m_s=(1.0, 1.0, 0.5))),
        disturbance=DisturbanceConfig(torque_n_m=(0.2, 0.2, 0.2), force_n=(5.0, 5.0, 5.0)),
        sensors=SensorConfig(attitude_noise_rad=0.002, latency_s=0.005),
        initial=InitialState(position_m=(0.0, 0.0, -10.0)),
    )


def run(steps: int, airframe_name: str, jit: bool = False) -> dict[str, float | int | str]:
    """Time ``steps`` single plant steps; return the statistics in microseconds.

    With ``jit`` the plant integrates with numba's compilation of the same RK4 (``sitl.jit``).
    """
    airframe = load_airframe(airframe_name)
    os.environ[JIT_ENV] = "on" if jit else "off"
    plant = Plant(airframe, full_config(), seed=1)
    plant.step(10)  # the first call compiles (or loads the cached compilation)
    hover = airframe.weight / 2
    per_step = []
    clock = time.perf_counter_ns
    for k in range(steps):
        if k % 4 == 0:  # a 250 Hz controller keeps the actuators moving
            wobble = 0.05 * math.sin(0.01 * k)
            plant.set_command(ActuatorCommand((hover * (1 + wobble), hover * (1 - wobble)),
                                              (wobble, -wobble), (wobble, wobble)))
        t0 = clock()
        plant.step()
        per_step.append(clock() - t0)
    block = 1000
    t0 = clock()
    plant.step(block)
    block_mean = (clock() - t0) / block
    median_us = statistics.median(per_step) / 1000.0
    return {
        "benchmark": "plant_step",
        "integrator": "numba" if jit else "python",
        "airframe": airframe_name,
        "rate_hz": plant.config.rate_hz,
        "steps": steps,
        "median_us": round(median_us, 2),
        "p90_us": round(statistics.quantiles(per_step, n=10)[-1] / 1000.0, 2),
        "block_mean_us": round(block_mean / 1000.0, 2),
        "target_us": TARGET_US,
        "meets_target": median_us <= TARGET_US,
        "realtime_factor": round(1e6 / plant.config.rate_hz / median_us, 1),
        "python": platform.python_version(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20000, help="timed steps (default 20000)")
    parser.add_argument("--airframe", default="default", help="airframe name or YAML path")
    args = parser.parse_args()
    results = [run(args.steps, args.airframe)]
    if compiled_rk4_step() is not None:  # the fast extra is installed: its figure beside
        results.append(run(args.steps, args.airframe, jit=True))
    for result in results:
        print(json.dumps(result))
    for result in results:
        print(f"plant step (1 kHz RK4, every effect on, {result['integrator']}): median "
              f"{result['median_us']} us, p90 {result['p90_us']} us, target {TARGET_US} us -> "
              f"{'met' if result['meets_target'] else 'NOT met'} "
              f"({result['realtime_factor']}x real time)")


if __name__ == "__main__":
    main()
