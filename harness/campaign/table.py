"""The results table: one CSV row per (run, law), appended as runs finish.

The file is the campaign's memory: a campaign started again on the same folder skips every
(index, law) already in it, so an interrupted campaign resumes where it stopped. A last line cut
short by the interruption is dropped when the file is opened again. A file written with other
columns (an older version's) is read as it is, absent columns absent from its rows, and
:func:`rewrite_table` writes it again with the current ones.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

METRICS = ("rms_position_m", "max_position_m", "rms_attitude_deg", "max_attitude_deg",
           "saturation_share", "tilt_rate_rms_share", "tilt_rate_p99_share",
           "final_rho_hat")  # the flight's metrics in a row (autopilot.flight.metrics)
_INTS = ("index", "plant_seed", "samples")
_BOOLS = ("passed", "completed")
_MAYBE = ("trim_feasible",)  # True, False, or None (an empty cell: not known)
_TEXT = ("law", "reason", "trim_limit")


def _parse(row: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in row.items():
        if key in _TEXT:
            out[key] = value
        elif key in _BOOLS:
            out[key] = value == "True"
        elif key in _MAYBE:
            out[key] = {"True": True, "False": False}.get(value)
        elif key in _INTS:
            out[key] = int(value)
        else:
            out[key] = float(value) if value not in ("", "nan") else math.nan
    return out


def read_table(path: Path) -> list[dict[str, Any]]:
    """The rows of a results CSV (typed), without a truncated last line; [] when absent."""
    if not path.exists():
        return []
    text = path.read_text()
    if text and not text.endswith("\n"):  # the run that was being written when stopped
        text = text[: text.rfind("\n") + 1]
        path.write_text(text)
    return [_parse(r) for r in csv.DictReader(text.splitlines())]


def table_columns(path: Path) -> list[str]:
    """The header of a results CSV ([] when absent or empty)."""
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return next(csv.reader(f), [])


def rewrite_table(path: Path, rows: list[dict[str, Any]], columns: list[str]) -> None:
    """Write ``rows`` to ``path`` again with ``columns`` (through a temporary file, so an
    interruption leaves the old file or the new one)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.unlink(missing_ok=True)
    writer = TableWriter(tmp, columns)
    try:
        for row in rows:
            writer.write(row)
    finally:
        writer.close()
    tmp.replace(path)


class TableWriter:
    """Appends rows to a results CSV, flushed one by one.

    Parameters
    ----------
    path : Path
        The CSV file; its header is written when it is new.
    columns : list of str
        Column order.
    """

    def __init__(self, path: Path, columns: list[str]) -> None:
        new = not path.exists() or path.stat().st_size == 0
        self._file = path.open("a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=columns, extrasaction="ignore")
        if new:
            self._writer.writeheader()
            self._file.flush()

    def write(self, row: dict[str, Any]) -> None:
        """Append one row and flush it to disk."""
        self._writer.writerow({k: repr(v) if isinstance(v, float) else v
                               for k, v in row.items()})
        self._file.flush()

    def close(self) -> None:
        """Close the file."""
        self._file.close()
