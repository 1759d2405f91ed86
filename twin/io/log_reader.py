"""Read a twin's MCAP log back into numpy arrays, complete or cut short.

The records are read in file order (``mcap.stream_reader.StreamReader``, chunk CRCs checked),
so the summary and footer are not needed: a log whose run was killed (SIGKILL, power loss)
is read up to its last complete chunk and reported with status ``incomplete`` (its
``aero2.run`` record, written after the last chunk, is missing). The signal
topics are cut to the ticks every one of them holds.

What changed between log versions, and what the reader does about it:

* logs of before ``/aero2/tf`` and ``/aero2/scene`` (signal topics only): read the same;
* a file without the ``aero2.columns`` metadata is no log of the twin: one-line
  :class:`~twin.core.errors.ScenarioError` naming the file and the missing record.
"""

from __future__ import annotations

import json
import os
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import orjson
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata
from mcap.stream_reader import StreamReader
from mcap.writer import MCAP0_MAGIC

from twin.core.errors import ScenarioError
from twin.core.files import not_regular
from twin.sim.recording import Recording

__all__ = ["LogData", "read", "read_records", "INCOMPLETE"]

INCOMPLETE = "incomplete"
"""Status of a log whose writer never finished (no ``aero2.run`` record, or no summary)."""

_CUT = (McapError, struct.error, EOFError, ValueError)  # what a record cut short raises


@dataclass(frozen=True)
class LogData:
    """A log read back: a :class:`Recording` at the log rate, the scenario and the run status
    (``ok``, ``failed``, ``interrupted`` or ``incomplete``)."""

    recording: Recording
    scenario_yaml: str
    status: str
    error: str

    def __getitem__(self, column: str) -> np.ndarray:
        return self.recording[column]


def read_records(path: str | Path) -> tuple[dict[str, dict[str, str]], dict[str, list[bytes]]]:
    """The metadata and the message data per topic, up to the first record cut short."""
    meta: dict[str, dict[str, str]] = {}
    topics: dict[int, str] = {}
    per_topic: dict[str, list[bytes]] = {}
    with open(path, "rb") as stream:
        try:
            for record in StreamReader(stream, validate_crcs=True).records:
                if isinstance(record, Message):
                    per_topic[topics[record.channel_id]].append(record.data)
                elif isinstance(record, Channel):
                    topics[record.id] = record.topic
                    per_topic.setdefault(record.topic, [])
                elif isinstance(record, Metadata):
                    meta[record.name] = record.metadata
        except _CUT:
            pass
    return meta, per_topic


def read(path: str | Path) -> LogData:
    """Read an MCAP log of the twin (twin/io/log_stream.py) into one column per signal.

    Raises:
        ScenarioError: ``path`` is missing, no regular file (a FIFO would block, a device
            never end), or no log of the twin.
    """
    try:
        kind = not_regular(os.stat(path))
    except FileNotFoundError:
        raise ScenarioError(str(path), "", "file not found") from None
    if kind is not None:
        raise ScenarioError(str(path), "", f"expected an MCAP log file, found {kind}")
    with open(path, "rb") as stream:
        if stream.read(len(MCAP0_MAGIC)) != MCAP0_MAGIC:
            raise ScenarioError(str(path), "", "expected an aero2-twin MCAP log (the file does not start as MCAP)")
    meta, per_topic = read_records(path)
    if "aero2.columns" not in meta or "scenario" not in meta:
        raise ScenarioError(str(path), "", "expected an aero2-twin MCAP log (no aero2.columns and scenario "
                            "metadata: written by another program)")
    mapping: dict[str, dict[str, str]] = json.loads(meta["aero2.columns"]["json"])
    decoded = {topic: orjson.loads(b"[" + b",".join(per_topic.get(topic, [])) + b"]") for topic in mapping}
    with_messages = [msgs for msgs in decoded.values() if msgs]
    n = min(map(len, with_messages)) if with_messages else 0
    columns: list[str] = ["t"]
    arrays: list[np.ndarray] = [np.array([m["t"] for m in with_messages[0][:n]], dtype=float)
                                if n else np.zeros(0)]
    for topic, fields in mapping.items():
        msgs = decoded[topic][:n]
        for name, col in fields.items():
            columns.append(col)
            arrays.append(np.array([np.nan if m[name] is None else m[name] for m in msgs], dtype=float)
                          if len(msgs) == n else np.full(n, np.nan))
    data = np.column_stack(arrays) if n else np.zeros((0, len(columns)))
    run = meta.get("aero2.run")
    if run is None:  # written when the run ends, after the last chunk
        reached = f"t = {arrays[0][-1]:.3f} s" if n else "no tick"
        status, error = INCOMPLETE, f"the log ends at {reached}: its run did not finish (killed?)"
    else:
        status, error = run.get("status", "ok"), run.get("error", "")
    return LogData(Recording.from_arrays(columns, data), meta["scenario"]["yaml"], status, error)
