"""The sweep file: its format, validation and loading (``aero2-twin sweep FILE``).

Sweep file (YAML; unknown keys are errors)::

    name: sweep_sta3_robustness
    base: sta3_tracking.yaml        # a scenario file, relative to this file (or `scenario: {...}`)
    set: {duration: 30.0}           # optional overrides of the base, key.path: value
    grid:                           # every combination, in file order (last axis fastest)
      controller.pitch.k1,controller.yaw.k1: [0.25, 0.5, 1.0]   # one axis, several keys
      plant.motor_lag: [0.10, 0.155, 0.20]
    random:                         # optional draws per run, reproducible from `seed`
      seed: 7
      axes:
        plant.overrides.Dp: {uniform: [0.0018, 0.0022]}
        plant.overrides.Jp: {normal: [0.0232, 0.0010]}     # mean, standard deviation
    trials: 2                       # runs per grid point; trial t uses scenario seed + t

A base scenario with ``plant.vehicle: fwmav`` is the four-wing MAV's
(:mod:`twin.config.fwmav_scenario`; its runs fly through :mod:`twin.pipeline.fwmav_sweep`).
Key paths are those of ``aero2-twin run --set`` (list items by index:
``disturbances.0.amplitude``). :func:`load_sweep` validates the file, then expands it into
its run list (:mod:`twin.config.sweep_runs`), validating every run's scenario: a key path
the scenario does not know, or a value written in the file (``grid``, ``set``) that it
refuses, is a one-line :class:`~twin.core.errors.ScenarioError` naming the sweep file and
the axis before anything runs; a random draw out of range fails only its own run (unless
every draw does).
"""

from __future__ import annotations

import copy
import math
from pathlib import Path
from typing import Annotated, Any, Literal, Union

import numpy as np
from pydantic import Discriminator, Field, Tag, model_validator

from twin.core.errors import KeyedError, ScenarioError
from twin.config.fwmav_scenario import is_fwmav, parse_fwmav_scenario
from twin.config.scenario import load_yaml, validated
from twin.core.strict import NameField, StrictModel
from twin.config.sweep_runs import SweepRun, assign, axis_paths, expand_runs
from twin.core.yaml_load import load_mapping

__all__ = ["SweepSpec", "load_sweep", "ControllerBackend", "MAX_RUNS"]

ControllerBackend = Literal["python", "compiled"]
MAX_RUNS = 10_000  # runs of one sweep file


class _Uniform(StrictModel):
    uniform: list[float] = Field(min_length=2, max_length=2)

    @model_validator(mode="after")
    def _ordered(self) -> "_Uniform":
        if self.uniform[1] < self.uniform[0]:
            raise KeyedError("uniform", f"expected [low, high] with low <= high, got {self.uniform}")
        return self

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.uniform(*self.uniform))


class _Normal(StrictModel):
    normal: list[float] = Field(min_length=2, max_length=2)  # mean, standard deviation

    @model_validator(mode="after")
    def _std(self) -> "_Normal":
        if self.normal[1] < 0:
            raise KeyedError("normal", f"expected [mean, std] with std >= 0, got {self.normal}")
        return self

    def draw(self, rng: np.random.Generator) -> float:
        return float(rng.normal(*self.normal))


def _distribution(value: Any) -> str | None:
    for name in ("uniform", "normal"):
        if isinstance(value, dict) and name in value or isinstance(value, (_Uniform, _Normal)) \
                and hasattr(value, name):
            return f"_{name}"  # a tag that is no key of the file: dropped from error key paths
    return None


_Distribution = Annotated[
    Union[Annotated[_Uniform, Tag("_uniform")], Annotated[_Normal, Tag("_normal")]],
    Discriminator(_distribution, custom_error_type="distribution",
                  custom_error_message="expected {uniform: [low, high]} or {normal: [mean, std]}"),
]


class _Random(StrictModel):
    seed: int = Field(default=0, ge=0)
    axes: dict[str, _Distribution] = Field(default_factory=dict)


class SweepSpec(StrictModel):
    """A validated sweep file (see the module docstring)."""

    name: NameField
    description: str = ""
    base: str | None = None
    scenario: dict[str, Any] | None = None
    set: dict[str, Any] = Field(default_factory=dict)
    grid: dict[str, list[Any]] = Field(default_factory=dict)
    random: _Random | None = None
    trials: int = Field(default=1, ge=1)


_RUN_KEYS = {"seed": "each run's seed is the base seed + its trial (set the base's seed, or the sweep's trials)",
             "name": "each run's name is the sweep's name + its index",
             "trials": "each run flies one trial (the sweep file's own trials: repeats the runs)"}
"""Scenario keys that the run expansion sets itself: no axis may set them."""


def _check_axes(axes: list[str], source: str) -> None:
    """Refuse (one line naming the axis) an empty key path, a key the run expansion sets
    itself (:data:`_RUN_KEYS`), and a key path that two axes set (the same path, or one
    below the other: the later one would overwrite the earlier one's values)."""
    seen: dict[str, str] = {}
    for axis in axes:
        for path in axis_paths(axis):
            if not path or any(not part for part in path.split(".")):
                raise ScenarioError(source, axis, "expected key paths joined by commas (a.b,c.d), got an empty one")
            top = path.split(".")[0]
            if top in _RUN_KEYS:
                raise ScenarioError(source, axis, f"the sweep sets {top} itself: {_RUN_KEYS[top]}; "
                                                  "expected another key")
            for other, where in seen.items():
                if path == other or path.startswith(other + ".") or other.startswith(path + "."):
                    also = "" if path == other else f" (through {other})"
                    raise ScenarioError(source, axis, f"{path} is set by {where} too{also}; expected each key "
                                                      "in one axis only")
            seen[path] = axis


def load_sweep(path: str | Path, *, backend: ControllerBackend | None = None
               ) -> tuple[SweepSpec, list[SweepRun]]:
    """Validate a sweep file and expand it into its deterministic run list.

    ``backend`` (``--backend``) sets ``controller.backend`` of every run, as a ``set``
    entry written first would (a law without a compiled form is then a one-line error).
    """
    path = Path(path)
    source = str(path)
    raw = load_mapping(path, "sweep")
    spec = validated(SweepSpec, raw, source)
    if (spec.base is None) == (spec.scenario is None):
        raise ScenarioError(source, "base", "expected exactly one of base (a scenario file) or scenario (inline)")
    if spec.base is not None:
        base_source, base_prefix = str(path.parent / spec.base), ""
        base = load_yaml(path.parent / spec.base)
        if not isinstance(base, dict):
            raise ScenarioError(base_source, "", "expected a scenario mapping")
        if not is_fwmav(base) and any(k in base for k in ("grid", "random", "base", "scenario", "controllers")):
            raise ScenarioError(source, "base", f"{spec.base} is a sweep or compare file; expected a scenario file")
    else:
        base_source, base_prefix = source, "scenario."
        base = copy.deepcopy(spec.scenario)
    sets = dict(spec.set)
    if backend is not None:
        base = assign(base, "controller.backend", backend, "--backend")
        sets.pop("controller.backend", None)  # the command line wins over the file
    for key, value in sets.items():
        base = assign(base, key, value, source)
    for key, values in spec.grid.items():
        if not values:
            raise ScenarioError(source, f"grid.{key}", "expected a non-empty list of values")
    random_axes = dict(spec.random.axes) if spec.random else {}
    _check_axes([f"grid.{k}" for k in spec.grid] + [f"random.axes.{k}" for k in random_axes], source)
    if is_fwmav(base) and base.get("trials", 1) != 1:
        raise ScenarioError(base_source, f"{base_prefix}trials", f"a sweep run flies one trial, so the base's "
                            f"trials: {base.get('trials')!r} would be ignored; expected 1 or no trials key "
                            "(the sweep file's own trials: repeats each run; set: {trials: 1} overrides the base)")
    base_seed = base.get("seed", 0)
    if not isinstance(base_seed, int) or base_seed < 0:
        raise ScenarioError(source, "seed", "expected a non-negative integer seed in the base scenario")
    n_runs = math.prod(len(v) for v in spec.grid.values()) * spec.trials  # counted before expanding
    if n_runs > MAX_RUNS:
        raise ScenarioError(source, "grid", f"the sweep has {n_runs:.3g} runs (grid x trials); expected at "
                                            f"most {MAX_RUNS} (validating each takes about a millisecond)")
    runs = expand_runs(spec.name, base, grid=spec.grid, random_seed=spec.random.seed if spec.random else 0,
                       random_axes=random_axes, trials=spec.trials,
                       set_keys=list(sets), source=source, base_source=base_source, base_prefix=base_prefix,
                       parse=parse_fwmav_scenario if is_fwmav(base) else None)
    return spec, runs
