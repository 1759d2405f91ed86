"""What the compiled backend runs: the capability table the CLI and scenario validation read.

Kept apart from :mod:`twin.sim.compiled` (numba, the C callback) so that validating a
scenario imports neither numba nor the simulation host. Every built-in law compiles,
with every plant feature (encoders and noise, rate sensors or rates differentiated from
the encoders, motor lag, stiffness modes, parameter uncertainty, the actuator stage, the
dummy mass, the rig's rotor physics ``plant.rotor: rig``: its rotor forces are a C
callback of MuJoCo's, twin/plant/rotor.py), either voltage map and every reference type (waypoints included), any
number of disturbances.
"""

from __future__ import annotations

from twin.core.errors import ScenarioError

__all__ = ["COMPILED_LAWS", "check_compilable"]

COMPILED_LAWS = ("sta3", "pd", "sta", "adaptive_sta", "smc_barrier", "pi_observer_smc", "open_loop")
"""Controller types with a kernel (controllers/kernels.py; open_loop: controllers/open_loop.py): all the
built-in laws."""


def check_compilable(scenario, source: str = "<scenario>") -> None:
    """Raise a one-line ScenarioError unless the scenario (a twin.config.scenario.Scenario, which
    imports this module to validate) has a compiled form."""
    law = scenario.controller.type
    if law not in COMPILED_LAWS:
        raise ScenarioError(source, "controller.backend",
                            f"the compiled backend supports {', '.join(COMPILED_LAWS)}, got type {law!r} "
                            "(use backend: python)")
