"""The sanity bounds of every number of a scenario, as docs/scenario-format.md's table lists them.

Bounds are declared next to each field (``Field(ge=..., le=...)`` or an ``Annotated`` type
such as :data:`twin.config.scenario.AngleDeg`); :func:`bounds_rows` reads them back from
the models, so the documentation cannot drift from the code (a test compares the two).
Regenerate the table with ``python -m twin.config.bounds``.
Numbers without a declared upper bound are held to ``|x| <= 1e9`` (floats) and
``|x| <= 2**63 - 1`` (integers) by :class:`twin.core.strict.StrictModel`.
"""

from __future__ import annotations

import dataclasses
import re
import types
import typing
from typing import Annotated, Any, Literal, Union

import annotated_types as at
from pydantic import BaseModel
from pydantic.fields import FieldInfo

__all__ = ["bounds_rows", "bounds_table", "TABLE_START", "TABLE_END"]

TABLE_START = "<!-- bounds table: python -m twin.config.bounds -->"
TABLE_END = "<!-- end of the bounds table -->"


def _limits(metadata) -> tuple[str, str]:
    lo = hi = ""
    for m in metadata:
        if isinstance(m, FieldInfo):
            sub = _limits(m.metadata)
            lo, hi = sub[0] or lo, sub[1] or hi
        elif isinstance(m, at.Ge):
            lo = f">= {m.ge:g}"
        elif isinstance(m, at.Gt):
            lo = f"> {m.gt:g}"
        elif isinstance(m, at.Le):
            hi = f"<= {m.le:g}"
        elif isinstance(m, at.Lt):
            hi = f"< {m.lt:g}"
    return lo, hi


def _tag(model: type[BaseModel]) -> str | None:
    field = model.model_fields.get("type")
    if field is not None and typing.get_origin(field.annotation) is Literal:
        return str(typing.get_args(field.annotation)[0])
    return None


def _walk(annotation: Any, metadata: list, path: str, rows: list, seen: set) -> None:
    origin = typing.get_origin(annotation)
    if origin is Annotated:
        base, *extra = typing.get_args(annotation)
        _walk(base, [*metadata, *extra], path, rows, seen)
        return
    if origin in (Union, types.UnionType):
        for arg in typing.get_args(annotation):
            if arg is not type(None):
                _walk(arg, metadata, path, rows, seen)
        return
    if origin in (list, tuple):
        for arg in typing.get_args(annotation)[:1]:
            _walk(arg, [], f"{path}[i]", rows, seen)
        return
    if origin is dict:
        _walk(typing.get_args(annotation)[1], [], f"{path}.<name>", rows, seen)
        return
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        tag = _tag(annotation)
        prefix = f"{path} ({tag})" if tag and path else path
        if (prefix, annotation) in seen:
            return
        seen.add((prefix, annotation))
        for name, field in annotation.model_fields.items():
            _walk(field.annotation, list(field.metadata), f"{prefix}.{name}" if prefix else name, rows, seen)
        return
    if dataclasses.is_dataclass(annotation):  # a law's gains (twin.core.strict.from_mapping)
        hints = typing.get_type_hints(annotation)
        for f in dataclasses.fields(annotation):
            declared = [at.Gt(0)] if f.name in getattr(annotation, "POSITIVE", ()) else \
                [at.Ge(0)] if f.name in getattr(annotation, "NONNEGATIVE", ()) else []
            _walk(hints[f.name], declared, f"{path}.{f.name}", rows, seen)
        return
    if annotation in (int, float):
        lo, hi = _limits(metadata)
        if lo or hi:
            limit = "1e9" if annotation is float else "2**63 - 1"  # StrictModel's general limits
            rows.append((path, lo or f">= -{limit}", hi or f"<= {limit}"))


def bounds_rows(model: type[BaseModel] | None = None) -> list[tuple[str, str, str]]:
    """(key path, lower bound, upper bound) of every number with a declared bound (the other
    side is StrictModel's general limit)."""
    if model is None:
        from twin.config.scenario import Scenario

        model = Scenario
    rows: list[tuple[str, str, str]] = []
    _walk(model, [], "", rows, set())
    return list(dict.fromkeys(rows))


_AXIS = re.compile(r"\.(pitch|yaw)(?=[ .\[]|$)")
_TAGGED = re.compile(r"^(.*?) \(([\w|]+)\)(.*)$")


def _merged(rows: list[tuple[str, str, str]]) -> list[tuple[str, str, str]]:
    """Rows with the per-axis copies as ``<axis>`` and the members of a union that share a
    bound as ``(a/b/c)``."""
    rows = list(dict.fromkeys((_AXIS.sub(".<axis>", k), lo, hi) for k, lo, hi in rows))
    groups: dict[tuple, list[str]] = {}
    order: list[tuple] = []
    for key, lo, hi in rows:
        m = _TAGGED.match(key)
        gkey = (m.group(1), m.group(3), lo, hi) if m else (key, None, lo, hi)
        if gkey not in groups:
            groups[gkey] = []
            order.append(gkey)
        if m:
            groups[gkey].append(m.group(2))
    out = []
    for prefix, tail, lo, hi in order:
        tags = groups[(prefix, tail, lo, hi)]
        out.append((f"{prefix} ({'/'.join(tags)}){tail}" if tail is not None else prefix, lo, hi))
    return out


def bounds_table() -> str:
    """The Markdown table of :func:`bounds_rows` for the scenario file (docs/scenario-format.md)."""
    lines = ["| key | lower | upper |", "|---|---|---|"]
    lines += [f"| `{key}` | {lo} | {hi} |" for key, lo, hi in _merged(bounds_rows())]
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    print(TABLE_START)
    print(bounds_table())
    print(TABLE_END)
