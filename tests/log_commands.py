"""``dualduct replay`` and ``dualduct report`` run in the test process, as the command line
runs them, for the log tests that hand them damaged or hand-written logs."""

from __future__ import annotations

import argparse
import contextlib
import io
from pathlib import Path

from autopilot.cli.logs import replay_command, report_command


def run_cli(command: str, path: Path, as_json: bool) -> tuple[int, str, str]:
    """``dualduct replay|report PATH [--json]`` in this process: exit code, stdout, stderr."""
    args = argparse.Namespace(log=str(path), mission=None, json=as_json, reference="auto",
                              force=False, to=None, out=None)
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = (replay_command if command == "replay" else report_command)(args)
    return code, out.getvalue(), err.getvalue()
