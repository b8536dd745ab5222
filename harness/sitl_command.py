"""What the ``dualduct`` CLI needs of the simulator: the ``sitl`` command and ``sim``'s checks.

The CLI (:mod:`autopilot.cli.flights`) imports this module inside its command functions, the
one edge from the autopilot into the harness (tests/test_layout.py): when it cannot be
imported (a companion computer without the simulator) ``dualduct sitl`` is not offered and
``dualduct sim`` says what is missing. It stays light, so building the parser imports no
flight code.
"""

from __future__ import annotations

import argparse
from collections.abc import Callable

from sitl import cli as sitl_cli
from sitl.flight_controller.personalities import FIRMWARES
from sitl.scenario import SimConfig


def add_sitl_arguments(parser: argparse.ArgumentParser) -> Callable[[argparse.Namespace], int]:
    """Mount ``python -m sitl``'s options on ``parser``; return the function that runs them."""
    sitl_cli.build_parser(parser)
    return sitl_cli.run


def firmware_refusal(firmware: str) -> str | None:
    """Why the SITL cannot play ``firmware`` (no such personality), or None."""
    if firmware in FIRMWARES:
        return None
    return f"unknown --firmware {firmware!r}; choose one of {', '.join(FIRMWARES)}"


def check_scenario(path: str) -> None:
    """Read the SITL's part of a YAML mission file (``sim:``, ``initial:``), so a mistake in it
    is reported before any process starts (ConfigError names the file and field)."""
    SimConfig.from_mission(path)
