"""How many examples a long property test draws: its full count in the full suite, a tenth (at
least 10) in the unit loop, ``python -m pytest -m unit``, so that loop stays fast while every
property still runs there. ``conftest.py`` sets :data:`UNIT_LOOP` before test modules are
imported, which is when their ``@settings`` are built."""

from __future__ import annotations

UNIT_LOOP = False  # True when the run selects exactly the unit tests (-m unit)


def examples(full: int) -> int:
    """``full`` in the full suite; a tenth of it, at least 10, in the unit loop."""
    return max(10, full // 10) if UNIT_LOOP else full
