"""The pydantic base every configuration model shares (scenario, plant options, controllers).

Every number of every configuration has a sanity bound. A field declares its physical
bounds next to it (``Field(ge=..., le=...)``, listed in docs/scenario-format.md by
:mod:`twin.config.bounds`); every number without an upper bound, anywhere in a model
(lists and mappings included), is held to ``|x| <= FLOAT_LIMIT`` (floats) or
``|x| <= INT_LIMIT`` (integers), so that no value beyond any physical sense (1e300)
reaches a run.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from twin.core.errors import KeyedError

__all__ = ["StrictModel", "FLOAT_LIMIT", "INT_LIMIT", "NAME_PATTERN", "NameField", "from_mapping"]

FLOAT_LIMIT = 1e9
"""Largest magnitude of a float without its own bound (no quantity of the twin comes near)."""
INT_LIMIT = 2**63 - 1
"""Largest magnitude of an integer without its own bound (int64: seeds, counts)."""
NAME_PATTERN = r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$"
"""What a ``name:`` (scenario, sweep file, compare file) may be: it names a folder under
``runs/``, so no path separator, no leading dot or dash."""
NameField = Annotated[str, Field(pattern=NAME_PATTERN, max_length=120)]
"""The type of every ``name:`` key (:data:`NAME_PATTERN`, at most 120 characters)."""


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


def _field_value(name: str, hint: Any, value: Any) -> Any:
    """``value`` of the dataclass field ``name`` as its type ``hint`` wants it (float, int,
    Literal, str), or :class:`KeyedError` naming the key and what was expected."""
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise KeyedError(name, f"Input should be a valid number, got {value!r}")
        if not math.isfinite(value):
            raise KeyedError(name, f"Input should be a finite number, got {value!r}")
        if abs(value) > FLOAT_LIMIT:
            raise KeyedError(name, f"expected a number between -{FLOAT_LIMIT:g} and {FLOAT_LIMIT:g}, got {value:g}")
        return float(value)
    if typing.get_origin(hint) is Literal:
        if value not in typing.get_args(hint) or isinstance(value, bool):
            raise KeyedError(name, f"expected one of {typing.get_args(hint)}, got {value!r}")
        return value
    if isinstance(hint, type) and not isinstance(value, hint):
        raise KeyedError(name, f"expected a {hint.__name__}, got {value!r}")
    return value


def from_mapping(cls: type) -> Any:
    """The pydantic field type of the frozen dataclass ``cls`` (a law's gains): a mapping of
    its fields, checked as a :class:`StrictModel` checks its own (unknown keys, wrong types,
    non-finite or huge numbers are errors), then built by ``cls(**mapping)`` so that the
    dataclass's own defaults and ``__post_init__`` checks are the only ones. An instance of
    ``cls`` passes as it is."""
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]

    def build(value: Any) -> Any:
        if isinstance(value, cls):
            return value
        if not isinstance(value, dict):
            raise KeyedError("", f"expected a mapping of {', '.join(names)}, got {value!r}")
        values = {}
        for key, item in value.items():
            if key not in names:
                raise KeyedError(str(key), "unknown key")
            values[key] = _field_value(key, hints[key], item)
        try:
            return cls(**values)
        except TypeError:  # a field without a default is missing
            missing = next(n for n in names if n not in values)
            raise KeyedError(missing, "required key is missing") from None
        except ValueError as err:  # __post_init__: "name: what was expected"
            key, _, message = str(err).partition(": ")
            raise (KeyedError(key, message) if key in names else KeyedError("", str(err))) from None

    return Annotated[cls, BeforeValidator(build)]
