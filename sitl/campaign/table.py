"""The results table: one CSV row per (run, law), appended as runs finish.

The file is the campaign's memory: a campaign started again on the same folder skips every
(index, law) already in it, so an interrupted campaign resumes where it stopped. A last line cut
short by the interruption is dropped when the file is opened again.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

_INTS = ("index", "plant_seed", "samples")
_BOOLS = ("passed", "completed")
_TEXT = ("law", "reason")


def _parse(row: dict[str, str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in row.items():
        if key in _TEXT:
            out[key] = value
        elif key in _BOOLS:
            out[key] = value == "True"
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
