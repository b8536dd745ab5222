"""``dualduct sitl`` / ``python -m sitl``: the simulated flight controller as a process.

Mount it on another parser with :func:`build_parser` and :func:`run`, or call :func:`main`.
Exit codes: 0 after a clean stop (duration reached, Ctrl-C, SIGTERM), 2 for bad input (mission,
airframe, endpoint, a busy port, an option out of range), with a one-line message on stderr
and no traceback; ``dualduct sim`` shows that line as the reason the SITL did not start.
"""

from __future__ import annotations

import argparse
import dataclasses
import signal
import sys
from pathlib import Path
from typing import Any

from autopilot.config import flag_number
from autopilot.processes import die_with_parent
from autopilot.wire.waits import SPIN_CHOICES, SPIN_HELP, force_spin
from sitl.flight_controller.failsafe_config import FAILSAFE_ACTIONS, FailsafeConfig
from sitl.flight_controller.personalities import DEFAULT_FIRMWARE, FIRMWARES

DEFAULT_COMPANION = "udpout:127.0.0.1:14540"


def build_parser(parser: argparse.ArgumentParser | None = None) -> argparse.ArgumentParser:
    """Add the SITL options to ``parser`` (a new one when omitted) and return it."""
    if parser is None:
        parser = argparse.ArgumentParser(
            prog="python -m sitl",
            description="Dual-duct SITL: the plant plus a flight-controller personality on "
                        "MAVLink.")
    d = FailsafeConfig()
    parser.add_argument("--firmware", choices=FIRMWARES, default=DEFAULT_FIRMWARE,
                        help="flight-controller personality (default "
                             f"{DEFAULT_FIRMWARE}; 'ideal' obeys any profile, no firmware's "
                             "rules)")
    parser.add_argument("--start-offset", nargs=3, type=float, metavar=("N", "E", "YAW_DEG"),
                        help="start the vehicle shifted from the mission's initial pose by N, E "
                             "[m] and YAW_DEG [deg] (where a user put it down)")
    parser.add_argument("--scripts", metavar="DIR",
                        help="Lua scripts to run, as ArduPilot runs APM/scripts/*.lua with "
                             "SCR_ENABLE 1 (ardupilot-copter)")
    parser.add_argument("--defaults", metavar="FILE",
                        help="parameter file loaded at boot (NAME VALUE lines, as MAVProxy "
                             "`param save` writes; ardupilot-copter, like ArduPilot SITL's "
                             "--defaults)")
    parser.add_argument("--mission", metavar="FILE",
                        help="mission YAML whose sim: and initial: blocks set the scenario")
    parser.add_argument("--airframe", metavar="NAME_OR_PATH",
                        help="airframe (default: the mission's airframe, else 'default')")
    parser.add_argument("--companion", metavar="ENDPOINT", default=DEFAULT_COMPANION,
                        help=f"companion-computer link (default {DEFAULT_COMPANION})")
    parser.add_argument("--gcs", metavar="ENDPOINT", action="append", default=[],
                        help="ground-station link, e.g. udpout:127.0.0.1:14550 (repeatable)")
    clock = parser.add_mutually_exclusive_group()
    clock.add_argument("--lockstep", dest="lockstep", action="store_true", default=False,
                       help="advance one control period per actuator command (deterministic)")
    clock.add_argument("--realtime", dest="lockstep", action="store_false",
                       help="physics paced by the wall clock (default)")
    parser.add_argument("--log", metavar="DIR", help="write sitl.tlog (and sitl-gcsN.tlog) here")
    parser.add_argument("--duration", metavar="S",
                        type=flag_number(0.0, 1e6, exclusive_minimum=True),
                        help="stop after S seconds of simulation time")
    parser.add_argument("--seed", metavar="N", type=flag_number(0, 2**32 - 1, integer=True),
                        help="random seed (default: the mission's sim.seed, else 0)")
    parser.add_argument("--bind-remote", action="store_true",
                        help="allow non-loopback addresses in endpoints (anyone on that "
                             "network can then command the vehicle unless signing is on)")
    parser.add_argument("--offboard-loss-timeout", metavar="S",
                        type=flag_number(0.0, 10.0, exclusive_minimum=True),
                        help="offboard-loss failsafe delay, sim time (default: the mission's "
                             f"sim.failsafe, else {d.offboard_loss_timeout_s})")
    parser.add_argument("--failsafe-action", choices=FAILSAFE_ACTIONS,
                        help="offboard-loss action (default: the mission's sim.failsafe, else "
                             f"{d.action})")
    parser.add_argument("--lockstep-timeout", metavar="S",
                        type=flag_number(0.0, 60.0, exclusive_minimum=True),
                        default=d.lockstep_timeout_s,
                        help="wall-clock silence before lockstep falls back to real-time pacing "
                             f"(default {d.lockstep_timeout_s})")
    parser.add_argument("--max-arm-tilt", metavar="DEG",
                        type=flag_number(0.0, 90.0, exclusive_minimum=True),
                        default=d.max_arm_tilt_deg, help="pre-arm level check (default "
                                                         f"{d.max_arm_tilt_deg} deg)")
    parser.add_argument("--signing-key", metavar="FILE",
                        help="MAVLink 2 signing key: 32 raw bytes or a passphrase")
    parser.add_argument("--exit-with-parent", action="store_true",
                        help="terminate when the parent process dies (Linux)")
    parser.add_argument("--quiet", action="store_true", help="no summary line")
    parser.add_argument("--spin-wait", choices=SPIN_CHOICES, help=SPIN_HELP)
    return parser


def _fail(message: str) -> int:
    print(f"dualduct sitl: error: {message}", file=sys.stderr)
    return 2


def _mission_airframe(path: str) -> str | None:
    from autopilot.config import load_yaml

    data = load_yaml(path)
    value = data.get("airframe") if isinstance(data, dict) else None
    return value if isinstance(value, str) else None


def _failsafe_config(args: argparse.Namespace, mission: FailsafeConfig) -> FailsafeConfig:
    """The mission's ``sim.failsafe`` settings with the flags given on the command line."""
    flags = {"offboard_loss_timeout_s": args.offboard_loss_timeout,
             "action": args.failsafe_action, "max_arm_tilt_deg": args.max_arm_tilt,
             "lockstep_timeout_s": args.lockstep_timeout}
    return dataclasses.replace(mission, **{k: v for k, v in flags.items() if v is not None})


def run(args: argparse.Namespace) -> int:
    """Run the SITL with parsed options; return the exit code."""
    from autopilot.config import ConfigError
    from autopilot.vehicle.airframe import load_airframe
    from autopilot.wire.addresses import LinkError
    from autopilot.wire.endpoint import MavLink
    from autopilot.wire.signing import key_file_exposed, load_signing_key
    from autopilot.wire.tlog_writer import TlogWriter
    from sitl.flight_controller.identity import COMPONENT_ID, SYSTEM_ID
    from sitl.flight_controller.personalities import firmware_class
    from sitl.plant import Plant
    from sitl.scenario import SimConfig

    if args.exit_with_parent:
        die_with_parent()
    force_spin(args.spin_wait)
    try:
        config = SimConfig.from_mission(args.mission) if args.mission else SimConfig()
        if args.start_offset:
            config = config.shifted_start(*args.start_offset)
        airframe_name = args.airframe or (
            _mission_airframe(args.mission) if args.mission else None) or "default"
        airframe = load_airframe(airframe_name)
        failsafe = _failsafe_config(args, config.failsafe)
        key = None
        if args.signing_key:
            key = load_signing_key(args.signing_key)
            if key_file_exposed(args.signing_key):
                print(f"dualduct sitl: warning: {args.signing_key} is readable by others",
                      file=sys.stderr)
    except (ConfigError, LinkError, ValueError) as exc:
        return _fail(str(exc))

    logs: list[Any] = []
    links: list[Any] = []
    try:
        def tlog(name: str) -> Any:
            if not args.log:
                return None
            writer = TlogWriter(Path(args.log) / name)
            logs.append(writer)
            return writer

        try:
            companion = MavLink(args.companion, SYSTEM_ID, COMPONENT_ID, tlog=tlog("sitl.tlog"),
                                allow_remote=args.bind_remote, signing_key=key,
                                name="companion")
            links.append(companion)
            for i, endpoint in enumerate(args.gcs, start=1):
                suffix = "" if len(args.gcs) == 1 else str(i)
                links.append(MavLink(endpoint, SYSTEM_ID, COMPONENT_ID,
                                     tlog=tlog(f"sitl-gcs{suffix}.tlog"),
                                     allow_remote=args.bind_remote, signing_key=key,
                                     name=f"gcs{suffix}"))
        except (LinkError, OSError) as exc:
            return _fail(str(exc))
        if args.bind_remote:
            print("dualduct sitl: warning: remote addresses allowed (--bind-remote)",
                  file=sys.stderr)
        plant = Plant(airframe, config, seed=args.seed)
        fc = firmware_class(args.firmware)(plant, airframe, companion, links[1:],
                                           lockstep=args.lockstep, failsafe=failsafe)
        if args.defaults:
            load = getattr(fc, "load_defaults", None)
            if load is None:
                return _fail(f"--defaults: {args.firmware} takes no parameter file")
            try:
                load(Path(args.defaults).read_text(), args.defaults)
            except (OSError, UnicodeDecodeError, ValueError) as exc:
                return _fail(f"--defaults: {exc}")
        if args.scripts:
            attach = getattr(fc, "attach_script", None)
            scripts = sorted(Path(args.scripts).glob("*.lua"))
            if attach is None:
                return _fail(f"--scripts: {args.firmware} runs no Lua scripts")
            if len(scripts) != 1:
                return _fail(f"--scripts: {args.scripts} holds {len(scripts)} .lua files; the "
                             "SITL runs exactly one")
            try:
                attach(scripts[0])
            except (OSError, ValueError) as exc:
                return _fail(f"--scripts: {exc}")

        def on_signal(_signum: int, _frame: Any) -> None:
            fc.stop()

        signal.signal(signal.SIGINT, on_signal)
        signal.signal(signal.SIGTERM, on_signal)
        fc.run(args.duration)
        if not args.quiet:
            print(fc.summary(), flush=True)
        return 0
    finally:
        for link in links:
            link.close()
        for writer in logs:
            writer.close()


def main(argv: list[str] | None = None) -> int:
    """Parse ``argv`` and run; the ``python -m sitl`` entry point."""
    parser = build_parser()
    return run(parser.parse_args(argv))
