"""MCAP logs of a four-wing MAV flight (JSON-schema channels, Foxglove opens them).

======================  =========================================================
topic                   fields (SI units; angles and rates in the paper's axes)
======================  =========================================================
``/fwmav/state``        ``pos_x, pos_y, pos_z`` (m, MuJoCo world, z up), ``vel_*`` (m/s),
                        ``roll, pitch, yaw`` (rad), ``p, q, r`` (rad/s)
``/fwmav/estimate``     the onboard estimate ``roll, pitch, p, q``
``/fwmav/reference``    ``roll, pitch`` asked by the outer loop, ``target_x/y/z`` (m)
``/fwmav/control``      law output ``nu_e, nu_f``, notch output ``cmd_e, cmd_f``, applied
                        ``flap_hz, e, f, yaw`` and the flapping ``phase`` (rad)
``/fwmav/controller``   the law's ``s``, gain ``M`` and ``h`` per axis
======================  =========================================================

Every message carries ``t`` (s); the scenario is embedded as the metadata record
``scenario`` and the attachment ``scenario.yaml``, the recorded column names (in order) as
the metadata record ``fwmav.columns`` (``names``: a JSON list; :func:`column_field` maps a
column to its message field).

:class:`FwmavLogWriter` writes the log as the flight goes: the head (schemas, channels, the
metadata and the attachment) when it opens, each block of tick rows as MCAP chunks at once
(:class:`twin.io.mcap_bulk.McapStream`, flushed to the operating system), the summary when it
finishes. A flight killed outright leaves a file that :mod:`twin.io.fwmav_replay` reads up to its
last complete chunk. :func:`write_fwmav_log` writes a flight's rows in one block, atomically.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import BinaryIO

import numpy as np

from twin.core.files import atomic_stream
from twin.io.foxglove_scene import json_rows, number_columns
from twin.io.mcap_bulk import ChannelMessages, ChannelSpec, McapStream

__all__ = ["FWMAV_TOPICS", "COLUMNS_RECORD", "column_field", "FwmavLogWriter", "write_fwmav_log"]

FWMAV_TOPICS = {"pos": "/fwmav/state", "vel": "/fwmav/state", "att": "/fwmav/state", "rate": "/fwmav/state",
                "est": "/fwmav/estimate", "ref": "/fwmav/reference", "target": "/fwmav/reference",
                "nu": "/fwmav/control", "cmd": "/fwmav/control", "act": "/fwmav/control", "flap": "/fwmav/control",
                "s": "/fwmav/controller", "M": "/fwmav/controller", "h": "/fwmav/controller"}
"""Column prefix -> topic."""
_BARE = {"att", "rate", "est", "ref", "flap"}   # field = the column's name after the prefix
COLUMNS_RECORD = "fwmav.columns"
"""Name of the metadata record that lists the recorded columns."""


def column_field(column: str) -> str:
    """The message field of a recorded column (``att.roll`` -> ``roll``, ``pos.x`` -> ``pos_x``)."""
    prefix, _, rest = column.partition(".")
    return rest if prefix in _BARE else f"{prefix}_{rest}"


class FwmavLogWriter:
    """The log of one flight, written to ``stream`` (a binary file positioned at 0) block by block.

    Args:
        stream: where the MCAP file goes.
        columns: the recorded column names (``t`` first).
        scenario_yaml: the resolved scenario, embedded.
        every: log every ``every``-th tick row.
    """

    def __init__(self, stream: BinaryIO, columns: tuple[str, ...], *, scenario_yaml: str, every: int = 1) -> None:
        self.columns, self.every = tuple(columns), int(every)
        self.ticks = 0  # rows received
        self._t = self.columns.index("t")
        topics: dict[str, list[str]] = {}
        for col in self.columns[1:]:
            topics.setdefault(FWMAV_TOPICS[col.partition(".")[0]], []).append(col)
        specs, self._templates = [], []
        for topic, cols in topics.items():
            names = [column_field(c) for c in cols]
            props = {"t": {"type": "number"}, **{n: {"type": "number"} for n in names}}
            schema = json.dumps({"title": topic, "type": "object", "properties": props}).encode()
            specs.append(ChannelSpec(topic, topic.strip("/").replace("/", "."), "jsonschema", schema, "json"))
            self._templates.append((("{" + ",".join(f'"{n}":%s' for n in ["t", *names]) + "}").encode(),
                                    [self._t] + [self.columns.index(c) for c in cols]))
        metadata = [("scenario", {"yaml": scenario_yaml}), (COLUMNS_RECORD, {"names": json.dumps(list(columns))})]
        self._mcap = McapStream(stream, specs, library="aero2-twin", metadata=metadata,
                                attachments=[("scenario.yaml", "application/yaml", scenario_yaml.encode())])

    def write(self, rows: np.ndarray) -> None:
        """Append the next consecutive tick rows (n, len(columns)): every ``every``-th tick of the flight."""
        first = (-self.ticks) % self.every
        self.ticks += len(rows)
        kept = rows[first::self.every]
        if not len(kept):
            return
        log_ns = np.round(kept[:, self._t] * 1e9).astype(np.int64)
        self._mcap.write_block([ChannelMessages(log_ns, json_rows(template, number_columns(kept[:, cols])))
                                for template, cols in self._templates])

    def finish(self) -> None:
        """Write the summary and the footer: the file is then complete."""
        self._mcap.finish()


def write_fwmav_log(path: str | Path, columns: tuple[str, ...], data: np.ndarray, *, scenario_yaml: str,
                    every: int = 1) -> None:
    """Write the flight's rows (every ``every``-th) to an MCAP file at ``path``, atomically, in one block."""
    with atomic_stream(path) as stream:
        writer = FwmavLogWriter(stream, columns, scenario_yaml=scenario_yaml, every=every)
        writer.write(data)
        writer.finish()
