"""A recorded run read back for the sinks (viewer, video, plots): log, scenario, model.

The sinks take ``LOG_OR_RUN_DIR``: a run folder (``DIR/log.mcap``) or an MCAP file. The
model is rebuilt from the scenario embedded in the log (so a run with extra bodies, a
dummy mass for instance, is drawn with them; a policy the scenario names is never loaded,
the log holds what it did), and the pose at any time is interpolated
linearly between the logged ticks: the pitch and yaw angles and, when the log has them
(``dummy.qw .. dummy.qz``), the dummy mass's ball-joint quaternion (normalised linear
interpolation; a log written before those columns leaves the joint where ``mjData`` has it,
at rest for a fresh one), and the propellers turning with the rotor speeds
(:class:`twin.plant.propellers.PropellerMotion`). Sinks never step the physics: they only set
``qpos`` and call ``mj_kinematics`` and ``mj_camlight`` on their own ``mjData``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np
import yaml

from twin.plant.dummy_mass import JOINT as DUMMY_JOINT, QUAT_COLUMNS as DUMMY_QUAT
from twin.core.errors import ScenarioError
from twin.io.log import LogData, read
from twin.plant.naming import JointIndices, joint_indices
from twin.plant.propellers import PropellerMotion
from twin.config.scenario import Scenario, parse_scenario

__all__ = ["Replay", "resolve_log", "load_replay", "load_replays", "measured_ghost"]


def resolve_log(path: str | Path) -> Path:
    """The MCAP file of ``path`` (a run folder or the file itself).

    Raises:
        ScenarioError: nothing there, or a folder without ``log.mcap``.
    """
    p = Path(path)
    if p.is_dir():
        p = p / "log.mcap"
        if not p.is_file():
            raise ScenarioError(str(path), "", "expected a run folder with log.mcap (none there)")
        return p
    if not p.exists():
        raise ScenarioError(str(path), "", "no such file or folder (expected a run folder or a log.mcap)")
    return p


@dataclass
class Replay:
    """One logged run: its arrays, scenario and model, and the pose at any time.

    Attributes:
        path: the MCAP file.
        label: a short name for menus and legends.
        log: the arrays (columns as in :mod:`twin.sim.recording`, SI units).
        scenario: the resolved scenario of the run.
        model: the MuJoCo model rebuilt from the scenario.
        sliding_names: the controller's sliding-variable signals (``ctrl.<name>`` columns).
        propellers: the propellers driven by the logged rotor speeds (None when the log has none).
    """

    path: Path
    label: str
    log: LogData
    scenario: Scenario
    model: mujoco.MjModel = field(repr=False)
    sliding_names: tuple[str, ...] = ()
    idx: JointIndices = field(init=False, repr=False)
    _ball: tuple[int, np.ndarray] | None = field(init=False, repr=False, default=None)
    propellers: PropellerMotion | None = field(init=False, repr=False, default=None)

    def __post_init__(self) -> None:
        self.idx = joint_indices(self.model)
        names = {self.model.joint(j).name for j in range(self.model.njnt)}
        if DUMMY_JOINT in names and all(c in self.log.recording for c in DUMMY_QUAT):
            adr = int(self.model.joint(DUMMY_JOINT).qposadr[0])
            self._ball = adr, np.column_stack([self.log[c] for c in DUMMY_QUAT])
        self.propellers = PropellerMotion.from_log(self.model, self.t, self.column)

    @property
    def t(self) -> np.ndarray:
        """Log tick times, s."""
        return self.log["t"]

    @property
    def period(self) -> float:
        """Log period, s (the scenario's control period when the log has a single row)."""
        t = self.t
        return float(t[1] - t[0]) if len(t) > 1 else self.scenario.control_period

    @property
    def duration(self) -> float:
        """Time covered by the log, s: last tick time plus one log period (0 if empty)."""
        return float(self.t[-1] + self.period) if len(self.t) else 0.0

    @property
    def t_end(self) -> float:
        """Time of the last logged tick, s."""
        return float(self.t[-1]) if len(self.t) else 0.0

    def column(self, name: str) -> np.ndarray | None:
        """A column, or None when this run's log lacks it."""
        return self.log[name] if name in self.log.recording else None

    def value_at(self, name: str, t: float) -> float:
        """``name`` interpolated linearly at time ``t`` (s), clamped to the logged range."""
        return float(np.interp(t, self.t, self.log[name]))

    def angles_at(self, t: float) -> tuple[float, float]:
        """True (pitch, yaw) at time ``t``, rad."""
        return self.value_at("state.pitch", t), self.value_at("state.yaw", t)

    def ball_quat_at(self, t: float) -> np.ndarray | None:
        """The dummy mass's ball-joint quaternion (w, x, y, z) at ``t``: normalised linear
        interpolation between the logged ticks (clamped to the logged range); None when the
        log has no such columns or the samples there are not finite."""
        if self._ball is None:
            return None
        quats, times = self._ball[1], self.t
        if len(times) == 1 or t <= times[0]:
            q = quats[0].copy()
        elif t >= times[-1]:
            q = quats[-1].copy()
        else:
            i = int(np.searchsorted(times, t, side="right")) - 1
            a = (t - times[i]) / (times[i + 1] - times[i])
            q0, q1 = quats[i], quats[i + 1]
            q = (1.0 - a) * q0 + a * (q1 if q0 @ q1 >= 0.0 else -q1)  # q and -q: the same rotation
        norm = float(np.sqrt(q @ q))
        if not (np.isfinite(norm) and norm > 1e-9):
            return None
        return q / norm

    def pose(self, data: mujoco.MjData, t: float) -> None:
        """Put ``data`` (of :attr:`model`) in the recorded pose at ``t``: kinematics and the
        camera and light poses (``mj_camlight``), nothing that steps or calls a control callback."""
        pitch, yaw = self.angles_at(t)
        data.qpos[self.idx.pitch_qpos] = pitch
        data.qpos[self.idx.yaw_qpos] = yaw
        if self._ball is not None:
            q = self.ball_quat_at(t)
            if q is not None:
                adr = self._ball[0]
                data.qpos[adr:adr + 4] = q
        if self.propellers is not None:  # blade angles and blur from the rotor speeds
            self.propellers.apply(self.model, data, t)
        mujoco.mj_kinematics(self.model, data)
        mujoco.mj_camlight(self.model, data)


def load_replay(path: str | Path, *, label: str | None = None) -> Replay:
    """Read the log at ``path`` (run folder or MCAP file) and rebuild its model.

    Raises:
        ScenarioError: no log there, or a file that is not a log of this twin.
    """
    from twin.sim.instance import PlantInstance
    from twin.sim.runtime import Simulation  # the model and controller as the run built them

    file = resolve_log(path)
    try:
        log = read(file)
        scenario = parse_scenario(yaml.safe_load(log.scenario_yaml))
    except ScenarioError:
        raise
    except Exception as err:  # noqa: BLE001 - any unreadable file is one line of bad input
        raise ScenarioError(str(path), "", f"expected an aero2-twin MCAP log ({type(err).__name__}: {err})") from None
    if log.recording.n == 0:
        raise ScenarioError(str(path), "", "the log holds no ticks")
    name = label or (file.parent.name if file.name == "log.mcap" else file.stem)
    if log.status != "ok":
        name += f" ({log.status})"
    if getattr(scenario.controller, "runs_code", False):  # a policy: never loaded to read its log
        return Replay(file, name, log, scenario, PlantInstance.from_scenario(scenario).model, ())
    sim = Simulation(scenario)
    return Replay(file, name, log, scenario, sim.model, tuple(sim.controller.sliding_names))


def measured_ghost(replay: Replay) -> Replay | None:
    """The measurement in an ``aero2-twin replay`` log (``measured.*`` columns) as a run of
    its own, drawn as a ghost beside the twin: its ``state.*`` are the measured channels
    (the twin's where a channel was not measured). None for a log without a measurement."""
    rec = replay.log.recording
    measured = [c for c in rec.columns if c.startswith("measured.")]
    if not measured:
        return None
    data = rec.data.copy()
    for col in measured:
        target = f"state.{col.split('.', 1)[1]}"
        if target in rec:
            data[:, rec.columns.index(target)] = rec[col]
    log = LogData(type(rec).from_arrays(rec.columns, data), replay.log.scenario_yaml, replay.log.status,
                  replay.log.error)
    return Replay(replay.path, f"measured ({replay.label})", log, replay.scenario, replay.model)


def load_replays(paths: Sequence[str | Path]) -> list[Replay]:
    """:func:`load_replay` of each path, each followed by its :func:`measured_ghost` when it
    has one; labels made unique by appending ``#2``, ``#3`` ..."""
    replays = []
    for p in paths:
        r = load_replay(p)
        replays += [r] + [g for g in (measured_ghost(r),) if g is not None]
    seen: dict[str, int] = {}
    for r in replays:
        n = seen.get(r.label, 0) + 1
        seen[r.label] = n
        if n > 1:
            r.label = f"{r.label} #{n}"
    return replays
