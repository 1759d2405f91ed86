"""What an Aero 2 environment is made of: a scenario, a control period and the task's extras.

Every environment of :mod:`twin.envs` is a validated :class:`~twin.config.scenario.Scenario`
(plant, physics, references, disturbances, duration) driven by a policy instead of its
``controller`` section, at the environment's own control period. The three tasks are
scenarios built here; ``Aero2Scenario-v0`` takes any scenario file. The plant section
passes through unchanged (motor lag, encoders, dummy mass, actuator stage, parameter set and
overrides; the rig physics the parameter set selects), so an environment simulates the
plant a scenario run simulates.

=========  ==============================================================================
task       what it is
=========  ==============================================================================
track      the paper's references (Fellag & Belhocine): squares of +-15 deg pitch / 20 s and +-30 deg
           yaw / 30 s (``reference="square"``, as scenarios/sta3_tracking.yaml) or the same
           with rate- and acceleration-limited edges (``"smoothed"``, 20 deg/s, 20 deg/s^2,
           as scenarios/sta3_smoothed.yaml), under the disturbances of eq. (14); 60 s.
hold       hold level (0, 0) against Park, Kim & Suk's dummy mass (89 g, 10 deg initial swing at a
           random azimuth) and eq. (14), plus a 0.002 N m pitch torque step at 10 s; 30 s.
recover    return to level (0, 0) from a random attitude: pitch U(-45, 45) deg, yaw U(-90, 90)
           deg, rates U(-20, 20) deg/s each (drawn at every reset); 20 s.
=========  ==============================================================================

The scenario's ``controller`` section is the classical baseline of the task (the tuned
3-STA of scenarios/sta3_tracking.yaml): :func:`twin.envs.evaluate.evaluate_policy` and
``aero2-twin compare`` run it beside a policy on the same plant.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from twin.core.errors import ScenarioError
from twin.config.scenario import Scenario, apply_set, load_scenario, parse_scenario
from twin.envs.randomization import ParameterRandomizer

__all__ = ["EnvSpec", "InitialRanges", "RewardWeights", "TASKS", "task_spec", "scenario_spec",
           "DEFAULT_CONTROL_TIMESTEP"]

DEFAULT_CONTROL_TIMESTEP = 0.01
"""s: 100 Hz. The Aero 2's motors lag by 0.155 s and its slowest mode is about 1 Hz (the
dummy mass swings at 1.44 Hz), so 100 Hz is ample for a policy; it is ten physics steps of
the scenarios' 1 ms step."""

D2R = math.pi / 180.0

_EQ14 = [  # eq. (14) of Fellag & Belhocine, on the motor voltages (V)
    {"type": "sinusoid", "axis": "pitch", "channel": "voltage", "amplitude": 0.2, "omega_rad_s": 1.0,
     "offset": 0.5},
    {"type": "sinusoid", "axis": "yaw", "channel": "voltage", "amplitude": 0.2, "omega_rad_s": 1.0,
     "offset": -1.0},
]
_STA3 = {  # the tuned 3-STA of scenarios/sta3_tracking.yaml: the classical baseline of every task
    "type": "sta3", "rate": 1000.0, "pitch": {"k1": 1.0, "k2": 0.5, "k3": 0.05},
    "yaw": {"k1": 1.0, "k2": 0.5, "k3": 0.05}, "observer_poles": [-20.0, -21.0, -22.0, -23.0],
    "sliding_epsilon": [0.03, 0.03]}
_REFERENCES = {
    "square": {"pitch": {"type": "square", "amplitude_deg": 15.0, "period": 20.0},
               "yaw": {"type": "square", "amplitude_deg": 30.0, "period": 30.0}},
    "smoothed": {"pitch": {"type": "smoothed_square", "amplitude_deg": 15.0, "period": 20.0,
                           "max_rate_deg_s": 20.0, "max_accel_deg_s2": 20.0},
                 "yaw": {"type": "smoothed_square", "amplitude_deg": 30.0, "period": 30.0,
                         "max_rate_deg_s": 20.0, "max_accel_deg_s2": 20.0}},
}


@dataclass(frozen=True)
class InitialRanges:
    """Half-widths of the uniform initial attitude drawn at every reset (deg, deg/s), centred
    on the scenario's ``plant.initial``."""

    pitch_deg: float = 0.0
    yaw_deg: float = 0.0
    pitch_rate_deg_s: float = 0.0
    yaw_rate_deg_s: float = 0.0

    @property
    def active(self) -> bool:
        return any((self.pitch_deg, self.yaw_deg, self.pitch_rate_deg_s, self.yaw_rate_deg_s))


@dataclass(frozen=True)
class RewardWeights:
    """Reward per control step (see :mod:`twin.envs.core`):
    ``-(angle (c(e_pitch) + c(e_yaw)) + effort (a_front^2 + a_back^2))``, c(e) = 2 (1 - cos e)
    (e^2 for small e, at most 4), e in rad, a in [-1, 1]."""

    angle: float = 1.0      # 1/rad^2
    effort: float = 0.01    # per normalized action squared


@dataclass(frozen=True)
class EnvSpec:
    """Everything an environment is built from.

    Attributes:
        name: the task name (``track``, ``hold``, ``recover``) or the scenario's name.
        scenario: the plant, physics, references, disturbances and duration (its
            ``controller`` is the classical baseline, unused by the environment).
        control_timestep: s, a whole multiple of ``scenario.physics.timestep``.
        initial: the random initial attitude drawn at each reset.
        reward: the reward weights.
        observer: add the Luenberger observer's estimate (eqs. 5-7 of Fellag & Belhocine, poles of
            ``observer_poles``, exact at the control period) to the observation.
        observer_poles: 1/s.
        randomization: a :class:`twin.envs.randomization.ParameterRandomizer` or None; the
            scenario's ``plant.uncertainty`` becomes one when this is None.
    """

    name: str
    scenario: Scenario
    control_timestep: float = DEFAULT_CONTROL_TIMESTEP
    initial: InitialRanges = field(default_factory=InitialRanges)
    reward: RewardWeights = field(default_factory=RewardWeights)
    observer: bool = False
    observer_poles: tuple[float, ...] = (-20.0, -21.0, -22.0, -23.0)
    randomization: ParameterRandomizer | None = None

    def __post_init__(self) -> None:
        dt = self.scenario.physics.timestep
        ratio = self.control_timestep / dt
        if not (math.isfinite(ratio) and round(ratio) >= 1 and abs(ratio - round(ratio)) <= 1e-9 * ratio):
            raise ValueError(f"control_timestep: expected a whole multiple of the physics step "
                             f"({dt:g} s), got {self.control_timestep!r}")
        problem = self.scenario.plant.actuator.check(1.0 / self.period)
        if problem:
            raise ValueError(f"control_timestep: the actuator stage cannot run at it: {problem}")
        if self.n_steps < 1:
            raise ValueError(f"control_timestep: expected at most the duration ({self.scenario.duration:g} s)")

    @property
    def n_substeps(self) -> int:
        """Physics steps per control step."""
        return int(round(self.control_timestep / self.scenario.physics.timestep))

    @property
    def period(self) -> float:
        """The control period as the physics sees it, n_substeps x timestep, s."""
        return self.n_substeps * self.scenario.physics.timestep

    @property
    def n_steps(self) -> int:
        """Control steps per episode (the time limit)."""
        return int(math.floor(self.scenario.duration / self.period + 1e-9))


TASKS = ("track", "hold", "recover")


def _task_raw(task: str, reference: str) -> tuple[dict, InitialRanges]:
    base = {"seed": 0, "physics": {"timestep": 0.001, "integrator": "Euler"},
            "plant": {"params": "fellag2024", "stiffness": "gravity"}, "controller": copy.deepcopy(_STA3),
            "metrics": {"settle_window": 5.0}}
    if task == "track":
        if reference not in _REFERENCES:
            raise ValueError(f"reference: expected one of {sorted(_REFERENCES)}, got {reference!r}")
        return {**base, "name": f"track_{reference}", "duration": 60.0,
                "description": f"track the paper's {reference} references under eq. (14)",
                "reference": copy.deepcopy(_REFERENCES[reference]), "disturbances": copy.deepcopy(_EQ14)}, \
            InitialRanges()
    if task == "hold":
        base["plant"]["dummy_mass"] = {"initial_swing_deg": 10.0, "random_azimuth": True}
        return {**base, "name": "hold", "duration": 30.0,
                "description": "hold level against the dummy mass, eq. (14) and a pitch torque step",
                "disturbances": copy.deepcopy(_EQ14) + [
                    {"type": "step", "axis": "pitch", "channel": "torque", "time": 10.0, "value": 0.002}]}, \
            InitialRanges()
    if task == "recover":
        return {**base, "name": "recover", "duration": 20.0, "description": "recover level from a random attitude",
                "metrics": {"settle_window": 10.0}}, \
            InitialRanges(pitch_deg=45.0, yaw_deg=90.0, pitch_rate_deg_s=20.0, yaw_rate_deg_s=20.0)
    raise ValueError(f"task: expected one of {list(TASKS)}, got {task!r}")


def task_spec(task: str, *, reference: str = "square", control_timestep: float = DEFAULT_CONTROL_TIMESTEP,
              sets: dict[str, Any] | None = None, **options: Any) -> EnvSpec:
    """The :class:`EnvSpec` of one of :data:`TASKS`.

    Args:
        task: ``track``, ``hold`` or ``recover``.
        reference: ``square`` or ``smoothed`` (track only).
        control_timestep: s.
        sets: scenario overrides, ``{"plant.motor_lag": 0.1, ...}`` (the keys of ``run --set``).
        **options: further :class:`EnvSpec` fields (``observer``, ``reward``, ``randomization``...).
    """
    raw, initial = _task_raw(task, reference)
    source = f"<task {task}>"
    for key, value in (sets or {}).items():
        raw = apply_set(raw, f"{key}={json.dumps(value)}", source)  # JSON is YAML
    scenario = parse_scenario(raw, source)
    options.setdefault("initial", initial)
    return EnvSpec(task, scenario, control_timestep, **options)


def scenario_spec(scenario: Scenario | str | Path, *, control_timestep: float = DEFAULT_CONTROL_TIMESTEP,
                  **options: Any) -> EnvSpec:
    """The :class:`EnvSpec` of any scenario (a validated one or a file path, loaded with
    :func:`twin.config.scenario.load_scenario`; a bad file is a one-line ScenarioError)."""
    if not isinstance(scenario, Scenario):
        scenario = load_scenario(scenario)
    try:
        return EnvSpec(scenario.name, scenario, control_timestep, **options)
    except ValueError as err:
        raise ScenarioError(scenario.name, "control_timestep", str(err).partition(": ")[2]) from None
