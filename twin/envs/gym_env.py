"""Gymnasium environment of the Aero 2 twin (``Aero2Track-v0``, ``Aero2Hold-v0``,
``Aero2Recover-v0``, ``Aero2Scenario-v0``).

Observation: :mod:`controllers.observation` (a float32 Box of 10 values, 14 with
``observer=True``, bounded by :data:`~controllers.observation.OBSERVATION_BOUNDS`); action and
reward: :mod:`twin.envs.core` (actions in [-1, 1]^2, the motor voltages over 24 V). ``reset(seed=s)`` seeds the episode's Generator
(``self.np_random``); every random draw of the episode comes from it, in a fixed order
(plant parameters under randomization, initial attitude, dummy mass azimuth, encoder
noise), so a seed gives the same episode bit for bit. Episodes are
truncated at the task's duration; ``info`` carries the true state (``state``: pitch, yaw,
rates), the applied volts (``u_applied``) and the time (``t``).

The Gymnasium contract at the boundary: ``step()`` before ``reset()``, after truncation or
after a step that raised is ``gymnasium.error.ResetNeeded``; an action that is not two
finite real numbers (NaN, infinity, complex, another shape) is a ``ValueError`` raised
before the state changes (:func:`twin.envs.core.checked_actions`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np

from twin.envs.core import PlantIO, checked_actions, plant_instance
from twin.sim.runtime import check_warnings
from controllers.observation import OBSERVATION_BOUNDS
from twin.envs.spec import EnvSpec, scenario_spec, task_spec
from twin.config.scenario import Scenario

__all__ = ["Aero2Env", "make_spaces"]


def make_spaces(spec: EnvSpec) -> tuple[gym.spaces.Box, gym.spaces.Box]:
    """(observation space, action space) of one environment."""
    bound = OBSERVATION_BOUNDS[:10 + (4 if spec.observer else 0)].astype(np.float32)
    obs = gym.spaces.Box(-bound, bound, dtype=np.float32)
    act = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    return obs, act


class Aero2Env(gym.Env):
    """One Aero 2 twin as a Gymnasium environment.

    Args:
        task: ``track``, ``hold`` or ``recover`` (ignored when ``spec`` or ``scenario`` is given).
        spec: a ready :class:`EnvSpec`.
        scenario: a scenario file path or a validated Scenario (``Aero2Scenario-v0``).
        render_mode: None or ``rgb_array`` (MuJoCo's off-screen renderer, 480 x 640).
        **options: :func:`twin.envs.spec.task_spec` / :func:`scenario_spec` options.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, task: str = "track", *, spec: EnvSpec | None = None,
                 scenario: str | Path | Scenario | None = None, render_mode: str | None = None,
                 **options: Any) -> None:
        if spec is None:
            spec = scenario_spec(scenario, **options) if scenario is not None else task_spec(task, **options)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
        self.env_spec = spec
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": 1.0 / spec.period}
        self.observation_space, self.action_space = make_spaces(spec)
        plant = plant_instance(spec)
        self._params = plant.params
        self._set_model(plant.model)
        self.io = PlantIO(spec, 1, plant)
        self.observation_names = self.io.observation_names
        """What each observation entry is (twin/envs/core.py)."""
        self._bind()
        self._renderer = self._render_model = None
        self._ended: str | None = "no episode yet"  # why step() needs a reset() first (None: it does not)

    def _set_model(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.data = mujoco.MjData(model)

    def _bind(self) -> None:
        self.io.bind([self.data])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        episode = self.io.draw_episode(self.np_random)
        if episode.params != self._params:
            self._set_model(plant_instance(self.env_spec, episode.params).model)
            self._params = episode.params
            self._bind()
        else:
            mujoco.mj_resetData(self.model, self.data)
        self.io.start(0, episode, self.model)
        self._ended = None
        return self.io.obs[0].astype(np.float32), self._info()

    def step(self, action):
        """One control step. Raises ``gymnasium.error.ResetNeeded`` before a reset and after the
        episode ended (truncation, or a step that failed), ``ValueError`` for an action that is
        not two finite real numbers, before anything changes."""
        if self._ended is not None:
            raise gym.error.ResetNeeded(f"step() after {self._ended}: call reset() first")
        a = checked_actions(action, 1)
        io = self.io
        self._ended = "a step that failed"  # until this one completes
        io.apply(a)
        mujoco.mj_step(self.model, self.data, nstep=self.env_spec.n_substeps)
        check_warnings(self.data)  # MuJoCo resets a diverging state: the episode ends there, as a run does
        obs, reward, truncated = io.advance()
        self._ended = f"the episode was truncated at step {int(io.k[0])}" if truncated[0] else None
        return obs[0].astype(np.float32), float(reward[0]), False, bool(truncated[0]), self._info()

    def _info(self) -> dict:
        io, d = self.io, self.data
        idx = io.idx
        return {"t": float(io.k[0] * io.period),
                "state": np.array([d.qpos[idx.pitch_qpos], d.qpos[idx.yaw_qpos], d.qvel[idx.pitch_dof],
                                   d.qvel[idx.yaw_dof]]),
                "u_applied": io.applied(0)}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None or self._render_model is not self.model:  # a new draw: a new model
            self.close()
            self._renderer, self._render_model = mujoco.Renderer(self.model, 480, 640), self.model
        mujoco.mj_forward(self.model, self.data)
        self._renderer.update_scene(self.data)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
