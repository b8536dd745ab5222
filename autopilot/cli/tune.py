"""``dualduct tune MISSION --law L``: tune a law's gains on a small Monte Carlo set.

The tuning library is :mod:`harness.campaign.tuning` (imported in the command: it flies the
campaign engine's in-process runs). Writes ``controller.yaml`` (the tuned ``controller:`` keys,
ready to paste into a mission or a campaign's ``laws:``) and ``history.csv`` (every evaluation)
into ``--out``. Exit codes: 0 tuned, 2 bad input.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import yaml

from autopilot.cli.console import EXIT_BAD_INPUT, EXIT_OK, StatusLine
from autopilot.config import flag_number


def _tune(args: argparse.Namespace) -> int:
    try:
        from harness.campaign.tuning import TUNABLE, tune
    except ImportError:
        print("dualduct: tune needs the simulator (the sitl package)", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.law not in TUNABLE:
        print(f"dualduct: --law must be one of {', '.join(TUNABLE)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    mission = Path(args.mission)
    campaign = args.campaign
    if campaign is None:  # the shipped campaign of the mission, when there is one
        shipped = Path("campaigns") / f"{mission.stem}.yaml"
        campaign = str(shipped) if shipped.exists() else None
    start_block = None
    if args.start:
        from autopilot.config import load_yaml

        start_block = load_yaml(args.start)
        if not isinstance(start_block, dict):
            print(f"dualduct: {args.start}: not a controller block", file=sys.stderr)
            return EXIT_BAD_INPUT
    status = StatusLine(enabled=not args.json)

    def progress(k: int, c: float, best: float) -> None:
        status.show(f"tune {args.law}  evaluation {k:3d}/{args.budget}  cost {c:7.3f}  "
                    f"best {best:7.3f}", final=k >= args.budget)

    try:
        result = tune(mission, args.law, runs=args.runs, seed=args.seed, campaign=campaign,
                      budget=args.budget, workers=args.workers, start_block=start_block,
                      progress=progress)
    finally:
        status.close()
    out = Path(args.out or f"runs/tune-{mission.stem}-{args.law}")
    out.mkdir(parents=True, exist_ok=True)
    header = (f"# dualduct tune {mission} --law {args.law} --runs {args.runs} --seed "
              f"{args.seed} --budget {args.budget}"
              + (f" --campaign {campaign}" if campaign else "")
              + (f" --start {args.start}" if args.start else "")
              + f"\n# cost {result.start_cost:.3f} at the start, {result.best_cost:.3f} tuned; "
              "factors on the starting gains: "
              + ", ".join(f"{k} x{v:.2f}" for k, v in result.factors.items()) + "\n")
    (out / "controller.yaml").write_text(header + yaml.safe_dump(
        result.block, sort_keys=False, default_flow_style=None))
    with (out / "history.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(result.history[0]))
        writer.writeheader()
        writer.writerows(result.history)
    if args.json:
        print(json.dumps({"law": result.law, "block": result.block,
                          "start_cost": result.start_cost, "best_cost": result.best_cost,
                          "factors": result.factors, "evaluations": len(result.history),
                          "folder": str(out)}, indent=2))
    else:
        print(f"{args.law}: cost {result.start_cost:.3f} -> {result.best_cost:.3f} in "
              f"{len(result.history)} evaluations of {args.runs} runs")
        print(yaml.safe_dump({"controller": result.block}, sort_keys=False,
                             default_flow_style=None), end="")
        print(f"written to {out / 'controller.yaml'} (and history.csv)")
    return EXIT_OK


def add_tune(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("tune", help="tune a law's gains on a small Monte Carlo set",
                       description="Nelder-Mead on log-scale factors of the law's gain groups, "
                                   "minimising the cost of harness.campaign.tuning over a fixed "
                                   "set of perturbed in-process runs.")
    p.add_argument("mission", help="mission YAML (its controller: gives the starting gains)")
    p.add_argument("--law", required=True, help="pid, nominal, robust or adaptive")
    p.add_argument("--campaign", metavar="SPEC",
                   help="campaign spec whose parameters perturb the tuning set (default: "
                        "campaigns/MISSION.yaml when it exists, else only noise seeds vary)")
    p.add_argument("--runs", type=flag_number(1, 1000, integer=True), default=8, metavar="N",
                   help="draws in the tuning set (default 8)")
    p.add_argument("--seed", type=flag_number(0, 2**31 - 1, integer=True), default=7,
                   metavar="N", help="seed of the tuning set; keep it apart from the "
                                     "comparison's (default 7)")
    p.add_argument("--budget", type=flag_number(2, 10000, integer=True), default=30,
                   metavar="N", help="cost evaluations (default 30)")
    p.add_argument("--workers", type=flag_number(1, 256, integer=True), metavar="N",
                   help="local worker processes (default: every core)")
    p.add_argument("--start", metavar="BLOCK",
                   help="controller.yaml of an earlier tuning to start from (keys over the "
                        "mission's controller:)")
    p.add_argument("--out", metavar="DIR", help="default runs/tune-MISSION-LAW")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_tune)
