"""Learning on the twin: dm_control and Gymnasium environments of the Aero 2 .

* :func:`load` (``track``, ``hold``, ``recover``): a dm_control ``control.Environment`` on
  :class:`Aero2Physics` (:mod:`twin.envs.tasks`);
* Gymnasium ids ``Aero2Track-v0``, ``Aero2Hold-v0``, ``Aero2Recover-v0``, ``Aero2Scenario-v0``
  (registered on import, :mod:`twin.envs.registration`), single (:class:`Aero2Env`) and
  vectorized on ``mujoco.batch`` (:class:`Aero2VectorEnv`, ``gym.make_vec``);
* domain randomization from identified intervals or ``plant.uncertainty``
  (:mod:`twin.envs.randomization`);
* :func:`evaluate_policy`: any policy through a scenario run, with the twin's metrics
  (:mod:`twin.envs.evaluate`).

The plant interface is documented in :mod:`controllers.observation` (the observation) and
:mod:`twin.envs.core` (action, reward, episode).
"""

from twin.envs.core import PlantIO
from controllers.observation import OBSERVATION_NAMES
from twin.envs.gym_env import Aero2Env
from twin.envs.physics import Aero2Physics
from twin.envs.randomization import ParameterRandomizer, from_identified, from_uncertainty
from twin.envs.registration import ENV_IDS, register_envs
from twin.envs.spec import TASKS, EnvSpec, scenario_spec, task_spec
from twin.envs.tasks import Aero2Task, environment, load
from twin.envs.vector import Aero2VectorEnv

__all__ = ["load", "environment", "Aero2Task", "Aero2Physics", "Aero2Env", "Aero2VectorEnv", "EnvSpec",
           "task_spec", "scenario_spec", "TASKS", "ParameterRandomizer", "from_identified", "from_uncertainty",
           "register_envs", "ENV_IDS", "PlantIO", "OBSERVATION_NAMES"]

register_envs()
