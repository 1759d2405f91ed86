"""One run's plant, built once from a Scenario and used by every backend (Python, compiled, Batch).

A :class:`PlantInstance` holds the nominal parameters (what the controller knows), the
simulated ones (perturbed by ``plant.uncertainty``: :func:`twin.plant.uncertainty.perturbed_params`,
the one draw of every backend), the compiled MjModel (with the dummy mass and the
``nuserdata`` the kernel needs), the seeded random streams (encoder noise from the
scenario seed, rate noise and the dummy mass's azimuth from their own streams of
:func:`twin.plant.uncertainty.stream`), the references, the disturbances and the
initial state in SI units.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np

from controllers.linear_model import LinearModel
from twin.config.scenario import Scenario
from twin.plant.actuator import actuator_params
from twin.plant.disturbances import DisturbanceSet
from twin.plant.dummy_mass import DummyMass, dummy_mass_modifier
from twin.plant.model import SpecModifier, build_model
from twin.plant.naming import JointIndices, joint_indices
from twin.plant.params import PlantParams
from twin.plant.references import Profile
from twin.plant.uncertainty import perturbed_params
from twin.sim.kernels.layout import TAIL
from twin.sim.kernels.pack import law_tail_size, tail_size
from twin.sim.noise_blocks import NoiseBlocks

__all__ = ["PlantInstance", "InitialState"]

D2R = math.pi / 180.0


@dataclass(frozen=True)
class InitialState:
    """pitch, yaw (rad) and their rates (rad/s) at t = 0."""

    pitch: float
    yaw: float
    pitch_rate: float
    yaw_rate: float


@dataclass
class PlantInstance:
    """See the module docstring; build with :meth:`from_scenario`."""

    scenario: Scenario
    nominal: PlantParams
    params: PlantParams
    uncertainty_factors: dict[str, float]
    model: mujoco.MjModel = field(repr=False)
    idx: JointIndices
    nuserdata: int
    encoder_noise: np.ndarray | None = field(repr=False)
    rate_noise: np.ndarray | None = field(repr=False)
    dummy_mass: DummyMass | None
    reference_pitch: Profile
    reference_yaw: Profile
    disturbances: DisturbanceSet
    initial: InitialState
    noise: NoiseBlocks | None = field(repr=False, default=None)
    """The noise streams; ``encoder_noise`` and ``rate_noise`` are its buffers."""

    @classmethod
    def from_scenario(cls, scenario: Scenario, *, modifiers: Sequence[SpecModifier] = (),
                      model_cache: dict | None = None, params: PlantParams | None = None,
                      noise_rows: int | None = None) -> "PlantInstance":
        """Build the plant of ``scenario``; ``model_cache`` shares one MjModel between runs
        whose plants are equal (no extra ``modifiers``); ``params``: simulate these instead of
        the ``plant.uncertainty`` draw (an environment's per-episode draw, twin/envs);
        ``noise_rows``: ticks of noise drawn at a time (default: the whole run at once)."""
        plant = scenario.plant
        nominal = plant.resolved_params()
        params, factors = (params, {}) if params is not None else perturbed_params(nominal, plant.uncertainty,
                                                                                   scenario.seed)
        ref_p, ref_y = scenario.reference.pitch.profile(), scenario.reference.yaw.profile()
        n_delay = int(actuator_params(plant.actuator, scenario.control_period)[0]) if plant.actuator.active else 0
        disturbances = DisturbanceSet([d.build() for d in scenario.disturbances])
        nuserdata = TAIL + tail_size(ref_p, ref_y, disturbances, n_delay) + law_tail_size(scenario.controller)
        if plant.dummy_mass is not None:
            modifiers = (*modifiers, dummy_mass_modifier(plant.dummy_mass))
        rotor = plant.resolved_rotor()
        key = (params, plant.stiffness, rotor, scenario.physics.timestep, scenario.physics.integrator, nuserdata,
               plant.dummy_mass.model_dump_json() if plant.dummy_mass is not None else None)
        cacheable = model_cache is not None and len(modifiers) == (plant.dummy_mass is not None)
        if cacheable and key in model_cache:
            model = model_cache[key]
        else:
            model = build_model(params, stiffness_mode=plant.stiffness, rotor=rotor, timestep=scenario.physics.timestep,
                                integrator=scenario.physics.integrator, nuserdata=nuserdata, modifiers=modifiers)
            if cacheable:
                model_cache[key] = model
        noise = NoiseBlocks(scenario, scenario.n_ticks if noise_rows is None else noise_rows)
        dummy = DummyMass(plant.dummy_mass, model, scenario.seed) if plant.dummy_mass is not None else None
        ini = plant.initial
        initial = InitialState(ini.pitch_deg * D2R, ini.yaw_deg * D2R, ini.pitch_rate_deg_s * D2R,
                               ini.yaw_rate_deg_s * D2R)
        return cls(scenario, nominal, params, factors, model, joint_indices(model), nuserdata, noise.encoder,
                   noise.rate, dummy, ref_p, ref_y, disturbances, initial, noise)

    @property
    def linear_model(self) -> LinearModel:
        """The nominal linear model (eq. 4): what the controller knows."""
        return self.nominal.linear_model()

    def set_initial(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Write the initial state into (reset) qpos and qvel arrays (an MjData's or a Batch row)."""
        idx, ini = self.idx, self.initial
        qpos[idx.pitch_qpos] = ini.pitch
        qpos[idx.yaw_qpos] = ini.yaw
        qvel[idx.pitch_dof] = ini.pitch_rate
        qvel[idx.yaw_dof] = ini.yaw_rate
        if self.dummy_mass is not None:
            a = self.dummy_mass.qpos_adr
            qpos[a:a + 4] = self.dummy_mass.quat0
