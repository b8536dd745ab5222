"""The ``dualduct`` command line: one sub-command per user task.

Each sub-command lives with its kind: :mod:`autopilot.cli.flights` (sim, fly, sitl, proxy),
:mod:`autopilot.cli.logs` (replay, report), :mod:`autopilot.cli.thesis` (trim, reproduce),
:mod:`autopilot.cli.bench`, :mod:`autopilot.cli.campaign`, :mod:`autopilot.cli.tune`,
:mod:`autopilot.cli.firmware` (the flight controller's side of an output profile);
:mod:`autopilot.cli.console` holds the exit codes and what the commands print in common.
Exit codes: 0 ok, 1 a mission failed its acceptance, 2 bad input, 3 a loss-of-control
abort (``sim``, ``fly``).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from autopilot import __version__
from autopilot.cli import bench, campaign, firmware, flights, logs, thesis, tune
from autopilot.cli.console import EXIT_BAD_INPUT
from autopilot.config import ConfigError

_COMMANDS: tuple[Callable[[argparse._SubParsersAction], None], ...] = (
    flights.add_sim, flights.add_fly, flights.add_sitl, logs.add_replay, logs.add_report,
    flights.add_proxy, thesis.add_trim, thesis.add_reproduce, bench.add_bench,
    campaign.add_campaign, tune.add_tune, firmware.add_firmware)


def build_parser() -> argparse.ArgumentParser:
    """The ``dualduct`` argument parser with every sub-command."""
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
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"dualduct: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
