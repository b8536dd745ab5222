"""Median time of one control step: model + adaptive law + allocation (and other laws).

Run: ``python benchmarks/bench_controller.py`` (prints one JSON line, then a summary).
The state varies every step (a pitched hover with noise) so nothing is cached between calls.
"""

from __future__ import annotations

import json
import math
import statistics
import time
from pathlib import Path

import numpy as np

from autopilot.config import Section, load_yaml
from autopilot.control.laws import controller_config, make_controller
from autopilot.control.model import ControlModel
from autopilot.types import Reference, VehicleState
from autopilot.vehicle.airframe import load_airframe

ROOT = Path(__file__).resolve().parents[1]
STEPS = 20000
REPEATS = 7


def main() -> None:
    model = ControlModel(load_airframe("default"))
    results = {}
    rng = np.random.default_rng(0)
    noise = rng.normal(0.0, 0.01, (STEPS, 12))
    states = [VehicleState(k * 0.004, (n[0], n[1], -2.0 + n[2]), (n[3], n[4], n[5]),
                           (n[6], math.radians(30) + n[7], n[8]), (n[9], n[10], n[11]))
              for k, n in enumerate(noise)]
    ref = Reference(position=(0.0, 0.0, -2.0), attitude=(0.0, math.radians(30), 0.0))
    flight = load_yaml(ROOT / "mission_files" / "pitch_hover_30.yaml")["controller"]
    bare = {**flight, "accel_filter_hz": 0, "rate_limits": False}
    for law, block in (("adaptive", flight),  # the flight configuration, per channel
                       ("adaptive-unfiltered", bare),  # the same without filter and slew box
                       ("adaptive-scalar", {"law": "adaptive", "adaptive": {"form": "scalar"}}),
                       ("nominal", {"law": "nominal"}), ("pid", {"law": "pid"})):
        cfg = controller_config(Section(block, "bench"))
        controller = make_controller(cfg, model)
        per_step = []
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            for s in states:
                controller.update(s.t, s, ref)
            per_step.append((time.perf_counter() - t0) / STEPS * 1e6)
        results[law] = statistics.median(per_step)
    print(json.dumps({"benchmark": "controller_step", "unit": "us", "median": results}))
    for law, us in results.items():
        print(f"{law:16s} median {us:6.1f} us per control step ({REPEATS} runs of {STEPS})")


if __name__ == "__main__":
    main()
