"""dm_control Tasks of the Aero 2 twin (track, hold, recover) and :func:`load`.

A task is an :class:`~twin.envs.spec.EnvSpec` (what the plant and the episode are) played
through :class:`~twin.envs.core.PlantIO` on an :class:`~twin.envs.physics.Aero2Physics`;
:func:`load` returns the ``control.Environment`` (control period a whole multiple of the
physics step, as dm_control checks; ``legacy_step=False``: plain ``mj_step``, as the
scenario runs). Observations are an ordered dict: ``angles`` (encoder pitch, yaw, rad),
``rates`` (their backward difference, rad/s), ``reference`` (pitch, yaw, rates), ``last_action``
and, with ``observer=True``, ``estimate`` (Luenberger xhat): :mod:`controllers.observation`;
see :mod:`twin.envs.core` for the action, the reward and the episode's end (a discount of 1
at the time limit).
"""

from __future__ import annotations

import collections
from typing import Any

import numpy as np
from dm_control.rl import control
from dm_env import specs

from twin.envs.core import PlantIO, plant_instance
from twin.envs.physics import Aero2Physics
from twin.envs.spec import EnvSpec, task_spec

__all__ = ["Aero2Task", "load", "environment"]

_GROUPS = (("angles", slice(0, 2)), ("rates", slice(2, 4)), ("reference", slice(4, 8)),
           ("last_action", slice(8, 10)))


class Aero2Task(control.Task):
    """One :class:`EnvSpec` as a dm_control Task.

    Args:
        spec: the environment's spec.
        random: a seed, a ``numpy.random.Generator`` or None (fresh entropy).
    """

    def __init__(self, spec: EnvSpec, random: int | np.random.Generator | None = None) -> None:
        self.spec = spec
        self.plant = plant_instance(spec)
        self.random = np.random.default_rng(random)
        self.io: PlantIO | None = None
        self._params = None
        self._reward = 0.0
        self._truncated = False

    def make_physics(self) -> Aero2Physics:
        """The Physics of the spec's nominal plant."""
        return Aero2Physics.from_mjmodel(self.plant.model)

    def _bind(self, physics: Aero2Physics) -> None:
        if self.io is None:
            self.io = PlantIO(self.spec, 1, self.plant)
        self.io.bind([physics.data.ptr])

    def initialize_episode(self, physics: Aero2Physics) -> None:
        if self.io is None:
            self._bind(physics)
        episode = self.io.draw_episode(self.random)
        if episode.params != (self._params or self.io.nominal):  # a new draw: a new model, fresh data
            physics.set_mjmodel(plant_instance(self.spec, episode.params).model)
        self._params = episode.params
        self._bind(physics)
        self.io.start(0, episode, physics.model.ptr)
        self._reward, self._truncated = 0.0, False

    def before_step(self, action, physics: Aero2Physics) -> None:
        self.io.apply(np.asarray(action, dtype=float).reshape(1, 2))

    def after_step(self, physics: Aero2Physics) -> None:
        _, reward, truncated = self.io.advance()
        self._reward, self._truncated = float(reward[0]), bool(truncated[0])

    def action_spec(self, physics: Aero2Physics) -> specs.BoundedArray:
        return specs.BoundedArray((2,), np.float64, -1.0, 1.0, name="voltages_over_v_max")

    def observation_spec(self, physics: Aero2Physics) -> collections.OrderedDict:
        out = collections.OrderedDict((name, specs.Array((2,) if name != "reference" else (4,), np.float64, name))
                                      for name, _ in _GROUPS)
        if self.spec.observer:
            out["estimate"] = specs.Array((4,), np.float64, "estimate")
        return out

    def get_observation(self, physics: Aero2Physics) -> collections.OrderedDict:
        row = self.io.obs[0]
        out = collections.OrderedDict((name, row[s].copy()) for name, s in _GROUPS)
        if self.spec.observer:
            out["estimate"] = row[10:14].copy()
        return out

    def get_reward(self, physics: Aero2Physics) -> float:
        return self._reward

    def get_termination(self, physics: Aero2Physics) -> float | None:
        return 1.0 if self._truncated else None  # the time limit: not a terminal state


def environment(spec: EnvSpec, *, random: int | np.random.Generator | None = None) -> control.Environment:
    """The dm_control Environment of any :class:`EnvSpec`."""
    task = Aero2Task(spec, random)
    return control.Environment(task.make_physics(), task, control_timestep=spec.period, legacy_step=False)


def load(task: str, *, random: int | np.random.Generator | None = None, **options: Any) -> control.Environment:
    """``track``, ``hold`` or ``recover`` as a dm_control Environment.

    Args:
        task: the task name (:data:`twin.envs.spec.TASKS`).
        random: a seed, a Generator or None.
        **options: :func:`twin.envs.spec.task_spec` options (``reference``, ``control_timestep``,
            ``sets``, ``observer``, ``randomization``, ``reward``...).
    """
    return environment(task_spec(task, **options), random=random)
