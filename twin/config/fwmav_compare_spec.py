"""A compare file whose base scenario is the four-wing MAV (``base: {plant: {vehicle: fwmav}}``).

The file's format is :mod:`twin.config.compare_spec`'s; each entry of ``controllers`` is
a MAV scenario's ``controller`` section (``law``, ``observer``, ``poles``, ``lam``, ...)
and ``trials`` (or ``--trials``) sets every scenario's ``trials``. ``spectrum`` is not
used for the MAV. Bad input raises :class:`~twin.core.errors.ScenarioError` (one line:
file, key, expectation).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from twin.config.compare_spec import read_compare_file
from twin.config.fwmav_scenario import FwmavScenario, is_fwmav, parse_fwmav_scenario
from twin.core.errors import ScenarioError

__all__ = ["FwmavCompareSpec", "is_fwmav_compare", "load_fwmav_compare", "MAX_TRIALS"]

MAX_TRIALS = next(m.le for m in FwmavScenario.model_fields["trials"].metadata if getattr(m, "le", None) is not None)
"""Most trials of one MAV flight (the scenario's own bound on ``trials``)."""


@dataclass(frozen=True)
class FwmavCompareSpec:
    """A validated MAV compare file: one scenario per controller label (``trials`` trials each)."""

    name: str
    description: str
    trials: int
    scenarios: dict[str, FwmavScenario]
    source: str


def is_fwmav_compare(path: str | Path) -> bool:
    """Whether the compare file at ``path`` has a MAV base scenario (raises ScenarioError on a bad file)."""
    return is_fwmav(read_compare_file(path)[1].raw)


def load_fwmav_compare(path: str | Path, *, trials: int | None = None,
                       backend: Literal["python", "compiled"] | None = None) -> FwmavCompareSpec:
    """Read and validate a MAV compare file (module docstring); ``trials`` replaces the file's,
    ``backend`` sets every controller's ``backend``."""
    source = str(path)
    spec, base = read_compare_file(path)
    n = trials or spec.trials
    if not 1 <= n <= MAX_TRIALS:
        raise ScenarioError(source, "--trials" if trials is not None else "trials",
                            f"expected 1 to {MAX_TRIALS} trials (a MAV scenario's limit), got {n}")
    scenarios = {}
    for label, ctrl in spec.controllers.items():
        if backend is not None:
            ctrl = {**ctrl, "backend": backend}
        try:
            scenarios[label] = parse_fwmav_scenario({**base.raw, "controller": ctrl, "trials": n}, base.source)
        except ScenarioError as err:
            raise base.relabel(err, label) from None
    return FwmavCompareSpec(spec.name, spec.description, n, scenarios, source)
