"""Read a four-wing MAV flight log (:mod:`twin.io.fwmav_log`) back, and pose its model at any time.

:func:`is_fwmav_log` tells a MAV log from an Aero 2 log by its ``/fwmav/state`` channel;
:func:`load_fwmav_replay` reads every column the flight recorded (metadata record
``fwmav.columns``) into one array, parses the embedded scenario and builds the vehicle's
model (with the dummy mass when the scenario hangs one). The records are read in file order
(:func:`twin.io.log_reader.read_records`), so a log whose flight was killed (no summary) is read
up to its last complete chunk. :meth:`FwmavReplay.pose` sets the
free joint from the logged position and attitude (paper-axes Euler angles, rad) and the
visual wings from the logged flapping phase, at the logged tick at or before ``t``; the
dummy mass (its swing is not logged) hangs straight beneath the body.
"""

from __future__ import annotations

import json
import os
import stat
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import orjson
import yaml
from mcap.records import Channel, Chunk, Message
from mcap.stream_reader import StreamReader

from twin.config.fwmav_scenario import FwmavScenario, parse_fwmav_scenario
from twin.core.errors import ScenarioError
from twin.io.fwmav_log import COLUMNS_RECORD, FWMAV_TOPICS, column_field
from twin.io.log_reader import read_records
from twin.io.replay import resolve_log
from twin.plant.fwmav.model import ROOT_JOINT, DummyMassSpec, WingPose, build_fwmav_model
from twin.plant.fwmav.trim import trim_quat

__all__ = ["STATE_TOPIC", "FwmavReplay", "is_fwmav_log", "load_fwmav_replay"]

STATE_TOPIC = "/fwmav/state"


def _channels(file: Path) -> set[str]:
    if not stat.S_ISREG(os.stat(file).st_mode):  # a FIFO or a device would block or never end
        raise OSError(f"{file}: not a regular file")
    topics = set()
    with open(file, "rb") as stream:  # the channels come before the first chunk
        for record in StreamReader(stream).records:
            if isinstance(record, (Chunk, Message)):
                break
            if isinstance(record, Channel):
                topics.add(record.topic)
    return topics


def is_fwmav_log(path: str | Path) -> bool:
    """True when ``path`` (a run folder or an MCAP file) holds a MAV flight log; False for
    anything else, unreadable files included (the Aero 2 reader reports those)."""
    try:
        return STATE_TOPIC in _channels(resolve_log(path))
    except Exception:  # noqa: BLE001 - not a readable MAV log: the caller's reader says why
        return False


@dataclass
class FwmavReplay:
    """One logged MAV flight.

    Attributes:
        path: the MCAP file.
        label: a short name for legends and overlays.
        columns: the recorded column names (:data:`twin.sim.fwmav_run.COLUMNS` and the law's signals).
        data: ticks x columns (SI units, angles in rad, paper axes).
        scenario: the flight's resolved scenario.
        model: the vehicle in its scene (posed by :meth:`pose`).
    """

    path: Path
    label: str
    columns: tuple[str, ...]
    data: np.ndarray
    scenario: FwmavScenario
    model: mujoco.MjModel
    wings: WingPose = field(init=False, repr=False)
    propellers = None  # no rotors to blur (what the viewer asks of an Aero 2 run)

    def __post_init__(self) -> None:
        self.wings = WingPose(self.model)
        self._qadr = int(self.model.joint(ROOT_JOINT).qposadr[0])

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def column(self, name: str) -> np.ndarray | None:
        return self[name] if name in self.columns else None

    @property
    def t(self) -> np.ndarray:
        return self["t"]

    @property
    def t_end(self) -> float:
        return float(self.t[-1])

    @property
    def period(self) -> float:
        """The log's tick, s."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def duration(self) -> float:
        return self.t_end - float(self.t[0])

    def row_at(self, t: float) -> int:
        """Index of the logged tick at or before ``t`` (s), clamped to the log."""
        return int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 1))

    def value_at(self, name: str, t: float) -> float:
        return float(self[name][self.row_at(t)])

    def pose(self, data: mujoco.MjData, t: float) -> None:
        """Pose ``data`` (and the visual wings in ``model``) at the tick at or before ``t`` (s)."""
        k = self.row_at(t)
        row = dict(zip(self.columns, self.data[k].tolist()))
        a = self._qadr
        data.qpos[a:a + 3] = (row["pos.x"], row["pos.y"], row["pos.z"])
        data.qpos[a + 3:a + 7] = trim_quat(row["att.pitch"], row["att.roll"], row["att.yaw"])
        self.wings.set(row["flap.phase"])
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_comPos(self.model, data)  # the tracking cameras follow the subtree's centre of mass
        mujoco.mj_camlight(self.model, data)


def _read(file: Path) -> tuple[tuple[str, ...], np.ndarray, str]:
    meta, per_topic = read_records(file)
    if COLUMNS_RECORD not in meta or "scenario" not in meta:
        raise ScenarioError(str(file), "", f"expected a MAV flight log with the {COLUMNS_RECORD!r} and "
                            "'scenario' metadata records")
    columns = tuple(json.loads(meta[COLUMNS_RECORD]["names"]))
    rows = {topic: [orjson.loads(m) for m in messages] for topic, messages in per_topic.items()}
    n = min((len(v) for v in rows.values()), default=0)
    data = np.empty((n, len(columns)))
    for j, col in enumerate(columns):
        topic = STATE_TOPIC if col == "t" else FWMAV_TOPICS[col.partition(".")[0]]
        key = "t" if col == "t" else column_field(col)
        data[:, j] = [r[key] for r in rows.get(topic, [])[:n]]
    return columns, data, meta["scenario"]["yaml"]


def load_fwmav_replay(path: str | Path, *, label: str | None = None) -> FwmavReplay:
    """Read the MAV flight log at ``path`` (run folder or MCAP file) and build its model.

    Raises:
        ScenarioError: no log there, or a file that is not a MAV flight log of this twin.
    """
    file = resolve_log(path)
    try:
        columns, data, text = _read(file)
        scenario = parse_fwmav_scenario(yaml.safe_load(text), str(file))
    except ScenarioError:
        raise
    except Exception as err:  # noqa: BLE001 - any unreadable file is one line of bad input
        raise ScenarioError(str(path), "", f"expected a MAV flight log ({type(err).__name__}: {err})") from None
    if len(data) == 0:
        raise ScenarioError(str(path), "", "the log holds no ticks")
    dm = scenario.plant.dummy_mass
    model = build_fwmav_model(dummy_mass=DummyMassSpec(mass=dm.mass, length=dm.length) if dm.enabled else None)
    name = label or (file.parent.name if file.name == "log.mcap" else file.stem)
    return FwmavReplay(file, name, columns, data, scenario, model)
