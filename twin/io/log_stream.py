"""Write a run's log as it runs: blocks of recorded ticks become MCAP chunks at once.

:class:`LogEncoder` takes consecutive control-tick rows (the recording's columns), keeps every
``every``-th tick (the log rate) and makes, per block; :class:`LogWriter` appends them to the file:

* the signal topics of :mod:`twin.io.log_schema` (JSON, units in the schema);
* ``/aero2/tf`` (``foxglove.FrameTransforms``): the moving bodies' frames at every logged
  tick, and every frame at the first tick of each logged second (a late viewer, or one that
  seeks, finds the fixed frames within a second);
* ``/aero2/scene`` (``foxglove.SceneUpdate``): the rig's geoms (:mod:`twin.io.foxglove_scene`),
  at the first tick of each logged second, and the propellers alone at the ticks where their
  blur (blades fading into a translucent disc above 30 rad/s) changes.

The Foxglove messages are JSON with the JSON schemas of :mod:`twin.io.foxglove_schemas`, so
they are built in bulk like the signals (about 1 us per message, benchmarks/bench_log.py)
instead of through the SDK's per-message calls. Each block is also handed to the ``sinks``
(``sink(topic, log_ns, messages)``: the live WebSocket server, twin/apps/live_stream.py).

The resolved scenario (metadata ``scenario`` and attachment ``scenario.yaml``) and the column
map (metadata ``aero2.columns``) are written when the writer opens; the run's status
(metadata ``aero2.run``) and the summary when it finishes. A file whose writer never finished
(the process was killed) is read up to its last complete chunk (twin/io/log_reader.py).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from typing import BinaryIO

import mujoco
import numpy as np

from twin.io.foxglove_scene import FrameTree, SceneMessages, json_rows, number_columns
from twin.io.foxglove_schemas import json_schema
from twin.io.log_schema import OPTIONAL_TOPICS, schema_name, signal_schema, topic_columns
from twin.io.mcap_bulk import ChannelMessages, ChannelSpec, McapStream

__all__ = ["LogEncoder", "LogWriter", "Sink", "TF_TOPIC", "SCENE_TOPIC", "LIBRARY", "channel_specs"]

TF_TOPIC = "/aero2/tf"
SCENE_TOPIC = "/aero2/scene"
LIBRARY = "aero2-twin"
Sink = Callable[[str, np.ndarray, Sequence[bytes]], None]
"""Receives each block of a topic: (topic, log times in ns, JSON messages)."""


def _mapping(columns: Sequence[str]) -> dict[str, dict[str, str]]:
    return {topic: fields for topic, fields in topic_columns(tuple(columns)).items()
            if fields or topic not in OPTIONAL_TOPICS}


def channel_specs(columns: Sequence[str], *, scene: bool) -> list[ChannelSpec]:
    """The channels of a log of a recording with ``columns``: the signal topics, then (with a
    model, ``scene``) the transforms and the scene."""
    specs = [ChannelSpec(topic, schema_name(topic), "jsonschema", signal_schema(topic, fields), "json")
             for topic, fields in _mapping(columns).items()]
    if scene:
        specs += [ChannelSpec(TF_TOPIC, "foxglove.FrameTransforms", "jsonschema",
                              json_schema("foxglove.FrameTransforms"), "json"),
                  ChannelSpec(SCENE_TOPIC, "foxglove.SceneUpdate", "jsonschema",
                              json_schema("foxglove.SceneUpdate"), "json")]
    return specs


class LogEncoder:
    """The messages of consecutive control-tick rows, per topic (see the module docstring).

    Args:
        columns: the recording's column names.
        every: log every ``every``-th control tick (``Scenario.ticks_per_log``).
        period: the control period, s (integrates the recorded rotor speeds).
        model: the run's MjModel: with it the messages include ``/aero2/tf`` and ``/aero2/scene``.
        log_rate_hz: the log rate (the fixed frames and the scene are repeated once per
            ``round(log_rate_hz)`` logged ticks).
    """

    def __init__(self, columns: Sequence[str], *, every: int, period: float,
                 model: mujoco.MjModel | None = None, log_rate_hz: float = 100.0) -> None:
        self.columns = tuple(columns)
        self.every, self.period = int(every), float(period)
        self.mapping = _mapping(self.columns)
        index = {c: i for i, c in enumerate(self.columns)}
        self._t = index["t"]
        # every column the signal topics log, formatted once per block; each topic's positions in it
        self._logged = sorted({self._t} | {index[c] for fields in self.mapping.values() for c in fields.values()})
        at = {c: i for i, c in enumerate(self._logged)}
        self._templates = [(topic, ("{" + ",".join(f'"{n}":%s' for n in ["t", *fields]) + "}").encode(),
                            [at[self._t]] + [at[index[c]] for c in fields.values()])
                           for topic, fields in self.mapping.items()]
        self._model = model
        self._repeat = max(1, int(round(log_rate_hz)))
        self.specs = channel_specs(self.columns, scene=model is not None)
        self.reset()

    def reset(self) -> None:
        """Start again at tick 0 (a new run on the same columns)."""
        self._tree = FrameTree(self._model, self.columns) if self._model is not None else None
        self._scene = SceneMessages(self._model, self._tree.propellers) if self._tree is not None else None
        self.ticks = 0      # rows received
        self.logged = 0     # rows logged

    def encode(self, rows: np.ndarray) -> list[tuple[str, np.ndarray, list[bytes]]]:
        """(topic, log times in ns, JSON messages) of the next consecutive tick rows (n, len(columns))."""
        rows = np.asarray(rows, dtype=np.float64)
        n = len(rows)
        first = (-self.ticks) % self.every
        qpos_all = self._tree.qpos(rows, self.period) if self._tree is not None and n else None
        picked = np.arange(first, n, self.every)
        self.ticks += n
        if not len(picked):
            return []
        kept = rows[picked]
        log_ns = np.round(kept[:, self._t] * 1e9).astype(np.int64)
        numbers = number_columns(kept[:, self._logged])
        blocks = [(topic, log_ns, json_rows(template, [numbers[c] for c in cols]))
                  for topic, template, cols in self._templates]
        if self._tree is not None:
            blocks += self._foxglove(qpos_all[picked], log_ns, kept)
        self.logged += len(picked)
        return blocks

    def _foxglove(self, qpos: np.ndarray, log_ns: np.ndarray, rows: np.ndarray) -> list:
        """The ``/aero2/tf`` and ``/aero2/scene`` messages of the logged ``rows`` (their ``qpos``):
        the whole scene once a second, the propellers again when their blur changes."""
        full = np.flatnonzero((self.logged + np.arange(len(qpos))) % self._repeat == 0)
        tf = self._tree.transforms_json(qpos, log_ns, full)
        at, scene = self._scene.encode([self._tree.rotor_speed(p, rows) for p in self._scene.propellers], full)
        return [(TF_TOPIC, log_ns, tf), (SCENE_TOPIC, log_ns[at], scene)]


class LogWriter:
    """The log of one run, written to ``stream`` block by block (see the module docstring).

    Args:
        stream: a binary file positioned at 0.
        columns, every, period, model, log_rate_hz: as :class:`LogEncoder`.
        scenario_yaml: the resolved scenario, embedded.
        sinks: also receive every block (the live stream).
    """

    def __init__(self, stream: BinaryIO, columns: Sequence[str], *, every: int, period: float,
                 scenario_yaml: str, model: mujoco.MjModel | None = None, log_rate_hz: float = 100.0,
                 sinks: Sequence[Sink] = ()) -> None:
        self.encoder = LogEncoder(columns, every=every, period=period, model=model, log_rate_hz=log_rate_hz)
        self._sinks = tuple(sinks)
        self._mcap = McapStream(
            stream, self.encoder.specs, library=LIBRARY,
            metadata=[("scenario", {"yaml": scenario_yaml}),
                      ("aero2.columns", {"json": json.dumps(self.encoder.mapping)})],
            attachments=[("scenario.yaml", "application/yaml", scenario_yaml.encode())])

    def write(self, rows: np.ndarray) -> None:
        """Append the next consecutive tick rows (n, len(columns)) to the log."""
        blocks = self.encoder.encode(rows)
        if not blocks:
            return
        self._mcap.write_block([ChannelMessages(ns, msgs) for _topic, ns, msgs in blocks])
        for sink in self._sinks:
            for topic, ns, msgs in blocks:
                sink(topic, ns, msgs)

    def finish(self, status: str = "ok", error: str | None = None) -> None:
        """Write the run's status and the summary; the file is then complete."""
        self._mcap.finish([("aero2.run", {"status": status, "error": error or ""})])

    def refinish(self, status: str, error: str | None) -> None:
        """Finish again with another status (a signal came while the outputs were written)."""
        self._mcap.reopen()
        self.finish(status, error)
