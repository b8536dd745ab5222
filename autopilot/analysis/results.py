"""Analysis results as JSON: ``report.json`` and ``--json`` output carry no NaN or inf."""

from __future__ import annotations

from typing import Any

import numpy as np


def json_safe(x: Any) -> Any:
    """Non-finite floats as None (JSON has no NaN or inf), recursively."""
    if isinstance(x, float) and not np.isfinite(x):
        return None
    if isinstance(x, dict):
        return {k: json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [json_safe(v) for v in x]
    return x
