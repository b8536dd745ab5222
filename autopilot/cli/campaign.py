"""``dualduct campaign``: a Monte Carlo campaign of one mission, locally or on a Dask cluster.

The campaign library is :mod:`harness.campaign` (imported here, in the command, so the autopilot
runs where the simulator is not installed). Exit codes: 0 the campaign ran (whatever its pass
rate) or the replayed run matched, 1 the replay differed, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
import textwrap
from typing import Any

from autopilot.cli.console import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK, StatusLine


class CampaignProgress(StatusLine):
    """``campaign  120/400 runs  failed 7  2.1 runs/s  ETA 2m13s`` while a campaign runs."""

    def __call__(self, done: int, total: int, failed: int, elapsed: float) -> None:
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else 0.0
        self.show(f"campaign {done:6d}/{total} runs  failed {failed:5d}  {rate:5.2f} runs/s  "
                  f"ETA {int(eta // 60)}m{int(eta % 60):02d}s", final=done >= total)


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{x:.1%}"


def _print_summary(summary: dict[str, Any], folder: str, flown: int, wall: float) -> None:
    for law, s in summary["laws"].items():
        lo, hi = s["pass_rate_ci95"]
        pos, att = s["rms_position_m"], s["rms_attitude_deg"]
        cm = {k: "-" if v is None else f"{v * 100:.2f}" for k, v in pos.items()}
        deg = {k: "-" if v is None else f"{v:.2f}" for k, v in att.items()}
        print(f"{law}: {s['passed']}/{s['runs']} passed ({_pct(s['pass_rate'])}, 95 % CI "
              f"{_pct(lo)}-{_pct(hi)})")
        _print_feasible(s)
        print(f"  RMS position [cm]  p50 {cm['p50']}  p90 {cm['p90']}  p95 {cm['p95']}  "
              f"max {cm['max']}")
        print(f"  RMS attitude [deg] p50 {deg['p50']}  p90 {deg['p90']}  p95 {deg['p95']}  "
              f"max {deg['max']}")
        worst = "; ".join(f"{w['index']} ({w['reason']})" for w in s["worst"][:3])
        print(f"  worst runs: {worst}")
        top = list(s["influence_on_pass_rate"].items())[:3]
        if top:
            print("  most influential (pass-rate spread over bins): "
                  + ", ".join(f"{k} {v:.2f}" for k, v in top))
    for p in summary["paired"]:
        diff = p["median_difference_m"]
        print(f"{p['a']} vs {p['b']}: {p['a']} has the smaller RMS position in "
              f"{_pct(p['a_better_share'])} of {p['runs']} draws (median difference "
              f"{'-' if diff is None else f'{diff * 100:+.2f} cm'})")
    _print_trim(summary.get("trim"))
    _print_adaptation(summary.get("adaptation", {}))
    print(f"  {flown} runs flown in {wall:.1f} s; results.csv, summary.json and plots in "
          f"{folder}")


def _print_feasible(s: dict[str, Any]) -> None:
    """One law's pass rate over the trim-feasible draws, and its aborts there."""
    f = s.get("trim_feasible")
    if f is None:
        return
    lo, hi = f["pass_rate_ci95"]
    print(f"  trim-feasible draws: {f['passed']}/{f['runs']} passed ({_pct(f['pass_rate'])}, "
          f"95 % CI {_pct(lo)}-{_pct(hi)}); {s['trim_infeasible']} infeasible "
          f"({s['trim_infeasible_passed']} passed), {s['trim_unknown']} unknown")
    aborts = s["loss_of_control_feasible"]
    if aborts:
        print(f"  loss-of-control aborts on trim-feasible draws: "
              f"{' '.join(str(i) for i in aborts)}")


def _print_trim(trim: dict[str, Any] | None) -> None:
    """The draws' feasibility and every infeasible draw, grouped by what binds."""
    if not trim:
        return
    m = trim["margins"]
    print(f"trim feasibility of the plant's draws (tilts {m['tilt_margin_deg']:g} deg inside "
          f"their ranges, thrust <= {m['thrust_share']:.0%} of the maximum; the reference's "
          f"{m['reference']} every {m['sample_step_s']:g} s): {trim['feasible']} of "
          f"{trim['draws']} draws feasible, {trim['infeasible']} infeasible, "
          f"{trim['unknown']} unknown")
    for kind, indices in trim["infeasible_by_limit"].items():
        print(textwrap.fill(" ".join(str(i) for i in indices), width=100,
                            initial_indent=f"  infeasible, {kind} ({len(indices)}): ",
                            subsequent_indent="    "))


def _print_adaptation(adaptation: dict[str, Any]) -> None:
    """Median estimate over the disturbance's bound per channel, and how far it fell after."""
    for law, kinds in adaptation.items():
        for kind, channels in kinds.items():
            if not any(c["runs"] for c in channels.values()):
                continue  # no injected disturbance: nothing to compare the estimate with
            print(f"{law}, {kind} disturbance, per channel (roll pitch yaw north east down), "
                  f"p50: rho_hat/bound {_medians(channels, 'settled_over_bound')}; after it "
                  f"stopped, rho_hat/settled {_medians(channels, 'after_over_settled')}")


def _medians(channels: dict[str, Any], key: str) -> str:
    return " ".join("-" if c[key][1] is None else f"{c[key][1]:.2f}" for c in channels.values())


def _replay(args: argparse.Namespace, spec: Any, folder: str) -> int:
    from harness.campaign.mavlink_replay import replay_run

    law = args.law or spec.law_names[0]
    if law not in spec.law_names:
        print(f"dualduct: --law must be one of {', '.join(spec.law_names)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if not 0 <= args.replay_run < spec.runs:
        print(f"dualduct: --replay-run must lie in 0..{spec.runs - 1}", file=sys.stderr)
        return EXIT_BAD_INPUT
    r = replay_run(spec, args.replay_run, law, f"{folder}/replay-{args.replay_run}-{law}")
    if args.json:
        print(json.dumps(r, indent=2, default=str))
    else:
        print(f"run {r['index']} ({law}) in process and over MAVLink lockstep SITL: "
              f"max metric difference {r['max_difference']:.3g} "
              f"({'match' if r['match'] else 'MISMATCH'})")
        print(f"  {'':18s} {'in process':>24}  {'MAVLink':>24}")
        for k, v in r["in_process"].items():
            print(f"  {k:18s} {v!s:>24}  {r['mavlink'][k]!s:>24}")
        print(f"  run folder: {r['folder']}")
    return EXIT_OK if r["match"] else EXIT_FAILED


def _campaign(args: argparse.Namespace) -> int:
    try:
        from harness.campaign import CampaignError, load_campaign, run_campaign
    except ImportError:
        print("dualduct: campaign needs the simulator (the sitl package)", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.runs is not None and args.runs < 1:
        print("dualduct: --runs must be >= 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.workers is not None and args.workers < 1:
        print("dualduct: --workers must be >= 1", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.scheduler is not None and not args.scheduler.startswith(("tcp://", "tls://")):
        print("dualduct: --scheduler must be a Dask address, tcp://HOST:PORT", file=sys.stderr)
        return EXIT_BAD_INPUT
    spec = load_campaign(args.spec, args.runs)
    folder = args.out or f"runs/campaign-{spec.name}"
    if args.replay_run is not None:
        return _replay(args, spec, folder)
    progress = CampaignProgress(enabled=not args.json)
    try:
        result = run_campaign(spec, folder, workers=args.workers, executor=args.executor,
                              scheduler=args.scheduler, progress=progress,
                              restart=args.restart, make_plots=not args.no_plots)
    except CampaignError as exc:
        print(f"dualduct: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except (OSError, TimeoutError) as exc:
        print(f"dualduct: cannot reach the Dask scheduler {args.scheduler}: {exc}",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.json:
        print(json.dumps({**result.summary, "folder": str(result.folder),
                          "plots": [str(p) for p in result.plots], "flown": result.flown,
                          "wall_time_s": result.wall_time_s}, indent=2, default=str))
    else:
        _print_summary(result.summary, str(result.folder), result.flown, result.wall_time_s)
    return EXIT_OK


def add_campaign(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("campaign", help="Monte Carlo campaign of a mission (locally or on Dask)",
                       description="Fly a campaign spec's perturbed runs in process, on all "
                                   "cores or a Dask cluster; write results.csv, summary.json "
                                   "and plots. Started again, it resumes from results.csv.")
    p.add_argument("spec", metavar="SPEC", help="campaign YAML (e.g. campaigns/*.yaml)")
    p.add_argument("--out", metavar="DIR", help="campaign folder (default runs/campaign-NAME)")
    p.add_argument("--runs", metavar="N", type=int, help="override the spec's runs")
    p.add_argument("--workers", metavar="N", type=int,
                   help="local worker processes (default: every core)")
    p.add_argument("--executor", choices=("process", "dask"), default="process",
                   help="local back end: a process pool (default) or a Dask LocalCluster")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                   help="run on an existing Dask cluster")
    p.add_argument("--restart", action="store_true",
                   help="discard the folder's results instead of resuming")
    p.add_argument("--no-plots", action="store_true", help="no PNGs")
    p.add_argument("--replay-run", metavar="K", type=int,
                   help="fly run K again over MAVLink lockstep SITL and compare its metrics")
    p.add_argument("--law", metavar="NAME", help="the law of --replay-run (default: the first)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_campaign)
