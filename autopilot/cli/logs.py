"""``dualduct replay`` and ``dualduct report``: run the analysis and print it."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from autopilot.analysis.replay import replay_result, shadow
from autopilot.analysis.report import build_report
from autopilot.analysis.results import json_safe
from autopilot.cli.console import (
    EXIT_BAD_INPUT,
    EXIT_OK,
    RepublishProgress,
    output_folder,
    print_source,
)
from autopilot.config import ConfigError, flag_number
from autopilot.logs import LogError
from autopilot.tools.republish import republish
from autopilot.wire.addresses import LinkError


def _print_states_from(r: dict[str, Any]) -> None:
    """Which messages the states were read from (a DataFlash log's era shows here)."""
    sources = r["log"].get("sources")
    if sources:
        print("states from: " + ", ".join(f"{k} {v}" for k, v in sources.items()))


def _print_result(r: dict[str, Any]) -> None:
    print_source("replay", r)
    _print_states_from(r)
    c = r["commands"]
    print(f"shadow: {r['steps']} steps re-run, {c['compared']} logged commands compared"
          + (f" ({c['profile']})" if c.get("profile") else ""))
    if c["compared"]:
        verdict = "all match" if c["match"] else f"{c['mismatched_steps']} steps differ"
        print(f"  {verdict} (tolerance {c['tolerance']:g}): max |replayed - logged| "
              f"{c['max_abs_diff_wire']:.3g} on the wire, {c['max_abs_diff_normalised']:.3g} "
              f"normalised (RMS {c['rms_diff_normalised']:.3g})")
        print("  per channel: " + "  ".join(f"{k} {v:.3g}" for k, v in
                                            c["max_abs_diff_per_channel"].items()))
        for m in c["first_mismatches"]:
            print(f"    t {m['t_s']:8.3f} s  {m['channel']:6s} logged {m['logged']:.9g}  "
                  f"replayed {m['replayed']:.9g}")
    elif c.get("note"):
        print(f"  {c['note']}")
    m = r["tracking"]
    if m.get("samples"):
        print(f"tracking ({m['samples']} scored steps): RMS position "
              f"{m['rms_position_m'] * 100:.2f} cm, max {m['max_position_m'] * 100:.2f} cm; "
              f"RMS attitude "
              f"{m['rms_attitude_deg']:.2f} deg, max {m['max_attitude_deg']:.2f} deg; saturated "
              f"{m['saturation_share']:.1%}; final rho_hat {m['final_rho_hat']:.3g}")
    t = r["timing"]
    print(f"timing: replay {t['replay_wall_s']:.2f} s ({t['replay_steps_per_s']:.0f} steps/s, "
          f"{t['replay_realtime_factor']:.1f}x real time), controller step median "
          f"{t['controller_step_median_us']:.0f} us")
    lt = t["logged_loop"]
    if "state_rate_hz" in lt:
        line = (f"  logged loop: state {lt['state_rate_hz']:.1f} Hz (period std "
                f"{lt['state_period_std_ms']:.3f} ms)")
        if "arrival_jitter_ms" in lt:
            line += f", arrival jitter {lt['arrival_jitter_ms']:.3f} ms"
        if "command_latency_median_us" in lt:
            line += (f", command latency median {lt['command_latency_median_us']:.0f} us, p95 "
                     f"{lt['command_latency_p95_us']:.0f} us, max "
                     f"{lt['command_latency_max_us']:.0f} us")
        print(line)


def replay_command(args: Any) -> int:
    """``dualduct replay``: shadow mode, or re-publishing with ``--to``."""
    try:
        if args.to:
            result = republish(args.log, args.to, args.speed,
                               None if args.json else RepublishProgress(args.speed),
                               allow_remote=args.allow_remote)
            if args.json:
                print(json.dumps(result, indent=2))
            else:
                print(f"sent {result['sent']} packets ({result['log_span_s']:.1f} s of log) to "
                      f"{args.to} in {result['wall_s']:.1f} s")
            return EXIT_OK
        run = shadow(args.log, args.mission, args.reference, args.force)
    except (LogError, LinkError) as exc:
        print(f"dualduct: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ConfigError:
        raise  # the CLI prints it and exits 2
    result = replay_result(run)
    if args.json:
        print(json.dumps(json_safe(result), indent=2))
    else:
        _print_result(result)
    return EXIT_OK


def _print_report(r: dict[str, Any], out_dir: str | None) -> None:
    print_source("report", r)
    _print_states_from(r)
    m = r["tracking"]
    if m.get("samples"):
        print(f"  tracking: RMS position {m['rms_position_m'] * 100:.2f} cm (max "
              f"{m['max_position_m'] * 100:.2f} cm), RMS attitude {m['rms_attitude_deg']:.2f} "
              f"deg (max {m['max_attitude_deg']:.2f} deg), allocation saturated "
              f"{m['saturation_share']:.1%}")
    for s in r["settling"]:
        def fmt(v: float | None) -> str:
            return "not settled" if v is None else f"{v:.2f} s"
        print(f"  settling of the segment at {s['segment_start_s']:.1f} s: position "
              f"{fmt(s['position_s'])} (band {s['position_band_m'] * 100:g} cm), attitude "
              f"{fmt(s['attitude_s'])} (band {s['attitude_band_deg']:g} deg)")
    a = r["actuators"]
    print(f"  actuators ({a['source']}): at a limit {a['at_limit_share']:.1%} of steps, mean "
          f"thrust {a['mean_thrust_n'][0]:.2f} / {a['mean_thrust_n'][1]:.2f} N, peak "
          f"{a['peak_thrust_n']:.2f} N")
    if "rate_limited_share" in a:
        print(f"  tilt servos: asked beyond their slew rate in {a['rate_limited_share']:.1%} of "
              f"airborne steps; commanded rate p99 up to "
              f"{max(a['tilt_rate_p99_deg_s'].values()):.0f} deg/s")
    _print_tilt_tracking(a.get("tilt_tracking") or {})
    rho = r["rho_hat"]
    if rho.get("replayed_final") is not None:
        logged = f", logged final {rho['logged_final']:.3g}" if "logged_final" in rho else ""
        print(f"  rho_hat: replayed final {rho['replayed_final']:.3g} (max "
              f"{rho['replayed_max']:.3g}){logged}")
    t = r["timing"]
    if "command_latency_median_us" in t:
        print(f"  loop: command latency median {t['command_latency_median_us']:.0f} us, p95 "
              f"{t['command_latency_p95_us']:.0f} us, jitter {t['command_latency_jitter_us']:.0f}"
              f" us; state {t['state_rate_hz']:.1f} Hz")
    elif "state_rate_hz" in t:
        print(f"  loop: state {t['state_rate_hz']:.1f} Hz (no timed commands in this log)")
    c = r["shadow"]
    if c.get("compared"):
        print(f"  shadow: {c['compared']} commands compared, max |replayed - logged| "
              f"{c['max_abs_diff_wire']:.3g} ({'match' if c['match'] else 'differ'})")
    if out_dir:
        print(f"  written to {out_dir}/: report.json, {', '.join(r['plots'])}")


def _print_tilt_tracking(tt: dict[str, Any]) -> None:
    """Commanded against achieved tilts (servo feedback), or why the log cannot tell."""
    if "error_rms_deg" not in tt:
        print(f"  tilt tracking: not reported ({tt.get('note', 'no servo feedback')})")
        return
    errors = ", ".join(f"{k} {v:.2f}/{tt['error_max_deg'][k]:.2f}"
                       for k, v in tt["error_rms_deg"].items())
    print(f"  tilt tracking (servo feedback {tt['feedback_rate_hz']:.0f} Hz, {tt['samples']} "
          f"airborne samples): commanded - achieved RMS/max {errors} deg; a servo at its slew "
          f"rate in {tt['servo_rate_limited_share']:.1%} of intervals")
    if tt.get("note"):
        print(f"    {tt['note']}")


def report_command(args: Any) -> int:
    """``dualduct report``."""
    out = output_folder(args.out, "--out") if args.out else None
    try:
        report = build_report(args.log, out, args.mission)
    except LogError as exc:
        print(f"dualduct: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ConfigError:
        raise  # the CLI prints it and exits 2
    if args.json:
        print(json.dumps(json_safe(report), indent=2))
    else:
        _print_report(report, args.out)
    return EXIT_OK


def add_replay(sub: argparse._SubParsersAction) -> None:
    from autopilot.analysis.replay import REFERENCES

    p = sub.add_parser("replay", help="shadow-mode replay of a log, or re-publish it (--to)")
    p.add_argument("log", help=".tlog, ArduPilot .bin or PX4 .ulg")
    p.add_argument("--mission", help="mission YAML (default: the one summary.json names)")
    p.add_argument("--reference", choices=REFERENCES, default="auto",
                   help="reference: mission, the log's targets, or hold the first pose")
    p.add_argument("--to", metavar="ENDPOINT",
                   help="re-publish the log's packets instead, e.g. udpout:127.0.0.1:14550")
    p.add_argument("--speed", type=flag_number(0.01, 1000.0), default=1.0,
                   help="time scale with --to (default 1, 0.01..1000)")
    p.add_argument("--force", action="store_true",
                   help="replay against --mission even when the log's own reference differs")
    p.add_argument("--allow-remote", action="store_true",
                   help="permit a non-loopback --to endpoint")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=replay_command)


def add_report(sub: argparse._SubParsersAction) -> None:

    p = sub.add_parser("report", help="metrics and thesis-style plots of a log")
    p.add_argument("log", help=".tlog, ArduPilot .bin or PX4 .ulg")
    p.add_argument("--out", metavar="DIR", help="write report.json and PNG plots here")
    p.add_argument("--mission", help="mission YAML (default: the one summary.json names)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=report_command)
