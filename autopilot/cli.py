"""The ``dualduct`` command line: one sub-command per user task (SPEC section 9).

Exit codes: 0 ok, 1 a mission failed its acceptance, 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from pathlib import Path

from autopilot import __version__
from autopilot.config import ConfigError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _trim(args: argparse.Namespace) -> int:
    from autopilot.airframe import load_airframe
    from autopilot.trim import hover_trim

    airframe = load_airframe(args.airframe)
    roll, pitch, yaw = (math.radians(a) for a in args.attitude)
    trim = hover_trim(airframe, roll, pitch, yaw)
    if args.json:
        print(json.dumps(trim.as_dict(), indent=2))
        return EXIT_OK
    c = trim.command
    print(f"hover trim on {airframe.name} at roll {args.attitude[0]:g}, pitch "
          f"{args.attitude[1]:g}, yaw {args.attitude[2]:g} deg")
    print(f"  thrust  T1 {c.thrust[0]:8.2f} N    T2 {c.thrust[1]:8.2f} N    "
          f"(limit {airframe.thrust.maximum:g} N)")
    print(f"  alpha   a1 {math.degrees(c.alpha[0]):8.2f} deg  a2 {math.degrees(c.alpha[1]):8.2f} "
          f"deg  (range {math.degrees(airframe.alpha.minimum):g}.."
          f"{math.degrees(airframe.alpha.maximum):g})")
    print(f"  beta    b1 {math.degrees(c.beta[0]):8.2f} deg  b2 {math.degrees(c.beta[1]):8.2f} "
          f"deg  (range {math.degrees(airframe.beta.minimum):g}.."
          f"{math.degrees(airframe.beta.maximum):g})")
    print(f"  pitch torque from opposite lateral tilts at this thrust: "
          f"+-{trim.pitch_authority:.2f} N m")
    if trim.feasible:
        print("  feasible: yes")
    else:
        print("  feasible: NO")
        for v in trim.violations:
            print(f"    {v}")
    return EXIT_OK


def _reproduce(args: argparse.Namespace) -> int:
    from autopilot.airframe import load_airframe
    from autopilot.reproduce import LAWS, MISSIONS, Case, simulate, write_plots

    airframe = load_airframe(args.airframe)
    missions = args.missions or list(MISSIONS)
    laws = args.laws or list(LAWS)
    cases = [Case(m, law, dist, args.duration) for m in missions for dist in (False, True)
             for law in laws]
    out_dir = Path(args.out) if args.out else None
    if out_dir:
        out_dir.mkdir(parents=True, exist_ok=True)
    rows = []
    if not args.json:
        print(f"{'mission':8} {'law':9} {'d(t)':8} {'max|e| 0-5s':>12} {'max|e| 5-10s':>13} "
              f"{'max|e| last5s':>14} {'RMS e':>9} {'rho_hat':>8} {'peak T [N]':>11}")
    for case in cases:
        run = simulate(case, airframe)
        rows.append(run.metrics)
        if out_dir:
            write_plots(run, out_dir)
        if not args.json:
            m = run.metrics
            dist = "5 sin t" if case.disturbed else "none"
            last = "diverged" if m["diverged"] else f"{m['max_err_last_5s']:.3g}"
            print(f"{case.mission:8} {case.law:9} {dist:8} {m['max_err_first_5s']:12.3g} "
                  f"{m['max_err_5_10s']:13.3g} {last:>14} {m['rms_err']:9.3g} "
                  f"{m['final_rho_hat']:8.3g} {m['peak_thrust_n']:11.4g}", flush=True)
    if args.json:
        print(json.dumps(rows, indent=2, default=_json_default))
    elif out_dir:
        print(f"plots written to {out_dir}/")
    return EXIT_OK


def _json_default(x: object) -> object:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    raise TypeError(type(x))


def _flight_config(args: argparse.Namespace):
    from autopilot.failsafe import FailsafeConfig
    from autopilot.flight import FlightConfig

    return FlightConfig(output=args.output, failsafe=FailsafeConfig(
        telemetry_timeout_s=args.telemetry_timeout))


def _print_summary(summary: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary, indent=2, default=str))
        return
    m = summary.get("metrics", {})
    verdict = "PASSED" if summary.get("passed") else "FAILED"
    print(f"{summary['mission']}: {verdict}", end="")
    if m.get("samples"):
        print(f"  RMS position {m['rms_position_m'] * 100:.2f} cm, RMS attitude "
              f"{m['rms_attitude_deg']:.2f} deg (scored), max position "
              f"{m['max_position_m'] * 100:.2f} cm, saturated {m['saturation_share']:.1%}")
    else:
        print()
    for f in summary.get("failures", []):
        print(f"  {f}")
    if "realtime_factor" in summary:
        print(f"  sim time {summary['sim_time_s']:.1f} s in {summary['wall_time_s']:.1f} s "
              f"({summary['realtime_factor']:.1f}x real time)")
    rep = summary.get("report")
    if rep and "error" not in rep:
        shadow = rep.get("shadow", {})
        print(f"  report: report.json and {len(rep['plots'])} plots; shadow replay of "
              f"{shadow.get('compared', 0)} commands, max difference "
              f"{shadow.get('max_abs_diff_wire', float('nan')):.3g}")
    elif rep:
        print(f"  report: not written ({rep['error']})")
    print(f"  run folder: {summary['run_folder']}")


def _signing_key(args: argparse.Namespace) -> bytes | None:
    """The --signing-key file's key (LinkError when unusable), warning when others can read it."""
    from autopilot.link import LinkError, key_file_exposed, load_signing_key

    if not args.signing_key:
        if args.require_signed:
            raise LinkError("--require-signed needs --signing-key")
        return None
    key = load_signing_key(args.signing_key)
    if key_file_exposed(args.signing_key):
        print(f"dualduct: warning: {args.signing_key} is readable by others "
              f"(chmod 600 {args.signing_key})", file=sys.stderr)
    return key


def _sim(args: argparse.Namespace) -> int:
    from autopilot.link import LinkError
    from autopilot.mission import load_mission
    from autopilot.proxy import faults_from_args
    from autopilot.sim import ProgressLine, has_scenario, run_folder, sim
    from sitl.scenario import SimConfig

    mission = load_mission(args.mission)
    if has_scenario(mission):
        SimConfig.from_mission(args.mission)  # the SITL's part of the file, checked first
    try:
        faults = faults_from_args(args)
        _signing_key(args)
    except (LinkError, ValueError) as exc:
        print(f"dualduct: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    folder = run_folder(mission, args.log)
    code, summary = sim(mission, folder, not args.realtime, args.gcs, _flight_config(args),
                        ProgressLine(not args.json), faults=faults, fault_seed=args.fault_seed,
                        signing_key_file=args.signing_key, require_signed=args.require_signed,
                        report=not args.no_report)
    _print_summary(summary, args.json)
    return code


def _fly(args: argparse.Namespace) -> int:
    from autopilot.link import LinkError
    from autopilot.mission import load_mission
    from autopilot.sim import ProgressLine, fly, run_folder

    mission = load_mission(args.mission)
    try:
        key = _signing_key(args)
    except LinkError as exc:
        print(f"dualduct: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    folder = run_folder(mission, args.log)
    if args.allow_remote:
        print("dualduct: warning: non-loopback endpoints allowed (--allow-remote); use "
              "--signing-key on an untrusted network", file=sys.stderr)
    try:
        code, summary = fly(mission, args.connect, folder, _flight_config(args),
                            ProgressLine(not args.json), allow_remote=args.allow_remote,
                            system_id=args.system_id, signing_key=key,
                            require_signed=args.require_signed, report=not args.no_report)
    except LinkError as exc:
        print(f"dualduct: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    _print_summary(summary, args.json)
    return code


def _flight_arguments(p: argparse.ArgumentParser) -> None:
    from autopilot.outputs import PROFILES

    p.add_argument("mission", help="mission YAML file")
    p.add_argument("--output", choices=PROFILES, default="actuator-target",
                   help="actuator message profile (default: actuator-target)")
    p.add_argument("--log", metavar="DIR", help="run folder (default runs/<mission>-<time>)")
    p.add_argument("--telemetry-timeout", metavar="S", type=float, default=0.3,
                   help="state age that triggers the telemetry-loss failsafe (default 0.3)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing key: 32 raw bytes or a passphrase (SHA-256, as "
                        "MAVProxy); signs what we send")
    p.add_argument("--require-signed", action="store_true",
                   help="with --signing-key: ignore unsigned or badly signed packets (state "
                        "included)")
    p.add_argument("--json", action="store_true", help="print summary.json instead")
    p.add_argument("--no-report", action="store_true",
                   help="skip report.json and the plots (they take a few seconds)")


def _add_sim(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="fly a mission against the SITL (lockstep by default)")
    _flight_arguments(p)
    p.add_argument("--realtime", action="store_true", help="wall-clock SITL instead of lockstep")
    p.add_argument("--gcs", metavar="ENDPOINT", action="append", default=[],
                   help="extra GCS stream from the SITL, e.g. udpout:127.0.0.1:14550")
    from autopilot.proxy import add_fault_arguments

    add_fault_arguments(p, seed_flag="--fault-seed")
    p.set_defaults(func=_sim)


def _add_proxy(sub: argparse._SubParsersAction) -> None:
    from autopilot import proxy

    p = sub.add_parser("proxy", help="UDP fault proxy between two MAVLink peers (loss, "
                                     "delay, jitter, duplication, reordering, blackouts)")
    proxy.add_arguments(p)
    p.set_defaults(func=proxy.run)


def _add_fly(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fly", help="fly a mission on any MAVLink endpoint")
    _flight_arguments(p)
    p.add_argument("--connect", metavar="ENDPOINT", default="udpin:127.0.0.1:14540",
                   help="flight controller link (default udpin:127.0.0.1:14540)")
    p.add_argument("--allow-remote", action="store_true",
                   help="permit a non-loopback network endpoint")
    p.add_argument("--system-id", type=int, default=1, metavar="N",
                   help="our MAVLink system id (ArduPilot takes RC overrides from SYSID_MYGCS)")
    p.set_defaults(func=_fly)


BENCHMARKS = ("controller", "plant", "lockstep")


def _bench(args: argparse.Namespace) -> int:
    import subprocess

    folder = Path(__file__).resolve().parents[1] / "benchmarks"
    if not folder.is_dir():
        print(f"dualduct: no benchmarks/ folder beside the package ({folder}): the benchmarks "
              "run from a source checkout", file=sys.stderr)
        return EXIT_BAD_INPUT
    code = EXIT_OK
    for name in args.which or BENCHMARKS:
        r = subprocess.run([sys.executable, str(folder / f"bench_{name}.py")])
        code = code or (EXIT_FAILED if r.returncode else EXIT_OK)
    return code


def _add_bench(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="run the benchmarks (controller, plant, lockstep)")
    p.add_argument("which", nargs="*", choices=BENCHMARKS, metavar="NAME",
                   help=f"some of {', '.join(BENCHMARKS)} (default: all)")
    p.set_defaults(func=_bench)


def _add_trim(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("trim", help="hover trim and feasibility at an attitude")
    p.add_argument("--airframe", default="default", help="packaged name or YAML path")
    p.add_argument("--attitude", nargs=3, type=float, default=[0.0, 0.0, 0.0],
                   metavar=("ROLL", "PITCH", "YAW"), help="degrees, FRD (pitch + nose up)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=_trim)


def _add_reproduce(sub: argparse._SubParsersAction) -> None:
    from autopilot.reproduce import LAWS, MISSIONS

    p = sub.add_parser("reproduce", help="the thesis simulations on the control model")
    p.add_argument("--airframe", default="thesis_table", help="default: thesis Table 1")
    p.add_argument("--missions", nargs="+", choices=MISSIONS, help="default: all")
    p.add_argument("--laws", nargs="+", choices=LAWS, help="default: all")
    p.add_argument("--duration", type=float, default=30.0, help="seconds per run (>= 10)")
    p.add_argument("--out", help="write thesis-style PNG plots to this folder")
    p.add_argument("--json", action="store_true", help="print a JSON list")
    p.set_defaults(func=_reproduce)


def _add_sitl(sub: argparse._SubParsersAction) -> None:
    try:
        from sitl import cli as sitl_cli
    except ImportError:  # SITL not installed alongside
        return
    p = sub.add_parser("sitl", help="run the SITL plant as a MAVLink flight controller")
    sitl_cli.build_parser(p)
    p.set_defaults(func=sitl_cli.run)


def _add_replay(sub: argparse._SubParsersAction) -> None:
    from autopilot.replay import REFERENCES, run_replay

    p = sub.add_parser("replay", help="shadow-mode replay of a log, or re-publish it (--to)")
    p.add_argument("log", help=".tlog, ArduPilot .bin or PX4 .ulg")
    p.add_argument("--mission", help="mission YAML (default: the one summary.json names)")
    p.add_argument("--reference", choices=REFERENCES, default="auto",
                   help="reference: mission, the log's targets, or hold the first pose")
    p.add_argument("--to", metavar="ENDPOINT",
                   help="re-publish the log's packets instead, e.g. udpout:127.0.0.1:14550")
    p.add_argument("--speed", type=float, default=1.0, help="time scale with --to (default 1)")
    p.add_argument("--allow-remote", action="store_true",
                   help="permit a non-loopback --to endpoint")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run_replay)


def _add_report(sub: argparse._SubParsersAction) -> None:
    from autopilot.report import run_report

    p = sub.add_parser("report", help="metrics and thesis-style plots of a log")
    p.add_argument("log", help=".tlog, ArduPilot .bin or PX4 .ulg")
    p.add_argument("--out", metavar="DIR", help="write report.json and PNG plots here")
    p.add_argument("--mission", help="mission YAML (default: the one summary.json names)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=run_report)


_COMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (
    _add_sim, _add_fly, _add_sitl, _add_replay, _add_report, _add_proxy, _add_trim,
    _add_reproduce, _add_bench)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dualduct",
        description="Companion-computer autopilot and SITL for a dual-duct tilting-fan VTOL.")
    parser.add_argument("--version", action="version", version=f"dualduct {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    for add in _COMMANDS:
        add(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``dualduct`` console script."""
    args = build_parser().parse_args(argv)
    if getattr(args, "duration", None) is not None and args.command == "reproduce" \
            and args.duration < 10.0:
        print("dualduct: --duration must be at least 10 s (metrics use 5 s windows)",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"dualduct: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
