"""MCAP logs of a run, Foxglove-native: signal channels with units, the rig's frames and
geometry; written as the run goes (twin/io/log_stream.py), read back into numpy arrays
(twin/io/log_reader.py).

Channels (log time in ns from the start of the run): the signal topics of
:mod:`twin.io.log_schema` (``/aero2/state``, ``/aero2/measurement``, ``/aero2/estimate``,
``/aero2/reference``, ``/aero2/control``, ``/aero2/controller``, ``/aero2/disturbance``, and
``/aero2/dummy_mass``, ``/aero2/rotor``, ``/aero2/measured`` when the run has them), then
``/aero2/tf`` (``foxglove.FrameTransforms``) and ``/aero2/scene`` (``foxglove.SceneUpdate``)
when the writer has the run's model. The resolved scenario is embedded twice: as the metadata
record ``scenario`` (key ``yaml``) and as the attachment ``scenario.yaml``. The metadata record
``aero2.columns`` maps every field back to its recording column, and ``aero2.run`` holds the
run's status and error, so a log of a failed run says so.
"""

from __future__ import annotations

from pathlib import Path

import mujoco

from twin.core.files import atomic_stream
from twin.io.log_reader import LogData, read
from twin.io.log_schema import OPTIONAL_TOPICS, TOPICS, topic_columns
from twin.io.log_stream import LogWriter
from twin.sim.recording import Recording

__all__ = ["TOPICS", "OPTIONAL_TOPICS", "write_log", "read", "LogData", "topic_columns", "BLOCK_LOGGED_TICKS"]

BLOCK_LOGGED_TICKS = 1000
"""Logged ticks per block when a whole recording is written (10 s at the default 100 Hz)."""


def write_log(path: str | Path, recording: Recording, *, every: int, scenario_yaml: str,
              status: str = "ok", error: str | None = None, model: mujoco.MjModel | None = None,
              period: float = 0.001, log_rate_hz: float = 100.0) -> None:
    """Write ``recording`` (every ``every``-th tick) to an MCAP file, atomically.

    The file is written beside ``path`` (fsync) and renamed over it when complete, so a
    reader never sees a half-written log. The recording is encoded in blocks of
    :data:`BLOCK_LOGGED_TICKS` logged ticks (the batch backends' runs). With ``model`` (the run's MjModel, control
    ``period`` s) the log carries the rig's frames and scene."""
    with atomic_stream(path) as stream:
        writer = LogWriter(stream, recording.columns, every=every, period=period, scenario_yaml=scenario_yaml,
                           model=model, log_rate_hz=log_rate_hz)
        block = BLOCK_LOGGED_TICKS * every
        for start in range(0, recording.n, block):  # bounded encoding memory, as a run streams it
            writer.write(recording.data[start:start + block])
        writer.finish(status, error)
