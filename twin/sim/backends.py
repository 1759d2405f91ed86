"""The Simulation of a scenario's ``controller.backend``: Python (twin.sim.runtime) or
compiled (twin.sim.compiled), and loading a backend's tick before a timed run."""

from __future__ import annotations

import time

from twin.config.scenario import Scenario
from twin.sim.runtime import Simulation

__all__ = ["make_simulation", "load_tick"]


def make_simulation(scenario: Scenario, *, block_s: float | None = None):
    """The Simulation of ``controller.backend``: Python (twin.sim.runtime) or compiled (twin.sim.compiled);
    ``block_s``: record in blocks of about that many simulated seconds (twin.sim.recording)."""
    if getattr(scenario.controller, "backend", "python") == "compiled":
        from twin.sim.compiled import CompiledSimulation

        return CompiledSimulation(scenario, block_s=block_s)
    return Simulation(scenario, block_s=block_s)


def load_tick(scenario: Scenario) -> float:
    """Run one control tick of ``scenario`` and throw it away, so that what a first tick compiles
    or loads (its backend's numba tick: from the disk cache, or compiled for this machine on
    the first run, about a minute on 2 cores) is ready before a timed run; the seconds it
    took. A scenario that fails in that tick is left to its run to report."""
    t0 = time.perf_counter()
    try:
        make_simulation(scenario.model_copy(update={"duration": scenario.control_period})).run()
    except Exception:  # noqa: BLE001 - the run itself reports what is wrong
        pass
    return time.perf_counter() - t0
