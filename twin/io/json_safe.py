"""JSON that every reader accepts: non-finite numbers written as ``null``, never ``NaN``."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

__all__ = ["finite_or_none", "dumps"]


def finite_or_none(value: Any) -> Any:
    """``value`` with every non-finite float (NaN, +-inf) replaced by None, numpy scalars and
    arrays as Python numbers and lists, recursively through dicts, lists and tuples."""
    if isinstance(value, dict):
        return {str(k): finite_or_none(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [finite_or_none(v) for v in value]
    if isinstance(value, np.ndarray):
        return finite_or_none(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    return value


def dumps(value: Any) -> str:
    """``json.dumps`` of :func:`finite_or_none` (indent 2; ``allow_nan=False`` guards the rule)."""
    return json.dumps(finite_or_none(value), indent=2, allow_nan=False)
