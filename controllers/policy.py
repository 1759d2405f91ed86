"""A learned policy as a controller of the twin (``controller.type: policy``).

``policy`` names what maps an environment observation to an action:

* ``"package.module:function"``: any importable callable ``f(obs) -> action`` (obs: the
  float32 observation of :mod:`controllers.observation`, action: two numbers in [-1, 1]);
* ``"path/to/model.zip"``: a saved stable-baselines3 model (``algorithm``: PPO, SAC, TD3,
  A2C or DDPG; the ``rl`` extra), acting deterministically. A relative path is taken
  from the working directory.

:class:`PolicyController` builds, at every control tick, exactly the observation an
environment of the same control period shows (angles from the encoders, their backward
difference, the references, the previous action, the optional Luenberger estimate), calls
the policy and returns ``v_max x clip(action, -1, 1)`` volts; the runtime then adds the
disturbances and saturates as for any law. So a policy trained on ``Aero2Track-v0`` runs in
scenario and compare files beside the classical laws, with the same metrics.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from controllers.base import Reference
from controllers.linear_model import LinearModel
from controllers.observation import observation, observer_matrices, observer_step

__all__ = ["PolicyController", "load_policy", "checked_policy", "observation_size", "SB3_ALGORITHMS"]

SB3_ALGORITHMS = ("PPO", "SAC", "TD3", "A2C", "DDPG")
Policy = Callable[[np.ndarray], Sequence[float]]
_CHECKED: dict[tuple, Policy] = {}
_CHECKED_MAX = 8
"""Policies kept loaded per process at most (a sweep over many checkpoints holds only these)."""


def observation_size(observer: bool) -> int:
    """Values in a policy's observation: 10, or 14 with the Luenberger estimate."""
    return 14 if observer else 10


def probe_policy(policy: Policy, n_obs: int) -> None:
    """Call ``policy`` once on a zero observation of ``n_obs`` values: ``ValueError`` with one line
    unless it returns two actions (a policy that cannot act is a bad input, found when the
    scenario is validated)."""
    try:
        probe = np.asarray(policy(np.zeros(n_obs, dtype=np.float32)), dtype=float)
    except Exception as err:  # noqa: BLE001 - whatever the user's callable raises
        raise ValueError(f"policy: calling it on a zero observation of {n_obs} values raised "
                         f"{type(err).__name__}: {err}") from None
    if probe.shape != (2,):
        raise ValueError(f"policy: expected 2 actions (front, back) from an observation of {n_obs} "
                         f"values, got shape {probe.shape}")


def checked_policy(ref: str, *, algorithm: str = "PPO", observer: bool = False) -> Policy:
    """:func:`load_policy` then :func:`probe_policy`, once per process and policy: the scenario's
    validation and its run's build share the loaded policy, so a stateful one is called once
    (on the zero observation) before its first run in a process, not once per build. A saved
    model is known by its path, size and modification time: a file saved over is loaded anew."""
    key: tuple = (ref, algorithm, observation_size(observer))
    if ref.endswith(".zip"):
        path = Path(ref).resolve()
        stat = path.stat() if path.is_file() else None
        key = (str(path), stat and stat.st_size, stat and stat.st_mtime_ns, *key[1:])
    if key not in _CHECKED:
        policy = load_policy(ref, algorithm=algorithm)
        probe_policy(policy, key[-1])
        if len(_CHECKED) >= _CHECKED_MAX:
            _CHECKED.pop(next(iter(_CHECKED)))  # the oldest
        _CHECKED[key] = policy
    return _CHECKED[key]


def load_policy(ref: str, *, algorithm: str = "PPO") -> Policy:
    """The callable ``ref`` names (module docstring); ``ValueError`` with one line if it cannot
    be loaded."""
    if ref.endswith(".zip"):
        path = Path(ref)
        if not path.is_file():
            raise ValueError(f"policy: no saved model at {ref!r}")
        if algorithm not in SB3_ALGORITHMS:
            raise ValueError(f"algorithm: expected one of {list(SB3_ALGORITHMS)}, got {algorithm!r}")
        try:
            import stable_baselines3
        except ImportError:
            raise ValueError("policy: a .zip model needs stable-baselines3 (pip install -e '.[rl]')") from None
        try:
            model = getattr(stable_baselines3, algorithm).load(str(path), device="cpu")
        except Exception as err:  # noqa: BLE001 - any failure to read the file is a bad input
            raise ValueError(f"policy: cannot load {ref!r} as a {algorithm} model ({type(err).__name__}: {err})") \
                from None
        return lambda obs: model.predict(obs, deterministic=True)[0]
    module_name, sep, attr = ref.partition(":")
    if not sep or not module_name or not attr:
        raise ValueError(f"policy: expected 'module:function' or a path to a .zip model, got {ref!r}")
    try:
        obj = importlib.import_module(module_name)
    except ImportError as err:
        raise ValueError(f"policy: cannot import {module_name!r} ({err})") from None
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"policy: {module_name!r} has no attribute {attr!r}")
        obj = getattr(obj, part)
    if not callable(obj):
        raise ValueError(f"policy: {ref!r} is not callable")
    return obj


class PolicyController:
    """A policy as a :class:`controllers.base.Controller` (module docstring).

    Args:
        policy: ``f(obs) -> action``.
        model: the nominal linear model (for the observer).
        period: the control period, s: the period the policy was trained at.
        v_max: the amplifier limit, V (actions are volts over it).
        observer: add the Luenberger estimate to the observation.
        observer_poles: 1/s.
        checked: the policy was already probed (:func:`checked_policy`); otherwise it is here.
    """

    sliding_names: tuple[str, ...] = ()

    def __init__(self, policy: Policy, model: LinearModel, period: float, v_max: float, *,
                 observer: bool = False, observer_poles: Sequence[float] = (-20.0, -21.0, -22.0, -23.0),
                 checked: bool = False) -> None:
        self.policy, self.period, self.v_max = policy, period, v_max
        self.obs_mats = observer_matrices(model, observer_poles, period) if observer else None
        self.signal_names = ("xhat.pitch", "xhat.yaw", "xhat.pitch_rate", "xhat.yaw_rate") if observer else ()
        self.n_obs = observation_size(observer)
        if not checked:
            probe_policy(policy, self.n_obs)
        self.reset()

    def reset(self) -> None:
        self.y_prev: np.ndarray | None = None
        self.last_action = np.zeros((1, 2))
        self.xhat = np.zeros((1, 4)) if self.obs_mats is not None else None
        self._x_used = self.xhat

    def update(self, t: float, y: tuple[float, float], r: Reference) -> tuple[float, float]:
        ym = np.array([[y[0], y[1]]])
        if self.y_prev is None:  # the first tick, as an environment's reset
            self.y_prev = ym
            if self.xhat is not None:
                self.xhat = np.array([[y[0], y[1], 0.0, 0.0]])
        self._x_used = self.xhat  # the estimate this tick's observation carries
        obs = observation(ym, self.y_prev, np.array([r[:4]]), self.last_action, self.xhat, self.period)
        action = np.asarray(self.policy(obs[0].astype(np.float32)), dtype=float).reshape(2)
        a = np.clip(action, -1.0, 1.0)
        u = a * self.v_max
        if self.xhat is not None:
            self.xhat = observer_step(self.xhat, np.clip(u, -self.v_max, self.v_max)[None], ym, self.obs_mats)
        self.last_action = a[None]
        self.y_prev = ym
        return float(u[0]), float(u[1])

    def signals(self) -> tuple[float, ...]:
        return tuple(self._x_used[0].tolist()) if self.xhat is not None else ()
