"""The checks every parameter dataclass of the twin makes on its float fields, in one place."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterable

__all__ = ["check_number_fields"]


def check_number_fields(obj: object, *, positive: Iterable[str] = (), nonnegative: Iterable[str] = ()) -> None:
    """``ValueError`` (one line: the field, what was expected, the value) unless every field of the
    dataclass ``obj`` is a finite number, those named in ``positive`` > 0 and those in
    ``nonnegative`` >= 0."""
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if not math.isfinite(value):
            raise ValueError(f"{f.name}: expected a finite number, got {value!r}")
    for name in positive:
        if not getattr(obj, name) > 0:
            raise ValueError(f"{name}: expected a positive number, got {getattr(obj, name)!r}")
    for name in nonnegative:
        if not getattr(obj, name) >= 0:
            raise ValueError(f"{name}: expected a number >= 0, got {getattr(obj, name)!r}")
