"""``dualduct bench``: the benchmarks of a source checkout (they print JSON)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from autopilot.cli.console import EXIT_BAD_INPUT, EXIT_FAILED, EXIT_OK

BENCHMARKS = ("controller", "plant", "period", "lockstep", "campaign")


def _bench(args: argparse.Namespace) -> int:
    import subprocess

    folder = Path(__file__).resolve().parents[2] / "benchmarks"
    if not folder.is_dir():
        print(f"dualduct: no benchmarks/ folder beside the package ({folder}): the benchmarks "
              "run from a source checkout", file=sys.stderr)
        return EXIT_BAD_INPUT
    code = EXIT_OK
    for name in args.which or BENCHMARKS:
        r = subprocess.run([sys.executable, str(folder / f"bench_{name}.py")])
        code = code or (EXIT_FAILED if r.returncode else EXIT_OK)
    return code


def add_bench(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="run the benchmarks (controller, plant, period, lockstep)")
    p.add_argument("which", nargs="*", choices=BENCHMARKS, metavar="NAME",
                   help=f"some of {', '.join(BENCHMARKS)} (default: all)")
    p.set_defaults(func=_bench)
