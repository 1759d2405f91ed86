"""The compare file (``aero2-twin compare FILE``): its format, validation and loading.

A compare file names a base scenario and the controllers to compare::

    name: compare_seed001
    description: ...
    base: compare_seed001_base.yaml     # a scenario file (relative to this file) or an inline mapping;
                                        # its `controller` key, if any, is replaced
    trials: 8                           # default 8; --trials overrides
    spectrum: {min_hz: 0.5, max_hz: 50} # band searched for the error's dominant frequency
    controllers:                        # label -> a scenario `controller` section
      pd: {type: pd, pitch: {kp: 2.25, kd: 3.0}, yaw: {kp: 2.25, kd: 3.0}}
      proposed: {type: pi_observer_smc, poles: fast}

Bad input (file, key path, expectation) raises :class:`~twin.core.errors.ScenarioError`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from pydantic import Field, PositiveFloat, PositiveInt, model_validator

from twin.core.errors import ScenarioError
from twin.config.scenario import Scenario, _KeyedError, load_yaml, parse_scenario, validated
from twin.core.strict import NameField, StrictModel
from twin.core.yaml_load import load_mapping

__all__ = ["SpectrumConfig", "CompareSpec", "CompareBase", "load_compare", "read_compare_file"]

_LABEL = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


class SpectrumConfig(StrictModel):
    """The band (Hz) searched for the tracking error's dominant frequency."""

    min_hz: PositiveFloat = 0.5
    max_hz: PositiveFloat = 50.0

    @model_validator(mode="after")
    def _check(self) -> "SpectrumConfig":
        if self.max_hz <= self.min_hz:
            raise _KeyedError("max_hz", "expected more than min_hz")
        return self


class _CompareFile(StrictModel):
    name: NameField
    description: str = ""
    base: str | dict[str, Any]
    trials: PositiveInt = 8
    spectrum: SpectrumConfig = Field(default_factory=SpectrumConfig)
    controllers: dict[str, dict[str, Any]] = Field(min_length=1)

    @model_validator(mode="after")
    def _check(self) -> "_CompareFile":
        for label in self.controllers:
            if not _LABEL.match(label):
                raise _KeyedError(f"controllers.{label}",
                                  "expected a label of letters, digits, '_', '.', '-' (it names a folder)")
        return self


@dataclass(frozen=True)
class CompareSpec:
    """A validated compare file: one scenario per controller label (seed = the base seed)."""

    name: str
    description: str
    trials: int
    scenarios: dict[str, Scenario]
    spectrum: SpectrumConfig
    source: str


def load_compare(path: str | Path, *, trials: int | None = None,
                 backend: Literal["python", "compiled"] | None = None) -> CompareSpec:
    """Read and validate a compare file and its base scenario (raises ScenarioError).

    ``trials`` (``--trials``) replaces the file's; ``backend`` (``--backend``) sets
    ``controller.backend`` of every controller (a law without a compiled form is then a
    one-line error naming it)."""
    source = str(path)
    spec, base = read_compare_file(path)
    if trials is not None and trials < 1:
        raise ScenarioError(source, "--trials", f"expected a positive number of trials, got {trials}")
    scenarios = {}
    for label, ctrl in spec.controllers.items():
        if backend is not None:
            ctrl = {**ctrl, "backend": backend}
        merged = {**base.raw, "controller": ctrl}
        try:
            scenarios[label] = parse_scenario(merged, base.source)  # builds it too (compiled form included)
        except ScenarioError as err:
            raise base.relabel(err, label) from None
    return CompareSpec(spec.name, spec.description, trials or spec.trials, scenarios, spec.spectrum, source)


@dataclass(frozen=True)
class CompareBase:
    """The base scenario of a compare file: its YAML mapping, the file it came from
    (``source``: the compare file's own for an inline base) and the key prefix of an inline
    base (``base.``) in error messages."""

    raw: dict[str, Any]
    source: str
    prefix: str
    compare_source: str

    def relabel(self, err: ScenarioError, label: str) -> ScenarioError:
        """``err`` of controller ``label``'s scenario, its key named as in the compare file."""
        if err.key == "controller" or err.key.startswith("controller."):
            return ScenarioError(self.compare_source, f"controllers.{label}{err.key[len('controller'):]}",
                                 err.expected)
        return ScenarioError(err.source, f"{self.prefix}{err.key}" if err.key else self.prefix.rstrip("."),
                             err.expected)


def read_compare_file(path: str | Path) -> tuple[_CompareFile, CompareBase]:
    """The validated compare file at ``path`` and its base scenario (raises ScenarioError)."""
    source = str(path)
    raw = load_mapping(path, "compare")
    spec = validated(_CompareFile, raw, source)
    if isinstance(spec.base, str):
        base_path = Path(path).parent / spec.base
        base_raw = load_yaml(base_path)
        if not isinstance(base_raw, dict):
            raise ScenarioError(str(base_path), "", "expected a mapping of scenario keys at the top level")
        return spec, CompareBase(base_raw, str(base_path), "", source)
    return spec, CompareBase(spec.base, source, "base.", source)
