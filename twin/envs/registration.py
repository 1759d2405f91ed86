"""Gymnasium ids of the Aero 2 twin, registered by :func:`register_envs`.

==================  ==========================================================
id                  environment
==================  ==========================================================
Aero2Track-v0       ``track`` (``reference="square"``; ``"smoothed"`` by kwarg)
Aero2Hold-v0        ``hold``
Aero2Recover-v0     ``recover``
Aero2Scenario-v0    any scenario file: ``gym.make("Aero2Scenario-v0", scenario=path)``
FwmavHover-v0       the four-wing MAV's hover (:mod:`twin.envs.fwmav_hover`)
==================  ==========================================================

Every id has the single environment :class:`twin.envs.gym_env.Aero2Env` as its entry
point and the Batch-stepped :class:`twin.envs.vector.Aero2VectorEnv` as its
``vector_entry_point`` (``gym.make_vec(id, num_envs=N)``). Importing :mod:`twin.envs`
registers them; the package also declares :func:`register_envs` under the
``gymnasium.envs`` entry-point group (pyproject.toml) for tools that load that group
(gymnasium 1.x itself no longer does, so ``import twin.envs`` or the id form
``"twin.envs:Aero2Track-v0"`` is what makes ``gym.make`` find them).
"""

from __future__ import annotations

import gymnasium as gym

__all__ = ["ENV_IDS", "register_envs"]

ENV_IDS = {"Aero2Track-v0": {"task": "track"}, "Aero2Hold-v0": {"task": "hold"},
           "Aero2Recover-v0": {"task": "recover"}, "Aero2Scenario-v0": {}}


def register_envs() -> None:
    """Register :data:`ENV_IDS` with gymnasium (again: a no-op)."""
    for env_id, defaults in ENV_IDS.items():
        if env_id in gym.registry:
            continue
        gym.register(id=env_id, entry_point="twin.envs.gym_env:Aero2Env", kwargs=dict(defaults),
                     vector_entry_point="twin.envs.vector:Aero2VectorEnv")
    if "FwmavHover-v0" not in gym.registry:
        gym.register(id="FwmavHover-v0", entry_point="twin.envs.fwmav_hover:FwmavHoverEnv")
