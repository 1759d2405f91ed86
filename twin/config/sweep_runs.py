"""A sweep's run list: the grid x trials expansion, the random draws, one validated scenario per run.

The run list is deterministic: run ``i`` draws its random values from
``numpy.random.default_rng([seed, i])``, so it does not depend on the executor, the worker
count or which runs were already done. Every run's scenario is parsed (validated and its
controller built) exactly once, here; the executors take the parsed :class:`Scenario`.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import yaml

from twin.core.errors import ScenarioError
from twin.config.scenario import Scenario, apply_set, parse_scenario

__all__ = ["SweepRun", "Distribution", "assign", "axis_paths", "expand_runs", "fingerprint"]


class Distribution(Protocol):
    def draw(self, rng: np.random.Generator) -> float: ...


@dataclass(frozen=True)
class SweepRun:
    """One run of the list: its index, parameter values (by column), scenario mapping and
    the parsed scenario (None when its random draw is refused: ``invalid`` says why)."""

    index: int
    trial: int
    seed: int
    params: dict[str, Any]
    raw: dict[str, Any] = field(repr=False)
    scenario: Scenario | None = field(default=None, repr=False, compare=False)
    invalid: str | None = None

    @property
    def id(self) -> str:
        return f"{self.index:05d}"


def assign(raw: dict, key: str, value: Any, source: str) -> dict:
    """``raw`` with ``value`` set at ``key`` (several key paths joined by commas)."""
    text = yaml.safe_dump(value, default_flow_style=True).strip()
    if text.endswith("\n..."):
        text = text[:-4].strip()
    out = raw
    for k in key.split(","):
        out = apply_set(out, f"{k.strip()}={text}", source)
    return out


def axis_paths(axis: str) -> list[str]:
    """The key paths an axis of the sweep file (``grid.K1,K2``, ``random.axes.K``, ``set.K``) sets."""
    return [p.strip() for p in axis.split(".", 2 if axis.startswith("random.") else 1)[-1].split(",")]


def _product(lists: list[list[Any]]) -> list[tuple]:
    out: list[tuple] = [()]
    for values in lists:
        out = [c + (v,) for c in out for v in values]
    return out


def expand_runs(name: str, base: dict, *, grid: Mapping[str, list[Any]], random_seed: int,
                random_axes: Mapping[str, Distribution], trials: int, set_keys: Sequence[str], source: str,
                base_source: str, base_prefix: str,
                parse: Callable[[dict, str], Any] | None = None) -> list[SweepRun]:
    """Every run of the sweep, its scenario parsed by ``parse`` (raw mapping, source -> scenario;
    default: the Aero 2's :func:`~twin.config.scenario.parse_scenario`);
    a value the scenario refuses is one line naming the axis (``set``/``grid``: raised; a random
    draw: that run is invalid)."""
    parse = parse or parse_scenario
    grid_keys = list(grid)
    base_seed = base.get("seed", 0)
    runs: list[SweepRun] = []
    for combo in (dict(zip(grid_keys, c)) for c in _product([grid[k] for k in grid_keys])):
        for trial in range(trials):
            i = len(runs)
            params = dict(combo)
            if random_axes:
                rng = np.random.default_rng([random_seed, i])
                for key, dist in random_axes.items():
                    params[key] = dist.draw(rng)
            run_raw = base
            for key, value in params.items():
                axis = f"random.axes.{key}" if key in random_axes else f"grid.{key}"
                try:
                    run_raw = assign(run_raw, key, value, source)
                except ScenarioError as err:  # a key path the scenario cannot hold (an index out of range)
                    raise ScenarioError(source, axis, f"{err.key}: {err.expected}") from None
            seed = base_seed + trial
            run_raw = {**run_raw, "seed": seed, "name": f"{base.get('name', name)}_{i:05d}"}
            runs.append(SweepRun(i, trial, seed, params, run_raw))
    axes = ([f"random.axes.{k}" for k in random_axes][::-1] + [f"grid.{k}" for k in grid_keys][::-1]
            + [f"set.{k}" for k in set_keys][::-1])
    parsed, drawn_errors = [], []
    for run in runs:
        try:
            parsed.append(SweepRun(run.index, run.trial, run.seed, run.params, run.raw,
                                   parse(run.raw, f"run {run.id}")))
        except ScenarioError as err:
            named = _axis_error(err, axes, run, source, base_source, base_prefix)
            if not named.key.startswith("random.axes."):
                raise named from None
            drawn_errors.append(named)  # a random draw out of range fails only its own run...
            parsed.append(SweepRun(run.index, run.trial, run.seed, run.params, run.raw,
                                   invalid=f"ScenarioError: {err}".splitlines()[0]))
    if drawn_errors and len(drawn_errors) == len(runs):
        raise drawn_errors[0]  # ...unless no draw at all is valid: then the axis itself is wrong
    return parsed


def _axis_error(err: ScenarioError, axes: list[str], run: SweepRun, source: str, base_source: str,
                base_prefix: str) -> ScenarioError:
    """``err`` (of one run's scenario) as one line naming the sweep axis that set the key
    (last assignment first), else the base scenario's key (with the run's values, if any)."""
    key = err.key
    for below in (True, False):  # the key set by an axis (or below it), then a key above an axis
        for axis in axes:
            for p in axis_paths(axis):
                if (below and (key == p or key.startswith(p + "."))) or (not below and p.startswith(key + ".")):
                    return ScenarioError(source, axis, err.expected if key == p else f"{key}: {err.expected}")
    where = f"{base_prefix}{key}" if key else base_prefix.rstrip(".")
    if run.params:
        values = ", ".join(f"{k} = {v!r}" for k, v in run.params.items())
        return ScenarioError(base_source, where, f"{err.expected} (run {run.id}: {values})")
    return ScenarioError(base_source, where, err.expected)


def fingerprint(runs: Sequence[SweepRun]) -> str:
    """A short hash of the run list (which scenarios, in which order): ``--resume`` checks it."""
    text = json.dumps([r.raw for r in runs], sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]
