"""The pydantic base every configuration model shares (scenario, plant options, controllers).

Every number of every configuration has a sanity bound. A field declares its physical
bounds next to it (``Field(ge=..., le=...)``, listed in docs/scenario-format.md by
:mod:`twin.config.bounds`); every number without an upper bound, anywhere in a model
(lists and mappings included), is held to ``|x| <= FLOAT_LIMIT`` (floats) or
``|x| <= INT_LIMIT`` (integers), so that no value beyond any physical sense (1e300)
reaches a run.
"""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, ConfigDict, model_validator

from twin.core.errors import KeyedError

__all__ = ["StrictModel", "FLOAT_LIMIT", "INT_LIMIT"]

FLOAT_LIMIT = 1e9
"""Largest magnitude of a float without its own bound (no quantity of the twin comes near)."""
INT_LIMIT = 2**63 - 1
"""Largest magnitude of an integer without its own bound (int64: seeds, counts)."""


def _out_of_bounds(value: Any, key: str) -> tuple[str, str] | None:
    """(key path, what was expected) of the first number in ``value`` beyond the limits."""
    if isinstance(value, bool) or isinstance(value, BaseModel):
        return None  # a nested model checks its own fields
    if isinstance(value, float):
        if abs(value) > FLOAT_LIMIT:
            return key, f"expected a number between -{FLOAT_LIMIT:g} and {FLOAT_LIMIT:g}, got {value:g}"
    elif isinstance(value, int):
        if abs(value) > INT_LIMIT:
            return key, f"expected an integer of at most 2**63 - 1 in magnitude, got {value:.3g}"
    elif isinstance(value, (list, tuple)):
        for i, v in enumerate(value):
            if (found := _out_of_bounds(v, f"{key}.{i}")) is not None:
                return found
    elif isinstance(value, dict):
        for k, v in value.items():
            if (found := _out_of_bounds(v, f"{key}.{k}")) is not None:
                return found
    return None


class StrictModel(BaseModel):
    """Unknown keys, wrong types, non-finite numbers and numbers beyond the limits are errors."""

    model_config = ConfigDict(strict=True, extra="forbid", allow_inf_nan=False, frozen=True)

    @model_validator(mode="after")
    def _within_limits(self) -> "StrictModel":
        for name in type(self).model_fields:
            found = _out_of_bounds(getattr(self, name), name)
            if found is not None:
                raise KeyedError(*found)
        return self
