"""A learned policy as a controller of the twin (``controller.type: policy``).

``policy`` names what maps an environment observation to an action:

* ``"package.module:function"``: any importable callable ``f(obs) -> action`` (obs: the
  float32 observation of :mod:`controllers.observation`, action: two numbers in [-1, 1]);
* ``"path/to/model.zip"``: a saved stable-baselines3 model (``algorithm``: PPO, SAC, TD3,
  A2C or DDPG; the ``rl`` extra), acting deterministically. A relative path is taken
  from the working directory.

Both are code: importing a module runs it, and an SB3 zip holds pickled objects that
unpickling runs. So a policy is loaded only when the user trusts the files that name it:
``--allow-code`` on the command line or ``AERO2_TRUST_POLICIES=1`` in the environment
(:func:`code_trusted`); otherwise :func:`load_policy` raises :class:`UntrustedCode`
before it imports or opens anything. :func:`reference_problem` checks a reference's
form without loading it (what ``validate`` and reading a log do).

:class:`PolicyController` builds, at every control tick, exactly the observation an
environment of the same control period shows (angles from the encoders, their backward
difference, the references, the previous action, the optional Luenberger estimate), calls
the policy and returns ``v_max x clip(action, -1, 1)`` volts; the runtime then adds the
disturbances and saturates as for any law. So a policy trained on ``Aero2Track-v0`` runs in
scenario and compare files beside the classical laws, with the same metrics.
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from controllers.base import Reference
from controllers.linear_model import LinearModel
from controllers.luenberger import LuenbergerObserver
from controllers.observation import Estimates, command, observation

__all__ = ["PolicyController", "load_policy", "checked_policy", "observation_size", "SB3_ALGORITHMS",
           "TRUST_ENV", "code_trusted", "allow_code", "UntrustedCode", "reference_problem", "untrusted_message"]

TRUST_ENV = "AERO2_TRUST_POLICIES"
"""The environment variable that trusts policies (``1``); ``--allow-code`` sets it, so that
the worker processes of compare and sweep inherit it."""


class UntrustedCode(PermissionError):
    """A policy was to be loaded without the user's trust (``str(err)``: one line)."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message

    def __str__(self) -> str:
        return self.message


def code_trusted() -> bool:
    """The user trusts policies: ``AERO2_TRUST_POLICIES=1`` (set by ``--allow-code``)."""
    return os.environ.get(TRUST_ENV, "").strip() == "1"


def allow_code() -> None:
    """Trust policies in this process and its children (``--allow-code``)."""
    os.environ[TRUST_ENV] = "1"


def untrusted_message(ref: str) -> str:
    """Why the policy ``ref`` is not loaded: one line with the way to allow it."""
    what = "an SB3 zip, whose pickled objects run when loaded" if ref.endswith(".zip") else \
        "a Python module, which runs when imported"
    return (f"policy {ref!r} is code ({what}); it is loaded only with --allow-code or {TRUST_ENV}=1, "
            "for files you trust")


def reference_problem(ref: str) -> str | None:
    """Why ``ref`` is no policy reference (None: it has the form of one), without importing
    or opening anything: ``package.module:function`` of Python identifiers, or a path ending
    in ``.zip`` that names a regular file."""
    if ref.endswith(".zip"):
        return None if Path(ref).is_file() else f"no saved model at {ref!r}"
    module_name, sep, attr = ref.partition(":")
    parts = module_name.split(".") + attr.split(".")
    if not sep or not all(p.isidentifier() for p in parts):
        return f"expected 'module:function' (Python names separated by dots) or a path to a .zip model, got {ref!r}"
    return None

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
    except (Exception, SystemExit, GeneratorExit) as err:  # noqa: BLE001 - whatever the user's callable raises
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
    be loaded, :class:`UntrustedCode` (before anything is imported or opened) unless
    :func:`code_trusted`."""
    if (problem := reference_problem(ref)) is not None:
        raise ValueError(f"policy: {problem}")
    if not code_trusted():
        raise UntrustedCode(untrusted_message(ref))
    if ref.endswith(".zip"):
        path = Path(ref)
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
    module_name, _, attr = ref.partition(":")
    try:
        obj = importlib.import_module(module_name)
    except ImportError as err:
        raise ValueError(f"policy: cannot import {module_name!r} ({err})") from None
    except (Exception, SystemExit, GeneratorExit) as err:  # noqa: BLE001 - the module's own code failed
        raise ValueError(f"policy: importing {module_name!r} raised {type(err).__name__}: {err}") from None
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
        self.observer = LuenbergerObserver(model, observer_poles, period) if observer else None
        self.signal_names = ("xhat.pitch", "xhat.yaw", "xhat.pitch_rate", "xhat.yaw_rate") if observer else ()
        self.n_obs = observation_size(observer)
        if not checked:
            probe_policy(policy, self.n_obs)
        self.reset()

    def reset(self) -> None:
        self.y_prev: np.ndarray | None = None
        self.last_action = np.zeros((1, 2))
        self.estimates = Estimates(self.observer, 1) if self.observer is not None else None
        self._x_used: tuple[float, ...] = (0.0,) * 4 if self.observer is not None else ()

    def update(self, t: float, y: tuple[float, float], r: Reference) -> tuple[float, float]:
        ym = np.array([[y[0], y[1]]])
        est = self.estimates
        if self.y_prev is None:  # the first tick, as an environment's reset
            self.y_prev = ym
            if est is not None:
                est.start(0, y[0], y[1])
        xhat = est.xhat.copy() if est is not None else None  # the estimate this tick's observation carries
        self._x_used = tuple(xhat[0].tolist()) if xhat is not None else ()
        obs = observation(ym, self.y_prev, np.array([r[:4]]), self.last_action, xhat, self.period)
        a, u = command(np.asarray(self.policy(obs[0].astype(np.float32)), dtype=float).reshape(2), self.v_max)
        if est is not None:
            est.step(0, float(u[0]), float(u[1]), y[0], y[1])
        self.last_action = a[None]
        self.y_prev = ym
        return float(u[0]), float(u[1])

    def signals(self) -> tuple[float, ...]:
        return self._x_used
