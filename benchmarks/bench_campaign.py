"""In-process flight speed and campaign throughput (README, Campaigns).

1. One in-process flight (:mod:`harness.inprocess`) of a 20 s mission on one core: the real-time
   factor, median over ``--repeats`` flights (target >= 40x).
2. A campaign of ``--runs`` runs of that mission (the shipped spec's perturbations, one law)
   with 1 and with 2 worker processes: runs per second, the 1 -> 2 worker scaling, and what
   1000 runs take on 2 workers (target under 5 min) and on a 64-core Dask cluster,
   extrapolated from the measured per-run cost (perfect scaling assumed over the cluster; the
   measured 1 -> 2 efficiency is printed beside it).

The 20 s mission is pitch_hover_30 shortened: take-off 3 s, 30 deg hold 8 s (4 s transition),
level out 3 s and land 3 s; with touchdown detection a flight is about 20 s of simulation time.

Usage: ``python benchmarks/bench_campaign.py [--repeats 3] [--runs 16]``. Prints one JSON
line, then one human-readable line. Run it on a quiet machine.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import tempfile
import time
from pathlib import Path

import yaml

from autopilot.mission.schema import load_mission
from harness.campaign import load_campaign, run_campaign
from harness.inprocess import fly_in_process
from sitl.plant import Plant
from sitl.scenario import SimConfig

ROOT = Path(__file__).resolve().parents[1]
TARGET_RTF = 40.0  # x real time, one core
TARGET_1000_S = 300.0  # s, 1000 runs x 20 s on 2 workers


def short_mission(folder: Path) -> Path:
    """pitch_hover_30 cut to about 20 s of flight."""
    data = yaml.safe_load((ROOT / "mission_files" / "pitch_hover_30.yaml").read_text())
    data["name"] = "pitch_hover_30_20s"
    data["segments"] = [
        {"takeoff": {"altitude_m": 2.0, "duration_s": 3.0}},
        {"hold": {"position_m": [0.0, 0.0, -2.0], "attitude_deg": [0.0, 30.0, 0.0],
                  "transition_s": 4.0, "duration_s": 8.0}},
        {"land": {"duration_s": 3.0, "level_s": 3.0}},
    ]
    path = folder / "pitch_hover_30_20s.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def flight_rtf(mission_path: Path, repeats: int) -> tuple[float, float]:
    """Median real-time factor and simulated seconds of one in-process flight."""
    factors, sim_s = [], 0.0
    for _ in range(repeats):
        mission = load_mission(mission_path)
        plant = Plant(mission.airframe, SimConfig.from_mission(mission_path))
        w0 = time.perf_counter()
        r = fly_in_process(mission, plant)
        factors.append(r.sim_time_s / (time.perf_counter() - w0))
        sim_s = r.sim_time_s
    return statistics.median(factors), sim_s


def campaign_rate(spec_path: Path, runs: int, workers: int, folder: Path) -> float:
    """Runs per second of a fresh campaign of ``runs`` runs on ``workers`` processes."""
    spec = load_campaign(spec_path, runs)
    w0 = time.perf_counter()
    run_campaign(spec, folder, workers=workers, restart=True, make_plots=False)
    return runs / (time.perf_counter() - w0)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--runs", type=int, default=16)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        mission = short_mission(folder)
        shipped = yaml.safe_load((ROOT / "campaigns" / "pitch_hover_30.yaml").read_text())
        shipped.update(mission=str(mission), laws={"adaptive": {}})
        spec = folder / "spec.yaml"
        spec.write_text(yaml.safe_dump(shipped))
        rtf, sim_s = flight_rtf(mission, args.repeats)
        rate1 = campaign_rate(spec, args.runs, 1, folder / "w1")
        rate2 = campaign_rate(spec, args.runs, 2, folder / "w2")
    per_run_s = 1.0 / rate1  # s of one core per run, pool overhead included
    out = {
        "python": platform.python_version(), "flight_sim_s": sim_s,
        "in_process_rtf_median": rtf, "target_rtf": TARGET_RTF,
        "runs": args.runs, "runs_per_s_1_worker": rate1, "runs_per_s_2_workers": rate2,
        "scaling_1_to_2": rate2 / rate1, "per_run_core_s": per_run_s,
        "campaign_1000_runs_2_workers_s": 1000 / rate2, "target_1000_s": TARGET_1000_S,
        "campaign_1000_runs_64_cores_s": 1000 * per_run_s / 64,
    }
    print(json.dumps(out))
    print(f"in-process flight {rtf:.1f}x real time (target {TARGET_RTF:g}x); campaign "
          f"{rate1:.2f} runs/s on 1 worker, {rate2:.2f} on 2 ({rate2 / rate1:.2f}x): 1000 runs "
          f"x {sim_s:.0f} s in {1000 / rate2 / 60:.1f} min on 2 workers (target "
          f"{TARGET_1000_S / 60:g} min), about {1000 * per_run_s / 64:.0f} s on 64 cores")


if __name__ == "__main__":
    main()
