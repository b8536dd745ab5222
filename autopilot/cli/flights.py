"""``dualduct sim``, ``fly``, ``sitl`` and ``proxy``: fly missions and run the simulators.

Exit codes of ``sim`` and ``fly``: 0 the mission passed, 1 it failed its acceptance (or the
flight could not go on), 2 bad input (a flag, the mission, ``--log``, a SITL that would not
start, a firmware release the output profile cannot fly), 3 a loss-of-control abort
(:mod:`autopilot.flight.abort`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from autopilot.cli.console import (
    EXIT_ABORTED,
    EXIT_BAD_INPUT,
    EXIT_FAILED,
    EXIT_OK,
    ProgressLine,
)
from autopilot.config import flag_number
from autopilot.flight.flight_config import FlightConfig

TELEMETRY_TIMEOUT_S = (0.05, 10.0)  # s: above a few control periods, below a crash

def _flight_config(args: argparse.Namespace) -> FlightConfig:
    from autopilot.flight.telemetry_loss import TelemetryLossConfig

    return FlightConfig(output=args.output, failsafe=TelemetryLossConfig(
        telemetry_timeout_s=args.telemetry_timeout), position_rate_hz=args.position_rate,
        max_position_age_s=args.max_position_age, reference_wire_hz=args.reference_rate)


def _print_summary(summary: dict, as_json: bool) -> None:
    if as_json:
        print(json.dumps(summary, indent=2, default=str))
        return
    m = summary.get("metrics", {})
    verdict = "ABORTED" if summary.get("abort") else "PASSED" if summary.get("passed") \
        else "REFUSED" if summary.get("start_refused") or summary.get("firmware_refused") \
        or summary.get("setup_refused") else "FAILED"
    print(f"{summary['mission']}: {verdict}", end="")
    if m.get("samples"):
        print(f"  RMS position {m['rms_position_m'] * 100:.2f} cm, RMS attitude "
              f"{m['rms_attitude_deg']:.2f} deg (scored), max position "
              f"{m['max_position_m'] * 100:.2f} cm, saturated {m['saturation_share']:.1%}")
    else:
        print()
    for f in summary.get("failures", []):
        print(f"  {f}")
    if not summary.get("completed"):
        for text in (summary.get("statustext") or [])[-5:]:
            print(f"  FC STATUSTEXT {text}")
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
    from autopilot.wire.addresses import LinkError
    from autopilot.wire.signing import key_file_exposed, load_signing_key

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
    from autopilot.flight.run import run_folder
    from autopilot.mission.schema import load_mission
    from autopilot.tools.proxy import faults_from_args
    from autopilot.wire.addresses import LinkError
    from autopilot.wire.output_profiles import PROFILE_CLASSES
    from autopilot.wire.waits import force_spin

    force_spin(args.spin_wait)  # before any link opens; the SITL child inherits it
    try:  # the simulator is a separate package: a companion computer may not have it
        from harness.sitl_command import check_scenario, firmware_refusal
    except ImportError:
        print("dualduct: sim needs the simulator (the sitl package); use fly on a vehicle",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    from harness.sim import StartError, has_scenario, sim

    firmware = args.firmware or PROFILE_CLASSES[args.output].firmware
    refusal = firmware_refusal(firmware)
    if refusal is not None:
        print(f"dualduct: {refusal}", file=sys.stderr)
        return EXIT_BAD_INPUT
    sitl_args = ["--firmware", firmware]
    if args.start_offset:
        sitl_args += ["--start-offset", *(repr(v) for v in args.start_offset)]
    if args.defaults:
        sitl_args += ["--defaults", str(Path(args.defaults).resolve())]
    mission = load_mission(args.mission)
    if has_scenario(mission):
        check_scenario(args.mission)  # the SITL's part of the file, checked first
    try:
        faults = faults_from_args(args)
        _signing_key(args)
    except (LinkError, ValueError) as exc:
        print(f"dualduct: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    folder = run_folder(mission, args.log)
    if args.output == "ardupilot-lua" and firmware == "ardupilot-copter":
        sitl_args += _lua_setup(mission, folder, args.defaults)
    progress = ProgressLine(not args.json)
    try:
        summary = sim(mission, folder, not args.realtime, args.gcs, _flight_config(args),
                      progress, sitl_args=sitl_args, faults=faults, fault_seed=args.fault_seed,
                      signing_key_file=args.signing_key, require_signed=args.require_signed,
                      report=not args.no_report)
    except StartError as exc:
        summary = {"start_error": str(exc)}
    finally:
        progress.close()
    if "start_error" in summary:
        print(f"dualduct: {summary['start_error']}", file=sys.stderr)
        return EXIT_BAD_INPUT
    _print_summary(summary, args.json)
    return _exit_code(summary)


def _lua_setup(mission: Any, folder: Path, defaults: str | None) -> list[str]:
    """What a user does for ``ardupilot-lua`` (README), done in the run folder: the script
    and its parameters installed as ``dualduct firmware ardupilot-lua --out RUN/firmware``
    installs them, and the SITL booted with both (the user's ``--defaults`` instead of the
    parameters when given)."""
    from autopilot.fc_files.ardupilot_lua import boot_parameters, install

    out = folder / "firmware"
    params = install(out, mission.airframe)
    args = ["--scripts", str(out / "scripts")]
    if defaults is None:
        boot = out / "boot.param"
        boot.write_text(boot_parameters(params))
        args += ["--defaults", str(boot)]
    return args


def _fly(args: argparse.Namespace) -> int:
    from autopilot.flight.run import fly, run_folder
    from autopilot.mission.schema import load_mission
    from autopilot.wire.addresses import LinkError
    from autopilot.wire.waits import force_spin

    force_spin(args.spin_wait)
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
    progress = ProgressLine(not args.json)
    try:
        summary = fly(mission, args.connect, folder, _flight_config(args), progress,
                      allow_remote=args.allow_remote, system_id=args.system_id,
                      signing_key=key, require_signed=args.require_signed,
                      report=not args.no_report)
    except LinkError as exc:
        print(f"dualduct: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    finally:
        progress.close()
    _print_summary(summary, args.json)
    return _exit_code(summary)


def _exit_code(summary: dict) -> int:
    # the flight controller refused a command (its setup), runs a firmware the output profile
    # cannot fly, has a parameter to change first, or the mission pins a start the vehicle is
    # not at
    if summary.get("refused") or summary.get("start_refused") or \
            summary.get("firmware_refused") or summary.get("setup_refused"):
        return EXIT_BAD_INPUT
    if summary.get("abort"):
        return EXIT_ABORTED
    return EXIT_OK if summary["passed"] else EXIT_FAILED


def _flight_arguments(p: argparse.ArgumentParser) -> None:
    from autopilot.flight.publish import REFERENCE_WIRE_HZ
    from autopilot.link.state_input import MAX_POSITION_AGE_S
    from autopilot.wire.output_profiles import DEFAULT_PROFILE, PROFILES
    from autopilot.wire.waits import SPIN_CHOICES, SPIN_HELP

    p.add_argument("mission", help="mission YAML file")
    p.add_argument("--output", choices=PROFILES, default=DEFAULT_PROFILE,
                   help="actuator message profile (default: actuator-target)")
    p.add_argument("--log", metavar="DIR", help="run folder (default runs/<mission>-<time>)")
    low, high = TELEMETRY_TIMEOUT_S
    p.add_argument("--telemetry-timeout", metavar="S", type=flag_number(low, high), default=0.3,
                   help="state age that triggers the telemetry-loss failsafe (default 0.3, "
                        f"{low:g}..{high:g}; it cannot be switched off)")
    p.add_argument("--position-rate", metavar="HZ", type=flag_number(1.0, 1000.0),
                   help="LOCAL_POSITION_NED rate to ask for (default: the control rate)")
    p.add_argument("--max-position-age", metavar="S", type=flag_number(0.001, 1.0),
                   default=MAX_POSITION_AGE_S,
                   help="oldest position a state is made with, either side of the attitude's "
                        f"stamp (default {MAX_POSITION_AGE_S:g})")
    p.add_argument("--reference-rate", metavar="HZ", type=flag_number(0.0, 1000.0),
                   default=REFERENCE_WIRE_HZ,
                   help="reference and debug messages sent to the FC (all are logged; default "
                        f"{REFERENCE_WIRE_HZ:g}, 0 none)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink 2 signing key: 32 raw bytes or a passphrase (SHA-256, as "
                        "MAVProxy); signs what we send")
    p.add_argument("--require-signed", action="store_true",
                   help="with --signing-key: ignore unsigned or badly signed packets (state "
                        "included)")
    p.add_argument("--json", action="store_true", help="print summary.json instead")
    p.add_argument("--no-report", action="store_true",
                   help="skip report.json and the plots (they take a few seconds)")
    p.add_argument("--spin-wait", choices=SPIN_CHOICES, help=SPIN_HELP)


def add_sim(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="fly a mission against the SITL (lockstep by default)")
    _flight_arguments(p)
    p.add_argument("--realtime", action="store_true", help="wall-clock SITL instead of lockstep")
    p.add_argument("--firmware", metavar="NAME",
                   help="SITL flight-controller personality: px4-1.13, px4-1.14, "
                        "ardupilot-copter or ideal (default: the one --output targets)")
    p.add_argument("--start-offset", nargs=3, type=float, metavar=("N", "E", "YAW_DEG"),
                   help="put the vehicle down N, E [m] and YAW_DEG [deg] away from the "
                        "mission's initial pose")
    p.add_argument("--defaults", metavar="FILE",
                   help="the SITL flight controller's parameter file (ardupilot-copter), "
                        "e.g. firmware_params/ardupilot-rc-override.parm")
    p.add_argument("--gcs", metavar="ENDPOINT", action="append", default=[],
                   help="extra GCS stream from the SITL, e.g. udpout:127.0.0.1:14550")
    from autopilot.tools.proxy import add_fault_arguments

    add_fault_arguments(p, seed_flag="--fault-seed")
    p.set_defaults(func=_sim)


def add_proxy(sub: argparse._SubParsersAction) -> None:
    from autopilot.tools import proxy

    p = sub.add_parser("proxy", help="UDP fault proxy between two MAVLink peers (loss, "
                                     "delay, jitter, duplication, reordering, blackouts)")
    proxy.add_arguments(p)
    p.set_defaults(func=proxy.run)


def add_fly(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("fly", help="fly a mission on any MAVLink endpoint")
    _flight_arguments(p)
    p.add_argument("--connect", metavar="ENDPOINT", default="udpin:127.0.0.1:14540",
                   help="flight controller link (default udpin:127.0.0.1:14540)")
    p.add_argument("--allow-remote", action="store_true",
                   help="permit a non-loopback network endpoint")
    p.add_argument("--system-id", type=flag_number(1, 255, integer=True), default=1, metavar="N",
                   help="our MAVLink system id (ArduPilot takes RC overrides from SYSID_MYGCS)")
    p.set_defaults(func=_fly)


def add_sitl(sub: argparse._SubParsersAction) -> None:
    try:
        from harness.sitl_command import add_sitl_arguments
    except ImportError:  # SITL not installed alongside
        return
    p = sub.add_parser("sitl", help="run the SITL plant as a MAVLink flight controller")
    p.set_defaults(func=add_sitl_arguments(p))
