"""Run a small Monte Carlo campaign in process and read its results table.

A campaign flies one mission many times on perturbed plants (mass, gusts, ...; the controller
keeps the nominal model) and writes ``results.csv`` (one row per run and law) and
``summary.json`` into its folder. Here: a spec of three draws, written to a temporary folder.

Run from the repository root::

    python examples/small_campaign.py [--runs 3] [--workers 2]
"""

from __future__ import annotations

import argparse
import csv
import tempfile
from pathlib import Path

import yaml

from harness.campaign import load_campaign, run_campaign

ROOT = Path(__file__).resolve().parents[1]
SPEC = {"name": "small", "seed": 7,
        "mission": str(ROOT / "mission_files" / "pitch_hover_30.yaml"),
        "parameters": {"mass_scale": {"uniform": [0.9, 1.1]},  # plant mass / nominal
                       "gust_m_s": {"uniform": [0.0, 3.0]},  # m/s peak of a 1-cosine gust
                       "gust_start_s": {"value": 16.0}}}  # s, in the pitched hold


def main() -> int:
    parser = argparse.ArgumentParser(description="Run a small campaign, read its table.")
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2, help="processes flying the runs")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        spec_file = Path(tmp) / "small.yaml"
        spec_file.write_text(yaml.safe_dump({**SPEC, "runs": args.runs}))
        result = run_campaign(load_campaign(spec_file), Path(tmp) / "campaign",
                              workers=args.workers, make_plots=False)
        with open(result.folder / "results.csv", newline="") as table:
            rows = sorted(csv.DictReader(table), key=lambda row: int(row["index"]))
    print(f"{len(rows)} runs in {result.wall_time_s:.1f} s")
    for row in rows:
        print(f"run {row['index']} {row['law']}: mass_scale {float(row['mass_scale']):.3f}, "
              f"gust {float(row['gust_m_s']):.2f} m/s: rms_position_m = "
              f"{float(row['rms_position_m']):.6g}, rms_attitude_deg = "
              f"{float(row['rms_attitude_deg']):.6g}, passed {row['passed']}")
    return 0 if all(row["passed"] == "True" for row in rows) else 1


if __name__ == "__main__":
    raise SystemExit(main())
