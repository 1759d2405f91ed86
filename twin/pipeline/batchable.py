"""Whether runs go to ``mujoco.batch``: the one rule of ``compare`` and ``sweep``.

Runs go to the batch (the compiled callback on ``mujoco.batch``, :mod:`twin.sim.batch`)
whenever every one of them has a compiled form (:func:`twin.sim.compiled.check_compilable`:
it follows the laws and plant features the compiled backend covers) and none asks for
the Python callback by name (``controller.backend: python`` written in its file, or
``--backend python``). The Python and compiled backends give the same recording.
"""

from __future__ import annotations

from collections.abc import Iterable

from twin.core.errors import ScenarioError
from twin.config.scenario import Scenario

__all__ = ["batchable", "asks_for_python"]


def asks_for_python(scenario: Scenario) -> bool:
    """``controller.backend: python`` set explicitly (not the default)."""
    c = scenario.controller
    return c.backend == "python" and "backend" in c.model_fields_set


def batchable(scenarios: Iterable[Scenario]) -> bool:
    """Every scenario compiles and none asks for the Python callback."""
    from twin.sim.compiled import check_compilable

    for sc in scenarios:
        if asks_for_python(sc):
            return False
        try:
            check_compilable(sc)
        except ScenarioError:
            return False
    return True
