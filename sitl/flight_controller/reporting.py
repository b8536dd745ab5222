"""What the flight controller tells about the commands it refused, and its exit summary.

Rejected actuator commands are counted by reason; once a second of simulation time, when the
counts changed, every link gets a STATUSTEXT "Rejected N cmds: ..." and one NAMED_VALUE_INT
``rej_<reason>`` per reason seen. With signing on, the packets the links dropped (unsigned,
badly signed, replayed) are reported the same way (``rej_unsign``, ``rej_badsig``,
``rej_replay``). A message that raised inside a handler is a SITL bug: counted, and printed
once per kind on stderr. :func:`summary_line` is the line ``python -m sitl`` prints on exit.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from autopilot.wire.endpoint import mavlink
from sitl.flight_controller.intake import REJECT_REASONS

M = mavlink
TEXT_LEN = 50  # STATUSTEXT.text: char[50]

# NAMED_VALUE_INT names (10 characters at most) of the rejection reasons and of the links'
# signing drops.
REJECT_NAMES = {"non_finite": "rej_nan", "range": "rej_range", "target": "rej_target",
                "group": "rej_group", "index": "rej_index", "rc_missing": "rej_rc"}
SIGNING_NAMES = {"unsigned": "rej_unsign", "bad_signature": "rej_badsig", "replay": "rej_replay"}


@dataclass
class Counters:
    """What happened to the actuator commands, for the reports and the exit summary."""

    obeyed: int = 0
    ignored: int = 0  # valid but not armed/offboard
    rejected: dict[str, int] = field(default_factory=lambda: dict.fromkeys(REJECT_REASONS, 0))
    failsafes: int = 0
    handler_errors: int = 0  # messages that raised inside a handler (a bug: reported)

    @property
    def rejected_total(self) -> int:
        """Rejected commands over every reason."""
        return sum(self.rejected.values())


def signing_rejects(links: Sequence[Any]) -> dict[str, int]:
    """Packets the links dropped for their signature, by reason, over every link."""
    out = dict.fromkeys(SIGNING_NAMES, 0)
    for link in links:
        stats = link.stats()
        for reason in out:
            out[reason] += stats[f"rejected_{reason}"]
    return out


def statustext_chunks(severity: int, text: str, chunk_id: int) -> list[Any]:
    """STATUSTEXT messages carrying ``text``: one when it fits, else 50-byte chunks sharing
    ``chunk_id`` (non-zero) with ``chunk_seq`` 0, 1, ... (MAVLink common.xml STATUSTEXT)."""
    raw = text.encode()
    if len(raw) <= TEXT_LEN:
        return [M.MAVLink_statustext_message(severity, raw, 0, 0)]
    return [M.MAVLink_statustext_message(severity, raw[i:i + TEXT_LEN], chunk_id, seq)
            for seq, i in enumerate(range(0, len(raw), TEXT_LEN))]


class Reporter:
    """STATUSTEXT and reports on every link, and handler-error notes.

    Parameters
    ----------
    links : sequence of MavLink
        Every link of the SITL (STATUSTEXT and NAMED_VALUE_INT go to all).
    counters : Counters
        The counts reported.
    """

    def __init__(self, links: Sequence[Any], counters: Counters) -> None:
        self.links = links
        self.counters = counters
        self._reported_rejects = 0
        self._reported_signing = 0
        self._chunk_id = 0  # STATUSTEXT.id of the last chunked text
        self._error_kinds: set[tuple[str, str]] = set()

    def report(self, time_boot_ms: int) -> None:
        """The reports whose counts changed since the last call (once a second)."""
        self._report_signing(time_boot_ms)
        total = self.counters.rejected_total
        if total == self._reported_rejects:
            return
        self._reported_rejects = total
        parts = [f"{k} {v}" for k, v in self.counters.rejected.items() if v]
        self.statustext(M.MAV_SEVERITY_WARNING, f"Rejected {total} cmds: " + ", ".join(parts))
        for reason, count in self.counters.rejected.items():
            if count:
                self._named_value(time_boot_ms, REJECT_NAMES[reason], count)

    def _report_signing(self, time_boot_ms: int) -> None:
        rejects = signing_rejects(self.links)
        total = sum(rejects.values())
        if total == self._reported_signing:
            return
        self._reported_signing = total
        parts = [f"{SIGNING_NAMES[k][4:]} {v}" for k, v in rejects.items()]  # fits 50 chars
        self.statustext(M.MAV_SEVERITY_WARNING, "Signing: dropped " + " ".join(parts))
        for reason, count in rejects.items():
            self._named_value(time_boot_ms, SIGNING_NAMES[reason], count)

    def statustext(self, severity: int, text: str) -> None:
        """A STATUSTEXT (MAV_SEVERITY_*) on every link; over 50 bytes in chunks, as PX4
        (``mavlink_log`` / ``MavlinkStreamStatustext``) and ArduPilot send long texts."""
        self._chunk_id = self._chunk_id % 65535 + 1
        for msg in statustext_chunks(severity, text, self._chunk_id):
            self.broadcast(msg)

    def _named_value(self, time_boot_ms: int, name: str, value: int) -> None:
        self.broadcast(M.MAVLink_named_value_int_message(time_boot_ms, name.encode(), value))

    def broadcast(self, msg: Any) -> None:
        """Send ``msg`` on every link now."""
        for link in self.links:
            link.send(msg)

    def handler_error(self, msg: Any, exc: Exception) -> None:
        """A message the handlers could not digest: count it, print each kind once."""
        self.counters.handler_errors += 1
        key = (msg.get_type(), type(exc).__name__)
        if key not in self._error_kinds:
            self._error_kinds.add(key)
            print(f"dualduct sitl: error handling {key[0]}: {exc!r}", file=sys.stderr)


def summary_line(links: Sequence[Any], counters: Counters, sim_s: float, wall_s: float,
                 ticks: int, stale: int, resends: int, firmware: str = "ideal") -> str:
    """The exit summary: simulation time, packets, rejected commands, the lockstep's counts.

    Parameters
    ----------
    links : sequence of MavLink
        Every link of the SITL.
    counters : Counters
        The flight controller's counts.
    sim_s, wall_s : float
        Simulation time reached and wall time taken [s].
    ticks, stale, resends : int
        The lockstep's ticks, stale answers and re-sent states.
    firmware : str
        The personality's ``--firmware`` name.
    """
    p_in = sum(link.packets_in for link in links)
    p_out = sum(link.packets_out for link in links)
    bad = sum(link.bad_data for link in links)
    unknown = sum(link.unknown for link in links)
    signing = signing_rejects(links)
    c = counters
    parts = ", ".join(f"{k} {v}" for k, v in c.rejected.items() if v) or "none"
    return (f"sitl ({firmware}): sim {sim_s:.3f} s in {wall_s:.1f} s wall, packets in "
            f"{p_in} out {p_out}, bad data {bad}, unknown ids {unknown}, rejected "
            f"{c.rejected_total} ({parts}), signing rejected {sum(signing.values())} ("
            + ", ".join(f"{k} {v}" for k, v in signing.items()) + f"), "
            f"ticks {ticks} (stale {stale}, resends {resends}), failsafes {c.failsafes}"
            + (f", handler errors {c.handler_errors}" if c.handler_errors else ""))
