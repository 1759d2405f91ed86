"""The plant side of every Aero 2 environment, for N copies at once over (N, ...) MuJoCo arrays.

One control step of environment i (period T = n_substeps x physics timestep)::

    action a in [-1, 1]^2  ->  u = v_max a  (V; v_max = 24 V)
    u_applied = clip(u + d_voltage(t_k), -v_max, v_max) -> actuator stage -> mjData.ctrl
    d_torque(t_k) -> mjData.qfrc_applied                  (both held over the step)
    n_substeps physics steps (MuJoCo's motor lag, dummy mass, plant physics)
    encoders: y = round(angle / q) q + noise,  q = 2 pi / counts (twin/plant/sensors.py)

exactly what a scenario run does at a control tick (twin/sim/runtime.py), so a policy in a
scenario (``controller.type: policy``) sees the plant an environment shows it. The same
code serves a single MjData (N = 1: the Gymnasium and dm_control environments) and a
:class:`mujoco.batch.Batch` (the vector environment): :class:`PlantIO` only reads and
writes the bound ``qpos``, ``qvel``, ``ctrl``, ``qfrc_applied`` rows; its owner steps the
physics. References and disturbances are tabulated once on the tick grid.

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
from dataclasses import dataclass

import mujoco
import numpy as np

from twin.core.errors import NonFiniteStateError
from controllers.observation import ESTIMATE_NAMES, OBSERVATION_NAMES, observation, observer_matrices, observer_step
from twin.envs.randomization import ParameterRandomizer, from_uncertainty
from twin.envs.spec import EnvSpec
from twin.plant.actuator import ActuatorStage
from twin.plant.dummy_mass import DummyMass
from twin.plant.params import PlantParams
from twin.sim.instance import PlantInstance

__all__ = ["PlantIO", "Episode", "plant_instance", "checked_actions"]

D2R = math.pi / 180.0


def plant_instance(spec: EnvSpec, params: PlantParams | None = None) -> PlantInstance:
    """The plant a scenario run of ``spec.scenario`` simulates (:class:`twin.sim.instance.PlantInstance`,
    the one plant build of every backend: parameter set, rig physics, stiffness mode, dummy
    mass, physics step and integrator), simulating ``params`` (default: the nominal set; an
    episode draws its own, :meth:`PlantIO.draw_episode`) instead of the scenario seed's
    ``plant.uncertainty`` draw."""
    return PlantInstance.from_scenario(spec.scenario, params=params if params is not None
                                       else spec.scenario.plant.resolved_params())


@dataclass
class Episode:
    """The random draws of one episode of one environment (in the order drawn)."""

    params: PlantParams            # what the plant simulates
    qpos0: tuple[float, float]     # pitch, yaw, rad
    qvel0: tuple[float, float]     # rad/s
    dummy_seed: int | None         # seed of the dummy mass's swing azimuth
    noise: np.ndarray | None       # (n_steps + 1, 2) encoder noise, rad


class PlantIO:
    """N environments of one :class:`EnvSpec` over bound MuJoCo arrays (module docstring).

    ``plant``: the nominal plant of the spec (:func:`plant_instance`). Call :meth:`bind` with
    the (N, ...) state arrays, :meth:`start` per environment after its
    MuJoCo state was reset, then per step :meth:`apply` (before the physics) and
    :meth:`advance` (after it).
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
        T, K = spec.period, spec.n_steps
        self.period, self.n_steps = T, K
        t = np.arange(K + 1) * T
        rp, ry = plant.reference_pitch, plant.reference_yaw
        self.ref = np.array([(a[0], b[0], a[1], b[1], a[2], b[2]) for a, b in ((rp(x), ry(x)) for x in t)])
        """(n_steps + 1, 6): pitch, yaw, their rates and accelerations at tick k (rad...)."""
        dist = plant.disturbances
        table = np.array([dist.sample(x) for x in t[:K]]) if dist.items else None
        self.dist_volts = table[:, :2].copy() if table is not None else None
        """(n_steps, 2): voltage disturbance pitch/yaw (V) held over step k; None without."""
        self.dist_torque = table[:, 2:].copy() if table is not None else None
        """(n_steps, 2): torque disturbance pitch/yaw (N m) held over step k."""
        self.has_torque = dist.has_torque
        enc = sc.plant.sensors.spec()
        self.q = np.array([2 * math.pi / c if c else 0.0 for c in (enc.pitch_counts_per_rev, enc.yaw_counts_per_rev)])
        self.noise_std = enc.noise_std
        self._quantized = bool((self.q > 0).all())
        self.idx = idx = plant.idx
        self._angles = _columns(idx.pitch_qpos, idx.yaw_qpos)
        self._ctrls = _columns(idx.front_ctrl, idx.back_ctrl)
        self._dofs = _columns(idx.pitch_dof, idx.yaw_dof)
        self.obs_mats = observer_matrices(self.nominal.linear_model(), spec.observer_poles, T) if spec.observer else None
        act = sc.plant.actuator
        self.stages = [ActuatorStage(act, T, self.v_max) for _ in range(n)] if act.active else None
        self.dummy_cfg = sc.plant.dummy_mass
        self.dummy_adr = plant.dummy_mass.qpos_adr if plant.dummy_mass is not None else None
        w = spec.reward
        self.w_angle, self.w_effort = w.angle, w.effort
        self.k = np.zeros(n, dtype=np.int64)
        self.y = np.zeros((n, 2))
        self.y_prev = np.zeros((n, 2))
        self.last_action = np.zeros((n, 2))
        self.applied = np.zeros((n, 2))
        self.xhat = np.zeros((n, 4)) if spec.observer else None
        self.noise = np.zeros((n, K + 1, 2)) if self.noise_std > 0 else None
        self.obs = np.zeros((n, len(OBSERVATION_NAMES) + (4 if spec.observer else 0)))

    @property
    def observation_names(self) -> tuple[str, ...]:
        return OBSERVATION_NAMES + (ESTIMATE_NAMES if self.spec.observer else ())

    def bind(self, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray, qfrc: np.ndarray) -> None:
        """The live (N, nq), (N, nv), (N, nu), (N, nv) arrays of the N simulations."""
        self.qpos, self.qvel, self.ctrl, self.qfrc = qpos, qvel, ctrl, qfrc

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
        noise = rng.standard_normal((self.n_steps + 1, 2)) * self.noise_std if self.noise_std > 0 else None
        return Episode(params, (float(qpos0[0]), float(qpos0[1])), (float(qvel0[0]), float(qvel0[1])),
                       dummy_seed, noise)

    def start(self, i: int, episode: Episode, model: mujoco.MjModel) -> None:
        """Write environment i's initial state (its MuJoCo state just reset) and first measurement."""
        idx = self.idx
        self.qpos[i, idx.pitch_qpos], self.qpos[i, idx.yaw_qpos] = episode.qpos0
        self.qvel[i, idx.pitch_dof], self.qvel[i, idx.yaw_dof] = episode.qvel0
        if self.dummy_cfg is not None:
            a = self.dummy_adr
            self.qpos[i, a:a + 4] = DummyMass(self.dummy_cfg, model, episode.dummy_seed).quat0
        if self.noise is not None:
            self.noise[i] = episode.noise
        if self.stages is not None:
            self.stages[i].reset()
        self.k[i] = 0
        self.last_action[i] = 0.0
        self.y[i] = self._measure(np.array([episode.qpos0]), np.array([0]), np.array([i]))[0]
        self.y_prev[i] = self.y[i]
        if self.xhat is not None:
            self.xhat[i] = (self.y[i, 0], self.y[i, 1], 0.0, 0.0)
        self.obs[i] = observation(self.y[i:i + 1], self.y_prev[i:i + 1], self.ref[self.k[i:i + 1]],
                                  self.last_action[i:i + 1], None if self.xhat is None else self.xhat[i:i + 1],
                                  self.period)[0]

    def _measure(self, angles: np.ndarray, k: np.ndarray, rows) -> np.ndarray:
        q = self.q
        if self._quantized:  # round(angle / q) q, as twin/plant/sensors.py (round half to even both)
            y = np.round(angles / q) * q
        else:
            y = np.where(q > 0, np.round(angles / np.where(q > 0, q, 1.0)) * q, angles)
        if self.noise is not None:
            y += self.noise[np.arange(self.n)[rows] if isinstance(rows, slice) else rows, k]
        return y

    # -- steps ----------------------------------------------------------------------

    def apply(self, action: np.ndarray, rows=slice(None)) -> None:
        """Write the controls of step k from (n, 2) actions of the environments ``rows``."""
        a = np.minimum(np.maximum(np.asarray(action, dtype=float), -1.0), 1.0)
        vm = self.v_max
        u = a * vm
        k = self.k[rows]
        wanted = u + self.dist_volts[k] if self.dist_volts is not None else u
        applied = np.minimum(np.maximum(wanted, -vm), vm)
        if self.stages is not None:
            ids = np.arange(self.n)[rows]
            out = np.array([self.stages[i].step(v[0], v[1]) for i, v in zip(ids, applied)])
        else:
            out = applied
        _assign(self.ctrl, rows, self._ctrls, out)
        if self.has_torque:
            _assign(self.qfrc, rows, self._dofs, self.dist_torque[k])
        if self.xhat is not None:  # the estimate of tick k + 1, from the command and angles of tick k
            self.xhat[rows] = observer_step(self.xhat[rows], np.minimum(np.maximum(u, -vm), vm), self.y[rows],
                                            self.obs_mats)
        self.applied[rows] = applied
        self.last_action[rows] = a

    def advance(self, rows=slice(None)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """After the physics step of ``rows``: (observations, rewards, truncated) at tick k + 1."""
        k = self.k[rows] + 1
        self.k[rows] = k
        angles = _take(self.qpos, rows, self._angles)
        ref = self.ref[k]
        y = self._measure(angles, k, rows)
        self.y_prev[rows] = self.y[rows]
        y_prev = self.y_prev[rows]
        self.y[rows] = y
        a = self.last_action[rows]
        obs = observation(y, y_prev, ref, a, None if self.xhat is None else self.xhat[rows], self.period)
        if not math.isfinite(obs.sum() + angles.sum()):  # the clip bounds an infinite angle
            raise NonFiniteStateError(f"non-finite state at step {int(k.max())}")
        self.obs[rows] = obs
        e = angles - ref[:, :2]
        reward = -(self.w_angle * (2.0 * (1.0 - np.cos(e))).sum(axis=1) + self.w_effort * (a * a).sum(axis=1))
        return obs, reward, k >= self.n_steps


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


def _columns(i: int, j: int):
    """Columns (i, j) as a slice when adjacent (a view, no copy), else a list."""
    return slice(i, i + 2) if j == i + 1 else [i, j]


def _take(arr: np.ndarray, rows, cols) -> np.ndarray:
    if isinstance(rows, slice) or isinstance(cols, slice):
        return arr[rows, cols]
    return arr[np.ix_(rows, cols)]


def _assign(arr: np.ndarray, rows, cols, values: np.ndarray) -> None:
    if isinstance(rows, slice) or isinstance(cols, slice):
        arr[rows, cols] = values
    else:
        arr[np.ix_(rows, cols)] = values
