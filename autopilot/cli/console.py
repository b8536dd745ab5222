"""What the ``dualduct`` commands print: exit codes, live progress lines, shared headers.

Exit codes: 0 ok, 1 a mission failed its acceptance, 2 bad input.
"""

from __future__ import annotations

import sys
import time
from typing import Any

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


class ProgressLine:
    """A one-line live display on stderr (rewritten in place on a terminal)."""

    def __init__(self, enabled: bool) -> None:
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self._last = 0.0

    def __call__(self, t: float, phase: str, pos_err: float, att_err: float, rho: float,
                 rtf: float) -> None:
        if not self.enabled:
            return
        line = (f"t {t:6.1f} s  {phase:9s}  pos err {pos_err * 100:6.2f} cm  att err "
                f"{att_err:5.2f} deg  rho_hat {rho:5.2f}  {rtf:5.1f}x real time")
        if self.tty:
            sys.stderr.write("\r" + line)
        elif time.monotonic() - self._last > 2.0:  # logs: a line every 2 s
            self._last = time.monotonic()
            sys.stderr.write(line + "\n")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled and self.tty:
            sys.stderr.write("\n")


class RepublishProgress:
    """``re-publishing  12.3 / 48.6 s`` on stderr, rewritten in place on a terminal."""

    def __init__(self, speed: float) -> None:
        self.speed = speed
        self.tty = sys.stderr.isatty()
        self._last = -1e9

    def __call__(self, elapsed: float, total: float) -> None:
        line = f"re-publishing {elapsed:7.1f} / {total:.1f} s  ({self.speed:g}x)"
        if self.tty:
            sys.stderr.write("\r" + line + ("\n" if elapsed >= total else ""))
        elif elapsed >= total or time.monotonic() - self._last > 2.0:
            self._last = time.monotonic()
            sys.stderr.write(line + "\n")
        sys.stderr.flush()


def print_source(verb: str, r: dict[str, Any]) -> None:
    """The lines ``replay`` and ``report`` both open with: the log, its damage, the reference."""
    lg = r["log"]
    dmg = lg["damage"]
    state = "intact" if not dmg["damaged"] else "DAMAGED, read around: " + "; ".join(
        x for x in (f"{dmg['skipped_bytes']} bytes skipped in {dmg['skipped_regions']} places"
                    if dmg["skipped_bytes"] else "",
                    f"{dmg['truncated_bytes']} bytes of an incomplete last record"
                    if dmg["truncated_bytes"] else "", *dmg["notes"]) if x)
    print(f"{verb} {lg['path']} ({lg['format']}, {lg['duration_s']:.1f} s, {lg['states']} "
          f"states, {state})")
    print(f"reference: {r['reference']} ({r['mission']}), controller {r['law']}")
    for note in r["notes"]:
        print(f"  note: {note}")
