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
    """Load what the first tick of ``scenario`` runs, so that it is ready before a timed run
    (its backend's numba tick: from the disk cache, or compiled for this machine on a first
    run, about a minute on 2 cores); the seconds it took.

    The compiled backend: its C callback (compiled here if the cache lacks it). The Python
    backend: the compiled entry points and the C callback when numba's cache holds them
    (:func:`twin.sim.kernels.select.compiled_entries`, which starts the background build on a
    miss: the run then steps the plain tick, nothing to load). Nothing of the scenario's
    model or controller is built here. A failure is left to the run to report."""
    t0 = time.perf_counter()
    try:
        from twin.sim.kernels.pointer import callback_pointer

        if getattr(scenario.controller, "backend", "python") == "compiled":
            callback_pointer()
        else:
            from twin.sim.kernels.select import compiled_entries

            if compiled_entries() is not None:
                callback_pointer(cached_only=True)
    except Exception:  # noqa: BLE001 - the run itself reports what is wrong
        pass
    return time.perf_counter() - t0
