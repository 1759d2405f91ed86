"""MCAP logs of a run: JSON-schema channels (Foxglove opens them) and a numpy reader.

Channels (one message per log tick, log time in ns from the start of the run):

======================  =========================================================
topic                   fields (SI units: rad, rad/s, V, N m)
======================  =========================================================
``/aero2/state``        true ``pitch, yaw, pitch_rate, yaw_rate``
``/aero2/measurement``  encoder ``pitch, yaw``
``/aero2/estimate``     the observer's ``pitch, yaw, pitch_rate, yaw_rate``
``/aero2/reference``    ``pitch, yaw`` and their rates and accelerations
``/aero2/control``      commanded, applied (saturated) volts and motor lag states
``/aero2/controller``   the law's other signals (phi, P, v, gains ... per axis)
``/aero2/disturbance``  ``voltage_pitch, voltage_yaw, torque_pitch, torque_yaw``
``/aero2/dummy_mass``   the dummy mass's world ``x, y, z`` (m), ``swing`` from the
                        vertical (rad) and its ball joint's quaternion ``qw, qx, qy,
                        qz`` (the replay's pose); only with ``plant.dummy_mass``
``/aero2/rotor``        rotor speeds ``front_speed, back_speed`` (rad/s); rig mode only
``/aero2/measured``     a measurement replayed by ``aero2-twin replay``: any of ``pitch,
                        yaw`` (rad), their rates, rotor speeds; replay logs only
======================  =========================================================

Every message also carries ``t`` (s). The resolved scenario is embedded twice: as the
metadata record ``scenario`` (key ``yaml``) and as the attachment ``scenario.yaml``.
The metadata record ``aero2.columns`` maps every field back to its recording column,
and ``aero2.run`` holds the run's status and error, so a log of a failed run says so.
Messages are encoded after the run, from the recorded arrays (never in the loop), in bulk:
about 1 us per message (benchmarks/bench_log.py) against 8-9 us with one
``mcap.writer.Writer.add_message`` call per message.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import orjson
from mcap.reader import make_reader

from twin.core.errors import ScenarioError
from twin.core.files import atomic_stream, not_regular
from twin.io.mcap_bulk import ChannelMessages, write_mcap
from twin.sim.recording import Recording

__all__ = ["TOPICS", "OPTIONAL_TOPICS", "write_log", "read", "LogData", "topic_columns"]

TOPICS = ("/aero2/state", "/aero2/measurement", "/aero2/estimate", "/aero2/reference",
          "/aero2/control", "/aero2/controller", "/aero2/disturbance")
OPTIONAL_TOPICS = ("/aero2/dummy_mass", "/aero2/rotor", "/aero2/measured")
"""Written only when the recording has their columns."""


def topic_columns(columns: tuple[str, ...]) -> dict[str, dict[str, str]]:
    """topic -> {message field: recording column} for a recording's columns."""
    out: dict[str, dict[str, str]] = {t: {} for t in TOPICS + OPTIONAL_TOPICS}
    for col in columns:
        if col == "t":
            continue
        group, _, rest = col.partition(".")
        if group == "state":
            out["/aero2/state"][rest] = col
        elif group == "meas":
            out["/aero2/measurement"][rest] = col
        elif group == "ref":
            out["/aero2/reference"][rest] = col
        elif group in ("u_cmd", "u_applied", "act", "u_actuator"):
            out["/aero2/control"][f"{group}_{rest}"] = col
        elif group == "dist":
            out["/aero2/disturbance"][rest] = col
        elif group == "dummy":
            out["/aero2/dummy_mass"][rest] = col
        elif group in ("rotor", "measured"):
            out[f"/aero2/{group}"][rest] = col
        elif group == "ctrl":
            if rest.startswith("xhat."):
                out["/aero2/estimate"][rest[len("xhat."):]] = col
            else:
                out["/aero2/controller"][rest.replace(".", "_")] = col
        else:
            raise ValueError(f"column {col!r} has no topic")
    return out


def _schema(title: str, fields: list[str]) -> bytes:
    props = {"t": {"type": "number", "description": "time since the start, s"}}
    props.update({f: {"type": "number"} for f in fields})
    return json.dumps({"title": title, "type": "object", "properties": props}).encode()


def write_log(path: str | Path, recording: Recording, *, every: int, scenario_yaml: str,
              status: str = "ok", error: str | None = None) -> None:
    """Write ``recording`` (every ``every``-th tick) to an MCAP file, atomically.

    The file is written beside ``path`` (fsync) and renamed over it when complete, so a
    reader never sees a half-written log. The JSON messages are formatted a column at a
    time (orjson: shortest round-trip floats, NaN and infinities as null) and put into
    one template per topic; the MCAP records are built in bulk (twin/io/mcap_bulk.py).
    """
    mapping = {topic: fields for topic, fields in topic_columns(recording.columns).items()
               if fields or topic not in OPTIONAL_TOPICS}
    rows = recording.data[::every]
    t = rows[:, recording.columns.index("t")]
    log_ns = np.round(t * 1e9).astype(np.int64)
    channels = []
    for topic, fields in mapping.items():
        names = list(fields)
        cols = [recording.columns.index("t")] + [recording.columns.index(fields[n]) for n in names]
        channels.append(ChannelMessages(
            topic=topic, schema_name=topic.strip("/").replace("/", "."), schema_encoding="jsonschema",
            schema=_schema(topic, names), message_encoding="json", log_ns=log_ns,
            data=_json_messages(["t", *names], rows[:, cols])))
    metadata = [("scenario", {"yaml": scenario_yaml}), ("aero2.columns", {"json": json.dumps(mapping)}),
                ("aero2.run", {"status": status, "error": error or ""})]
    with atomic_stream(path) as stream:
        write_mcap(stream, channels, library="aero2-twin", metadata=metadata,
                   attachments=[("scenario.yaml", "application/yaml", scenario_yaml.encode())])


def _json_messages(names: list[str], values: np.ndarray) -> list[bytes]:
    """One JSON object per row of ``values`` with the keys ``names`` (numbers; NaN and
    infinities, which JSON lacks, become null)."""
    if not len(values):
        return []
    template = b"{" + b",".join(f'"{n}":%s'.encode() for n in names) + b"}"
    cols = [orjson.dumps(np.ascontiguousarray(values[:, j]), option=orjson.OPT_SERIALIZE_NUMPY)[1:-1].split(b",")
            for j in range(values.shape[1])]
    return [template % row for row in zip(*cols)]


@dataclass(frozen=True)
class LogData:
    """A log read back: a :class:`Recording` at the log rate, the scenario and the run status."""

    recording: Recording
    scenario_yaml: str
    status: str
    error: str

    def __getitem__(self, column: str) -> np.ndarray:
        return self.recording[column]


def read(path: str | Path) -> LogData:
    """Read an MCAP log written by :func:`write_log` into numpy arrays (one column each).

    Raises:
        ScenarioError: ``path`` is no regular file (a FIFO would block, a device never end).
    """
    try:
        kind = not_regular(os.stat(path))
    except FileNotFoundError:
        raise ScenarioError(str(path), "", "file not found") from None
    if kind is not None:
        raise ScenarioError(str(path), "", f"expected an MCAP log file, found {kind}")
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        mapping = json.loads(meta["aero2.columns"]["json"])
        per_topic: dict[str, list[dict]] = {t: [] for t in mapping}
        for _schema, channel, message in reader.iter_messages():
            per_topic.setdefault(channel.topic, []).append(json.loads(message.data))
    columns: list[str] = ["t"]
    arrays: list[np.ndarray] = []
    times = None
    for topic, fields in mapping.items():
        msgs = per_topic.get(topic, [])
        if times is None and msgs:
            times = np.array([m["t"] for m in msgs], dtype=float)
        for name, col in fields.items():
            columns.append(col)
            arrays.append(np.array([np.nan if m[name] is None else m[name] for m in msgs], dtype=float))
    n = 0 if times is None else len(times)
    data = np.column_stack([times if times is not None else np.zeros(0)] +
                           [a if len(a) == n else np.full(n, np.nan) for a in arrays]) if n else \
        np.zeros((0, len(columns)))
    return LogData(Recording.from_arrays(columns, data), meta["scenario"]["yaml"],
                   meta.get("aero2.run", {}).get("status", "ok"), meta.get("aero2.run", {}).get("error", ""))
