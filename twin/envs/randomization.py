"""Domain randomization: a fresh plant parameter draw at every reset, from measured intervals.

Two sources, both drawn from the episode's Generator:

* ``plant.uncertainty`` of a scenario (twin/plant/uncertainty.py): each listed parameter in
  ``value x [1 - percent/100, 1 + percent/100]`` around the resolved parameter set, drawn by
  :func:`~twin.plant.uncertainty.perturbed_params` (as a scenario run of seed s draws it)
  with s taken from the episode's Generator;
* an identified parameter file (what ``aero2-twin identify`` writes as identify.json, or any
  YAML/JSON file of this shape), each listed parameter uniform in its 95 % interval
  (independent uniforms, in the order listed)::

      parameters:            # optional wrapper; the mapping may also be the whole file
        Kpp: {value: 0.0095, interval: [0.0091, 0.0099]}   # SI units of twin/plant/params.py
        Ksp: {value: 0.040, interval: [0.038, 0.042]}
        Dp:  {value: 0.0021}                               # no interval: fixed at value

  Names are :class:`~twin.plant.params.PlantParams` fields; other keys of an entry (``initial``,
  ``unit``...) are ignored; a name the parameter set lacks, an interval that is not
  ``[lo, hi]`` with ``lo <= hi`` or that leaves the value outside, or a non-finite number is
  a one-line :class:`~twin.core.errors.ScenarioError`.

The controller of a scenario keeps the nominal model; the environment's observer too.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twin.core.errors import ScenarioError
from twin.config.scenario import load_yaml
from twin.plant.params import PlantParams
from twin.plant.uncertainty import UncertaintyConfig, perturbed_params

__all__ = ["ParameterRandomizer", "from_uncertainty", "from_identified"]


@dataclass(frozen=True)
class ParameterRandomizer:
    """``draw(rng, params)``: ``params`` with the fixed values set, then the ``plant.uncertainty``
    draw, then each field of ``intervals`` uniform in its interval.

    Attributes:
        intervals: name -> (lo, hi) absolute values (SI; an identified file's intervals).
        fixed: name -> value set before drawing (identified values without an interval).
        uncertainty: a scenario's ``plant.uncertainty``, drawn by
            :func:`twin.plant.uncertainty.perturbed_params` (the draw of every scenario run)
            from a seed taken from ``rng``.
    """

    intervals: Mapping[str, tuple[float, float]]
    fixed: Mapping[str, float] = dataclasses.field(default_factory=dict)
    uncertainty: UncertaintyConfig | None = None

    def draw(self, rng: np.random.Generator, params: PlantParams) -> PlantParams:
        base = params.replace(**self.fixed) if self.fixed else params
        if self.uncertainty is not None:
            base = perturbed_params(base, self.uncertainty, int(rng.integers(2**63)))[0]
        names = list(self.intervals)
        if not names:
            return base
        lo = np.array([self.intervals[n][0] for n in names])
        hi = np.array([self.intervals[n][1] for n in names])
        values = lo + (hi - lo) * rng.uniform(size=len(names))
        return base.replace(**{n: float(v) for n, v in zip(names, values)})


def from_uncertainty(cfg: UncertaintyConfig) -> ParameterRandomizer:
    """The randomizer of a scenario's ``plant.uncertainty`` (factors 1 +- percent/100)."""
    return ParameterRandomizer({}, uncertainty=cfg)


def from_identified(path: str | Path) -> ParameterRandomizer:
    """The randomizer of an identified parameter file (module docstring)."""
    source = str(path)
    if str(path).endswith(".json"):
        try:
            raw = json.loads(Path(path).read_text())
        except FileNotFoundError:
            raise ScenarioError(source, "", "file not found") from None
        except (OSError, ValueError) as err:
            raise ScenarioError(source, "", f"cannot read the JSON ({err})") from None
    else:
        raw = load_yaml(path)
    if isinstance(raw, dict) and isinstance(raw.get("parameters"), dict):
        raw = raw["parameters"]
    if not isinstance(raw, dict) or not raw:
        raise ScenarioError(source, "", "expected a mapping {parameter: {value, interval: [lo, hi]}}")
    known = {f.name for f in dataclasses.fields(PlantParams)}
    intervals: dict[str, tuple[float, float]] = {}
    fixed: dict[str, float] = {}
    for name, entry in raw.items():
        if name not in known:
            raise ScenarioError(source, str(name), f"expected a parameter name, one of {sorted(known)}")
        if not isinstance(entry, dict) or "value" not in entry:
            raise ScenarioError(source, str(name), "expected a mapping with 'value' (and 'interval': [lo, hi])")
        value = _number(entry["value"], source, f"{name}.value")
        interval = entry.get("interval")
        if interval is None:
            fixed[name] = value
            continue
        if not (isinstance(interval, (list, tuple)) and len(interval) == 2):
            raise ScenarioError(source, f"{name}.interval", f"expected [lo, hi], got {interval!r}")
        lo, hi = (_number(v, source, f"{name}.interval") for v in interval)
        if not lo <= value <= hi:
            raise ScenarioError(source, f"{name}.interval",
                                f"expected lo <= value <= hi, got [{lo:g}, {hi:g}] around {value:g}")
        intervals[name] = (lo, hi)
    return ParameterRandomizer(intervals, fixed)


def _number(v, source: str, key: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ScenarioError(source, key, f"expected a finite number, got {v!r}")
    return float(v)
