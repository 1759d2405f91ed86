"""Bare ``mj_step`` throughput of a list of runs' own models: the reference of the study benchmarks.

Each run's model (its plant, perturbed parameters and dummy mass included) is stepped for
the run's number of physics steps with ctrl held at a constant 5 V / -3 V and no control
callback, on ``mujoco.batch.Batch`` with ``nthread`` threads (bit-identical to a serial
loop, so the same work as ``mj_step`` on ``nthread`` cores). Models of one structure share a Batch.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import mujoco
import mujoco.batch
import numpy as np

from twin.config.scenario import Scenario
from twin.sim.runtime import Simulation

__all__ = ["bare_rate"]


def bare_rate(scenarios: Sequence[Scenario], nthread: int) -> float:
    """Simulated seconds per wall second of bare mj_step over every scenario's model."""
    groups: dict[tuple, list[tuple[mujoco.MjModel, int]]] = {}
    for sc in scenarios:
        m = Simulation(sc).model
        steps = sc.n_ticks * sc.steps_per_tick
        groups.setdefault((m.nq, m.nv, m.na, m.nu, steps), []).append((m, steps))
    simulated = sum(sc.duration for sc in scenarios)
    wall = 0.0
    for members in groups.values():
        models = [m for m, _ in members]
        batch = mujoco.batch.Batch(models[0], nsim=len(models), nthread=nthread)
        batch.set_models(models)
        batch.reset()
        batch.bind("ctrl")[:] = np.array([5.0, -3.0])
        t0 = time.perf_counter()
        batch.step(nstep=members[0][1])
        wall += time.perf_counter() - t0
    return simulated / wall
