"""dm_control Physics over the twin's model: named accessors for the Aero 2's joints and motors.

``physics.named.data.qpos['pitch']``, ``physics.named.data.act['front_motor']`` and the
like work as in any dm_control Physics (the names are those of models/aero2.xml); the
methods below return the quantities of the state and input tables of
:mod:`twin.plant.naming`.
"""

from __future__ import annotations

import mujoco
import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_control.mujoco import wrapper

__all__ = ["Aero2Physics"]


class Aero2Physics(dm_mujoco.Physics):
    """The Aero 2 twin as a dm_control Physics (build with :meth:`from_mjmodel`)."""

    @classmethod
    def from_mjmodel(cls, model: mujoco.MjModel) -> "Aero2Physics":
        """A Physics over ``model`` (e.g. the ``model`` of :func:`twin.envs.core.plant_instance`)."""
        return cls.from_model(wrapper.MjModel(model))

    def set_mjmodel(self, model: mujoco.MjModel) -> None:
        """Simulate ``model`` from now on (a new parameter draw: same structure, fresh data)."""
        self._reload_from_model(wrapper.MjModel(model))

    def angles(self) -> np.ndarray:
        """True (pitch, yaw), rad."""
        q = self.named.data.qpos
        return np.array([q["pitch"][0], q["yaw"][0]])

    def rates(self) -> np.ndarray:
        """True (pitch rate, yaw rate), rad/s."""
        v = self.named.data.qvel
        return np.array([v["pitch"][0], v["yaw"][0]])

    def motor_voltages(self) -> np.ndarray:
        """The motors' lagged states (front, back), V (the filterexact actuator states)."""
        act = self.named.data.act
        return np.array([act["front_motor"], act["back_motor"]], dtype=float)
