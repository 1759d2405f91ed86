"""Reading YAML input files safely: every hostile file gets one line, within a second.

What :func:`load_yaml` refuses (each a :class:`~twin.core.errors.ScenarioError`
``FILE: what was expected``):

* anything but a regular file (a folder, a FIFO, ``/dev/zero``), without opening it;
* more than :data:`MAX_FILE_BYTES` (a scenario is a few kB), read no further;
* binary data (a NUL byte) and text that is not UTF-8;
* YAML syntax errors (line and column), several documents in one file;
* duplicate keys in a mapping (YAML forbids them; PyYAML would keep the last silently);
* documents nested deeper than :data:`MAX_DEPTH` or that expand, through aliases, to more
  than :data:`MAX_NODES` values ("billion laughs"), and recursive aliases. These are
  counted on the event stream before any object is built, so the check is linear in
  the file size.
* values no Python type holds (an integer of thousands of digits, a bad date).

:func:`parse_yaml_text` applies the same rules to a YAML value given on the command line
(``--set key=value``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import yaml

from twin.core.errors import ScenarioError
from twin.core.files import not_regular, note_input

__all__ = ["load_yaml", "load_mapping", "parse_yaml_text", "file_kind", "MAX_FILE_BYTES", "MAX_DEPTH", "MAX_NODES"]

MAX_FILE_BYTES = 1 << 20
"""Largest input file read, bytes (1 MiB; the shipped files are 1-5 kB)."""
MAX_DEPTH = 40
"""Deepest nesting of mappings and sequences (a scenario nests about 6 levels)."""
MAX_NODES = 200_000
"""Most values a document may hold once its aliases are expanded."""

_Base = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _Loader(_Base):  # type: ignore[misc, valid-type]
    """SafeLoader that refuses duplicate keys (YAML 1.2: keys of a mapping are unique)."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=True)
                try:
                    duplicate = key in seen
                    seen.add(key)
                except TypeError:
                    continue  # unhashable: the base class says so
                if duplicate:
                    raise yaml.constructor.ConstructorError(
                        None, None, f"duplicate key {key!r}", key_node.start_mark)
        return super().construct_mapping(node, deep)


def _where(mark) -> str:
    return f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""


def _check_shape(text: str, source: str) -> None:
    """Depth and alias-expanded size of the document, from its events (no objects built)."""
    loader = _Loader(text)
    sizes: dict[str, tuple[int, int]] = {}  # anchor -> (values, height) once its node is complete
    stack: list[list] = []  # open collections: [anchor, values, height of the children]
    total = 0
    try:
        while loader.check_event():
            ev = loader.get_event()
            if isinstance(ev, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                stack.append([ev.anchor, 1, 0])
                total += 1
                if len(stack) > MAX_DEPTH:
                    raise ScenarioError(source, "", f"nested deeper than {MAX_DEPTH} levels{_where(ev.start_mark)}")
                continue
            if isinstance(ev, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                anchor, n, h = stack.pop()
                h += 1
                if anchor:
                    sizes[anchor] = (n, h)
            elif isinstance(ev, yaml.ScalarEvent):
                n, h = 1, 1
                total += 1
                if ev.anchor:
                    sizes[ev.anchor] = (1, 1)
            elif isinstance(ev, yaml.AliasEvent):
                if any(open_[0] == ev.anchor for open_ in stack):
                    raise ScenarioError(source, "", f"alias *{ev.anchor} refers to a collection it is part of "
                                                    f"(a recursive document){_where(ev.start_mark)}")
                n, h = sizes.get(ev.anchor, (1, 1))  # an undefined alias: the parser says so next
                total += n
                if len(stack) + h > MAX_DEPTH:
                    raise ScenarioError(source, "", f"alias *{ev.anchor} nests the document deeper than "
                                                    f"{MAX_DEPTH} levels{_where(ev.start_mark)}")
            else:
                continue
            if total > MAX_NODES:
                raise ScenarioError(source, "", f"the document expands to more than {MAX_NODES} values "
                                                f"(aliases included){_where(ev.start_mark)}; expected a scenario-sized file")
            if stack:
                stack[-1][1] += n
                stack[-1][2] = max(stack[-1][2], h)
    finally:
        loader.dispose()


def parse_yaml_text(text: str, source: str) -> Any:
    """Parse YAML text under the rules of the module docstring (raises ScenarioError)."""
    try:
        _check_shape(text, source)
        loader = _Loader(text)
        try:
            return loader.get_single_data()
        finally:
            loader.dispose()
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        problem = getattr(err, "problem", None) or "invalid YAML"
        context = getattr(err, "context", None)
        if isinstance(err, yaml.constructor.ConstructorError) and "duplicate key" not in problem:
            raise ScenarioError(source, "", f"unsupported YAML{_where(mark)}: {problem}") from None
        if "duplicate key" in problem:
            raise ScenarioError(source, "", f"{problem}{_where(mark)}; expected each key once") from None
        if "nesting depth" in problem:  # PyYAML's own limit, met before the event count reaches ours
            raise ScenarioError(source, "", f"nested deeper than {MAX_DEPTH} levels{_where(mark)}") from None
        if context and "single document" in context:
            raise ScenarioError(source, "", f"expected a single YAML document, found another{_where(mark)}") from None
        raise ScenarioError(source, "", f"YAML syntax error{_where(mark) or ' '}: {problem}") from None
    except (ValueError, OverflowError, TypeError, RecursionError, MemoryError) as err:
        if isinstance(err, ScenarioError):
            raise
        message = str(err).splitlines()[0] if str(err) else type(err).__name__
        if "digits" in message:
            message = f"an integer of more than {sys.get_int_max_str_digits()} digits"
        raise ScenarioError(source, "", f"cannot read a value ({message[:120]})") from None


def _read_text(path: Path, source: str) -> str:
    note_input(path)  # an input: no output folder that holds it is replaced
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ScenarioError(source, "", "file not found") from None
    except OSError as err:
        raise ScenarioError(source, "", f"cannot read the file ({err.strerror or err})") from None
    if (kind := not_regular(st)) is not None:
        raise ScenarioError(source, "", f"expected a YAML file, found {kind}")
    if st.st_size > MAX_FILE_BYTES:
        raise ScenarioError(source, "", f"the file has {st.st_size / 1e6:.1f} MB; expected a YAML file of at "
                                        f"most {MAX_FILE_BYTES >> 20} MiB")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as stream:
            data = stream.read(MAX_FILE_BYTES + 1)
    except OSError as err:
        raise ScenarioError(source, "", f"cannot read the file ({err.strerror or err})") from None
    if len(data) > MAX_FILE_BYTES:
        raise ScenarioError(source, "", f"expected a YAML file of at most {MAX_FILE_BYTES >> 20} MiB")
    if data.startswith(b"\x89MCAP"):
        raise ScenarioError(source, "", "expected a YAML file; this is an MCAP log (open it with aero2-twin "
                                        "view, render or plot)")
    nul = data.find(b"\0")
    if nul >= 0:
        raise ScenarioError(source, "", f"expected a YAML text file, found binary data (a NUL byte at offset {nul})")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ScenarioError(source, "", f"expected UTF-8 text, found byte 0x{data[err.start]:02x} at offset "
                                        f"{err.start}") from None


def load_yaml(path: str | Path) -> Any:
    """Read one YAML document from a file (raises ScenarioError, one line)."""
    return parse_yaml_text(_read_text(Path(path), str(path)), str(path))


_COMMAND = {"scenario": "run", "compare": "compare", "sweep": "sweep"}


def load_mapping(path: str | Path, kind: str) -> dict:
    """Read a YAML file that must be a mapping of ``kind`` keys (``"scenario"``, ``"compare"``
    or ``"sweep"``); a file of another kind is one line naming the command that runs it."""
    source = str(path)
    raw = load_yaml(path)
    if not isinstance(raw, dict):
        raise ScenarioError(source, "", f"expected a mapping of {kind} keys at the top level")
    found = file_kind(raw)
    if found is not None and found != kind:
        raise ScenarioError(source, "", f"expected a {kind} file; this looks like a {found} file "
                                        f"(run it with: aero2-twin {_COMMAND[found]} {source})")
    return raw


def file_kind(raw: Any) -> str | None:
    """What kind of input file a loaded mapping looks like: ``"compare"`` (``base`` and
    ``controllers``), ``"sweep"`` (``base``/``scenario`` with ``grid``, ``random`` or
    ``trials``), ``"scenario"`` (``controller`` or ``duration``), else None."""
    if not isinstance(raw, dict):
        return None
    if "controllers" in raw and "base" in raw:
        return "compare"
    if ("base" in raw or "scenario" in raw) and any(k in raw for k in ("grid", "random", "trials")):
        return "sweep"
    if "controller" in raw or "duration" in raw:
        return "scenario"
    return None
