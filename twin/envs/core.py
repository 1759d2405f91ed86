"""The plant side of every Aero 2 environment, for N copies at once.

One control step of environment i (period T = n_substeps x physics timestep)::

    action a in [-1, 1]^2  ->  u = v_max a  (V; v_max = 24 V)
    u_applied = clip(u + d_voltage(t_k), -v_max, v_max) -> actuator stage -> mjData.ctrl
    d_torque(t_k) -> mjData.qfrc_applied                  (both held over the step)
    n_substeps physics steps (MuJoCo's motor lag, dummy mass, plant physics)
    encoders: y = round(angle / q) q + noise,  q = 2 pi / counts; references at t_{k+1}

The command half and the measurement half are the scenario run's control tick itself
(:mod:`twin.sim.kernels.tick`'s ``end`` and ``begin``, on one userdata row per environment:
:class:`~twin.envs.tick_rows.TickRows`), so a policy in a scenario (``controller.type:
policy``) sees the plant an environment shows it, to the last bit. The same code serves a
single MjData (N = 1: the Gymnasium and dm_control environments) and the rows of a
:class:`mujoco.batch.Batch` (the vector environment); its owner steps the physics.

Observation: :mod:`controllers.observation` (what a policy in a scenario run sees too).

Action: (front, back) motor voltages over v_max, in [-1, 1] (clipped).

Reward per step, at the state reached: ``-(w_angle (c(e_pitch) + c(e_yaw)) + w_effort
(a_front^2 + a_back^2))`` with e = true angle - reference (rad), ``c(e) = 2 (1 - cos e)``
(= e^2 for small errors, at most 4: a yaw that runs away costs a bounded amount per step,
which keeps value targets finite; quadratic costs of an unbounded angle made PPO and SAC
diverge) and a the action (after clipping); default weights 1 /rad^2 and 0.01
(:class:`~twin.envs.spec.RewardWeights`).
Episodes end by truncation after ``n_steps`` = floor(duration / T) steps; none terminates.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from controllers.kernels import IO_R, IO_U, IO_Y
from controllers.luenberger import LuenbergerObserver
from controllers.observation import ESTIMATE_NAMES, OBSERVATION_NAMES, Estimates, command, observation
from twin.envs.randomization import ParameterRandomizer, from_uncertainty
from twin.envs.spec import EnvSpec
from twin.envs.tick_rows import TickRows
from twin.plant.dummy_mass import DummyMass
from twin.plant.params import PlantParams
from twin.plant.sensors import encoder_noise
from twin.sim.instance import PlantInstance
from twin.sim.kernels import layout as L

__all__ = ["PlantIO", "Episode", "plant_instance", "checked_actions"]

D2R = math.pi / 180.0
_Y, _R, _U = L.IO + IO_Y, L.IO + IO_R, L.IO + IO_U
_ANGLES = L.TICK_IO + 1  # the true pitch, yaw the tick read
_ALL = slice(None)


def plant_instance(spec: EnvSpec, params: PlantParams | None = None) -> PlantInstance:
    """The plant a scenario run of ``spec.scenario`` at the environment's control period simulates
    (:class:`twin.sim.instance.PlantInstance`, the one plant build of every backend: parameter set,
    rig physics, stiffness mode, dummy mass, physics step and integrator), simulating ``params``
    (default: the nominal set; an episode draws its own, :meth:`PlantIO.draw_episode`) instead of
    the scenario seed's ``plant.uncertainty`` draw."""
    sc = spec.scenario
    sc = sc.model_copy(update={"controller": sc.controller.model_copy(update={"rate": 1.0 / spec.period})})
    return PlantInstance.from_scenario(sc, params=params if params is not None else sc.plant.resolved_params())


@dataclass
class Episode:
    """The random draws of one episode of one environment (in the order drawn)."""

    params: PlantParams            # what the plant simulates
    qpos0: tuple[float, float]     # pitch, yaw, rad
    qvel0: tuple[float, float]     # rad/s
    dummy_seed: int | None         # seed of the dummy mass's swing azimuth
    noise: np.ndarray | None       # (n_steps + 1, 2) encoder noise, rad


class PlantIO:
    """N environments of one :class:`EnvSpec` over MuJoCo state (module docstring).

    ``plant``: the nominal plant of the spec (:func:`plant_instance`). Call :meth:`bind` with
    each environment's arrays, :meth:`start` per environment after its MuJoCo state was
    reset, then per step :meth:`apply` (before the physics) and :meth:`advance` (after it).
    """

    def __init__(self, spec: EnvSpec, n: int, plant: PlantInstance) -> None:
        sc = spec.scenario
        self.spec, self.n = spec, n
        self.nominal = plant.nominal
        self.initial = plant.initial
        self.v_max = self.nominal.v_max
        self.randomizer: ParameterRandomizer | None = spec.randomization
        if self.randomizer is None and sc.plant.uncertainty is not None:
            self.randomizer = from_uncertainty(sc.plant.uncertainty)
        self.period, self.n_steps = spec.period, spec.n_steps
        self.encoders = sc.plant.sensors.spec()
        self.ticks = TickRows(plant, n, self.n_steps + 1, noise=self.encoders.noise_std > 0)
        self.idx = plant.idx
        self.estimates = Estimates(LuenbergerObserver(self.nominal.linear_model(), spec.observer_poles, spec.period),
                                   n) if spec.observer else None
        self.dummy_cfg = sc.plant.dummy_mass
        self.dummy_adr = plant.dummy_mass.qpos_adr if plant.dummy_mass is not None else None
        w = spec.reward
        self.w_angle, self.w_effort = w.angle, w.effort
        self.y = np.zeros((n, 2))
        self.last_action = np.zeros((n, 2))
        self.obs = np.zeros((n, len(OBSERVATION_NAMES) + (4 if spec.observer else 0)))
        self._data: list = [None] * n
        self._all = np.arange(n, dtype=np.int64)

    @property
    def observation_names(self) -> tuple[str, ...]:
        return OBSERVATION_NAMES + (ESTIMATE_NAMES if self.spec.observer else ())

    @property
    def k(self) -> np.ndarray:
        """(N,) the tick each environment is at (steps done in its episode)."""
        return self.ticks.ud[:, L.TICK].astype(np.int64)

    def applied(self, i: int) -> np.ndarray:
        """Environment i's motor voltages of its last step after the disturbance and the limit
        (``u_applied`` of a run's recording), V; zeros before its first step."""
        k = int(self.ticks.ud[i, L.TICK])
        return self.ticks.recording[i, k - 1, L.R_U_APPLIED:L.R_U_APPLIED + 2].copy() if k else np.zeros(2)

    def bind(self, data: Sequence) -> None:
        """Each environment's MuJoCo arrays: an MjData, or an object with the same array attributes
        (:class:`twin.envs.tick_rows.TickRows.bind`), one per environment."""
        for i, d in enumerate(data):
            self._data[i] = d
            self.ticks.bind(i, d)

    # -- episodes -------------------------------------------------------------------

    def draw_episode(self, rng: np.random.Generator) -> Episode:
        """Draw one episode: plant parameters, initial attitude, dummy mass azimuth, noise."""
        params = self.randomizer.draw(rng, self.nominal) if self.randomizer is not None else self.nominal
        ini, rng_ini = self.initial, self.spec.initial
        qpos0 = [ini.pitch, ini.yaw]
        qvel0 = [ini.pitch_rate, ini.yaw_rate]
        if rng_ini.active:
            half = np.array([rng_ini.pitch_deg, rng_ini.yaw_deg, rng_ini.pitch_rate_deg_s, rng_ini.yaw_rate_deg_s])
            dx = rng.uniform(-1.0, 1.0, size=4) * half * D2R
            qpos0 = [qpos0[0] + dx[0], qpos0[1] + dx[1]]
            qvel0 = [qvel0[0] + dx[2], qvel0[1] + dx[3]]
        dummy_seed = int(rng.integers(2**63)) if self.dummy_cfg is not None else None
        noise = encoder_noise(self.encoders, self.n_steps + 1, rng)
        return Episode(params, (float(qpos0[0]), float(qpos0[1])), (float(qvel0[0]), float(qvel0[1])),
                       dummy_seed, noise)

    def start(self, i: int, episode: Episode, model: mujoco.MjModel) -> None:
        """Write environment i's initial state (its MuJoCo state just reset) and first measurement."""
        idx, d = self.idx, self._data[i]
        d.qpos[idx.pitch_qpos], d.qpos[idx.yaw_qpos] = episode.qpos0
        d.qvel[idx.pitch_dof], d.qvel[idx.yaw_dof] = episode.qvel0
        if self.dummy_cfg is not None:
            a = self.dummy_adr
            d.qpos[a:a + 4] = DummyMass(self.dummy_cfg, model, episode.dummy_seed).quat0
        ticks = self.ticks
        if ticks.noise is not None:
            ticks.noise[i] = episode.noise
        ticks.restart(i)
        ticks.begin(self._all[i:i + 1])
        self.last_action[i] = 0.0
        self.y[i] = ticks.ud[i, _Y:_Y + 2]
        if self.estimates is not None:
            self.estimates.start(i, self.y[i, 0], self.y[i, 1])
        rows = slice(i, i + 1)
        self.obs[i] = observation(self.y[rows], self.y[rows], ticks.ud[rows, _R:_R + 4], self.last_action[rows],
                                  None if self.estimates is None else self.estimates.xhat[rows], self.period)[0]

    # -- steps ----------------------------------------------------------------------

    def apply(self, action: np.ndarray, rows=_ALL) -> None:
        """Tick k's commands from (n, 2) actions of the environments ``rows`` (a slice or indices;
        the tick's ``end``)."""
        ids = self._all[rows]
        ticks = self.ticks
        k = ticks.ud[rows, L.TICK]
        if k.size and k.max() >= self.n_steps:
            raise RuntimeError(f"a step after the episode's last ({self.n_steps}): start a new episode first")
        a, u = command(action, self.v_max)
        ticks.ud[rows, _U:_U + 2] = u
        ticks.end(None if rows is _ALL else ids)
        est = self.estimates
        if est is not None:  # the estimate of tick k + 1, from the command and angles of tick k
            est.step_rows(rows, u, self.y[rows])
        self.last_action[rows] = a

    def advance(self, rows=_ALL) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """After the physics step of ``rows``: (observations, rewards, truncated) at tick k + 1
        (the tick's ``begin``)."""
        ticks = self.ticks
        ticks.begin(None if rows is _ALL else self._all[rows])
        ud = ticks.ud
        y, ref = ud[rows, _Y:_Y + 2], ud[rows, _R:_R + 4]
        y_prev = self.y[rows].copy()
        self.y[rows] = y
        a = self.last_action[rows]
        obs = observation(y, y_prev, ref, a, None if self.estimates is None else self.estimates.xhat[rows],
                          self.period)
        self.obs[rows] = obs
        e = ud[rows, _ANGLES:_ANGLES + 2] - ref[:, :2]
        reward = -(self.w_angle * (2.0 * (1.0 - np.cos(e))).sum(axis=1) + self.w_effort * (a * a).sum(axis=1))
        return obs, reward, ud[rows, L.TICK] >= self.n_steps


def checked_actions(action, n: int) -> np.ndarray:
    """``action`` as an (n, 2) float array, refused (``ValueError``, one line) before it
    touches any state when it is not real numbers of that shape or holds NaN or infinity
    (the Gymnasium contract: an action outside the space is the caller's error)."""
    try:
        arr = np.asarray(action)
    except (TypeError, ValueError) as err:
        raise ValueError(f"action: expected {n} x 2 numbers in [-1, 1], got {type(action).__name__} ({err})") from None
    if arr.dtype.kind not in "biuf":
        what = "complex numbers" if arr.dtype.kind == "c" else f"dtype {arr.dtype}"
        raise ValueError(f"action: expected real numbers in [-1, 1], got {what}")
    if arr.size != 2 * n:
        raise ValueError(f"action: expected {n} x 2 numbers, got shape {arr.shape}")
    arr = arr.astype(float).reshape(n, 2)
    if not np.isfinite(arr).all():
        raise ValueError(f"action: expected finite numbers in [-1, 1], got {arr.tolist() if n == 1 else 'NaN or inf'}")
    return arr
