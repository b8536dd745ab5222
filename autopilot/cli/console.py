"""What the ``dualduct`` commands print: exit codes, live progress lines, shared headers.

Exit codes: 0 ok, 1 a mission failed its acceptance, 2 bad input, 3 a flight ended in a
loss-of-control abort.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

from autopilot.config import ConfigError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_ABORTED = 0, 1, 2, 3


def output_folder(path: str, flag: str) -> Path:
    """The folder a ``--out`` flag names, created; ConfigError naming the flag when it cannot
    be (a file of that name, no permission)."""
    folder = Path(path)
    if folder.exists() and not folder.is_dir():
        raise ConfigError(flag, "", f"{folder} is a file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(flag, "", f"{folder}: cannot create the folder ({exc.strerror})") \
            from None
    return folder


class StatusLine:
    """One live line on stderr: rewritten in place on a terminal, a line every 2 s in a log.

    Parameters
    ----------
    enabled : bool
        False prints nothing (``--json``).
    """

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self._last = -1e9  # time.monotonic() of the last line written to a log

    def show(self, line: str, final: bool = False) -> None:
        """Display ``line``; ``final`` ends it on a terminal and always reaches a log."""
        if not self.enabled:
            return
        if self.tty:
            sys.stderr.write("\r" + line + ("\n" if final else ""))
        elif final or time.monotonic() - self._last > 2.0:
            self._last = time.monotonic()
            sys.stderr.write(line + "\n")
        sys.stderr.flush()

    def close(self) -> None:
        """End the line on a terminal."""
        if self.enabled and self.tty:
            sys.stderr.write("\n")


class ProgressLine(StatusLine):
    """``t 12.3 s  flying  pos err ...`` while a mission flies (the flight's progress hook)."""

    def __call__(self, t: float, phase: str, pos_err: float, att_err: float, rho: float,
                 rtf: float) -> None:
        self.show(f"t {t:6.1f} s  {phase:9s}  pos err {pos_err * 100:6.2f} cm  att err "
                  f"{att_err:5.2f} deg  rho_hat {rho:5.2f}  {rtf:5.1f}x real time")


class RepublishProgress(StatusLine):
    """``re-publishing  12.3 / 48.6 s  (2x)`` while a log is re-published."""

    def __init__(self, speed: float) -> None:
        super().__init__()
        self.speed = speed

    def __call__(self, elapsed: float, total: float) -> None:
        self.show(f"re-publishing {elapsed:7.1f} / {total:.1f} s  ({self.speed:g}x)",
                  final=elapsed >= total)


def print_source(verb: str, r: dict[str, Any]) -> None:
    """The lines ``replay`` and ``report`` both open with: the log, its damage, the reference."""
    lg = r["log"]
    dmg = lg["damage"]
    state = "intact" if not dmg["damaged"] else "DAMAGED, read around: " + "; ".join(
        x for x in (f"{dmg['skipped_bytes']} bytes skipped in {dmg['skipped_regions']} places"
                    if dmg["skipped_bytes"] else "",
                    f"{dmg['truncated_bytes']} bytes of an incomplete last record"
                    if dmg["truncated_bytes"] else "",
                    f"{dmg['impossible_timestamps']} impossible record times dropped from "
                    "timing" if dmg.get("impossible_timestamps") else "", *dmg["notes"]) if x)
    print(f"{verb} {lg['path']} ({lg['format']}, {lg['duration_s']:.1f} s, {lg['states']} "
          f"states, {state})")
    why = f": {r['reference_reason']}" if r.get("reference_reason") else ""
    print(f"reference: {r['reference']} ({r['mission']}){why}; controller {r['law']}")
    for note in r["notes"]:
        print(f"  note: {note}")
