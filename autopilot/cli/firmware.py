"""``dualduct firmware``: what a flight controller runs for us, installed into a folder."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from autopilot.cli.console import EXIT_BAD_INPUT, EXIT_OK
from autopilot.config import flag_number
from autopilot.fc_files.ardupilot_lua import PARAM_FILE, SCRIPT, TIMEOUT_MS, install
from autopilot.vehicle.airframe import load_airframe

TARGETS = ("ardupilot-lua",)


def _firmware(args: argparse.Namespace) -> int:
    out = Path(args.out)
    airframe = load_airframe(args.airframe)
    scripts = out / "scripts"
    try:
        params = install(out, airframe, args.system_id, args.timeout_ms)
    except OSError as exc:
        print(f"dualduct: --out: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(f"installed {scripts / SCRIPT.name} (copy the scripts/ folder into the SD card's APM/;"
          f" SITL reads ./scripts/)")
    print(f"parameters to set ({out / PARAM_FILE}, loadable with MAVProxy 'param load'):")
    width = max(len(p.name) for p in params)
    for p in params:
        print(f"  {p.name:<{width}} {p.value:<7g} {p.why}")
    print("The DD_* parameters exist once the script has run: set them after the first boot "
          "with SCR_ENABLE=1 and the script on the card.")
    print("ArduCopter arms in a mode that needs no position (e.g. STABILIZE); the autopilot "
          "does not change the mode in this profile. SYSID_MYGCS is not needed: the script "
          "checks DD_SYSID/DD_COMPID itself.")
    return EXIT_OK


def add_firmware(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("firmware", help="install the flight-controller side of an output "
                       "profile (ArduPilot's Lua script) and print its parameters")
    p.add_argument("target", choices=TARGETS, help="ardupilot-lua: dualduct.lua for "
                   "ArduPilot 4.4+ (--output ardupilot-lua)")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder to install into (DIR/scripts/dualduct.lua, DIR/dualduct.param)")
    p.add_argument("--airframe", default="default", metavar="NAME|PATH",
                   help="airframe whose outputs: give the channels and PWM (default: default)")
    p.add_argument("--system-id", type=flag_number(1, 255, integer=True), default=1,
                   metavar="N", help="the autopilot's MAVLink system id (DD_SYSID, default 1)")
    p.add_argument("--timeout-ms", type=flag_number(1, 1000, integer=True), default=TIMEOUT_MS,
                   metavar="MS", help=f"the script's command timeout (DD_TIMEOUT_MS, default "
                   f"{TIMEOUT_MS})")
    p.set_defaults(func=_firmware)
