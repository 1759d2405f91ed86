"""A Gymnasium VectorEnv of N Aero 2 twins stepped in one :class:`mujoco.batch.Batch` call.

``gym.make_vec("Aero2Track-v0", num_envs=N)`` builds it (the ``vector_entry_point`` of every
Aero 2 id). Each step runs the command half of the control tick of each of the N
environments (:class:`~twin.envs.core.PlantIO`: the tick's ``end``, writing the Batch's
``ctrl`` and ``qfrc_applied`` rows), then ``Batch.step(nstep=n_substeps)`` advances all N
simulations on the Batch's thread pool (GIL released; bit-identical to stepping N MjData one
after another), then the measurement half (the tick's ``begin``, reading the ``qpos`` and
``qvel`` rows). No physics callback is installed: the environment's control period is a
whole number of physics steps and the controls are held over it, so the policy's action is
simply the state the Batch starts from, which is what the scenario runs do between their
control ticks.

Sub-environment i is the single :class:`~twin.envs.gym_env.Aero2Env` seeded with
``seed + i`` (``reset(seed=s)``; a list gives one seed each): the same draws in the same
order, so the vector env returns what N single environments (e.g. gymnasium's
SyncVectorEnv) return. Autoreset: ``NEXT_STEP`` (gymnasium's default): the step after an
episode ended resets that sub-environment and returns its first observation, reward 0,
neither terminated nor truncated. Under domain randomization every reset compiles that
sub-environment's model and the Batch runs each simulation on its own model
(``Batch.set_models``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import mujoco.batch
import numpy as np
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from twin.config.scenario import Scenario
from twin.envs.core import PlantIO, checked_actions, plant_instance
from twin.envs.gym_env import make_spaces
from twin.envs.tick_rows import batch_rows
from twin.envs.spec import EnvSpec, scenario_spec, task_spec

__all__ = ["Aero2VectorEnv"]


class Aero2VectorEnv(VectorEnv):
    """N Aero 2 environments on one mujoco.batch.Batch (module docstring).

    Args:
        num_envs: N.
        task, spec, scenario, **options: as :class:`~twin.envs.gym_env.Aero2Env`.
        nthread: Batch threads (0: all CPUs).
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, task: str = "track", *, spec: EnvSpec | None = None,
                 scenario: str | Path | Scenario | None = None, nthread: int = 0,
                 **options: Any) -> None:
        if not isinstance(num_envs, int) or num_envs < 1:
            raise ValueError(f"num_envs: expected a positive integer, got {num_envs!r}")
        if spec is None:
            spec = scenario_spec(scenario, **options) if scenario is not None else task_spec(task, **options)
        self.env_spec = spec
        self.num_envs = num_envs
        self.single_observation_space, self.single_action_space = make_spaces(spec)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        plant = plant_instance(spec)
        self.model = plant.model
        self._params = [plant.params] * num_envs
        self._models: list[mujoco.MjModel] | None = None
        self.batch = mujoco.batch.Batch(self.model, nsim=num_envs, nthread=nthread)
        b = self.batch
        self.io = PlantIO(spec, num_envs, plant)
        self.io.bind(batch_rows(b, self.model))
        self._nsub = spec.n_substeps
        self._rngs: list[np.random.Generator] = [seeding.np_random()[0] for _ in range(num_envs)]
        self._autoreset = np.zeros(num_envs, dtype=bool)
        self._all = np.arange(num_envs, dtype=np.int32)

    def _start(self, ids: np.ndarray) -> None:
        """Draw and start a new episode in each sub-environment of ``ids``."""
        episodes = {int(i): self.io.draw_episode(self._rngs[i]) for i in ids}
        changed = False
        for i, ep in episodes.items():
            if ep.params != self._params[i]:
                if self._models is None:
                    self._models = [self.model] * self.num_envs
                self._models[i] = plant_instance(self.env_spec, ep.params).model
                self._params[i] = ep.params
                changed = True
        if changed:
            self.batch.set_models(self._models)
        self.batch.reset(ids=np.asarray(ids, dtype=np.int32), stage=mujoco.mjtStage.mjSTAGE_NONE)
        for i, ep in episodes.items():
            self.io.start(i, ep, self.model if self._models is None else self._models[i])

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict | None = None):
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected {self.num_envs} seeds, got {len(seeds)}")
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
            self._np_random, self._np_random_seed = seeding.np_random(seeds[0])
        self._start(self._all)
        self._autoreset[:] = False
        return self.io.obs.astype(np.float32), {}

    def step(self, actions):
        actions = checked_actions(actions, self.num_envs)  # refused before any state changes
        n = self.num_envs
        rewards = np.zeros(n)
        truncated = np.zeros(n, dtype=bool)
        if self._autoreset.any():
            done = np.flatnonzero(self._autoreset).astype(np.int32)
            self._start(done)
            live = np.flatnonzero(~self._autoreset).astype(np.int32)
            if live.size:
                self.io.apply(actions[live], live)
                self.batch.step(ids=live, nstep=self._nsub)
                _, rewards[live], truncated[live] = self.io.advance(live)
        else:
            self.io.apply(actions)
            self.batch.step(nstep=self._nsub)
            _, rewards, truncated = self.io.advance()
        self._autoreset = truncated.copy()
        return self.io.obs.astype(np.float32), rewards, np.zeros(n, dtype=bool), truncated, {}

    def close_extras(self, **kwargs: Any) -> None:
        self.batch = None
