"""Many runs in one process on ``mujoco.batch.Batch``: the compiled callback on a thread pool.

Runs whose models share a structure (sizes, integrator, step, control and log clocks,
duration) go into one :class:`mujoco.batch.Batch`; each simulation runs on its own
model (``Batch.set_models``), compiled from one spec with that run's parameters, so
plant uncertainty, motor lag and the like are per-simulation. Everything the controller
remembers and every per-run setting (gains, references, disturbances) is in that
simulation's ``userdata`` row, which the Batch saves and restores around every call;
the one compiled callback (:mod:`twin.sim.compiled`) serves them all.

The host steps every simulation one chunk at a time (:data:`twin.sim.compiled.CHUNK_S`);
the kernel writes each run's rows straight into its recording (whose address is in
the run's ``userdata``), so each run ends with the same :class:`~twin.sim.runtime.RunResult` as
:class:`~twin.sim.compiled.CompiledSimulation` gives on its own (bit-identical: the Batch is
bit-identical to a loop over one MjData per simulation). A simulation that fails
(non-finite state, MuJoCo error) is recorded with its error and leaves the others
stepping.

Memory: a run's recording (one row per control tick) is allocated when its Batch starts
and kept until it is handed to ``on_result``; at most ``max_sims`` runs are held at once,
and with ``recycle`` their arrays serve the next Batch.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence

import mujoco
import mujoco.batch
import numpy as np

from twin.core.callback import control_callback
from twin.sim.compiled import RunPlan, callback_pointer
from twin.core.errors import CallbackSequenceError, NonFiniteStateError
from twin.core.mj_warnings import WarningCapture, diverged
from twin.sim.runtime import RunResult
from twin.config.scenario import Scenario

__all__ = ["run_batch", "BATCH_MAX_SIMS"]

BATCH_MAX_SIMS = 32
"""Simulations per Batch by default (bounds the recordings held in memory)."""

ResultHandler = Callable[[int, "RunResult | BaseException"], None]


def _groups(plans: dict[int, RunPlan], max_sims: int) -> list[list[int]]:
    by_key: dict[tuple, list[int]] = {}
    for i, plan in plans.items():
        by_key.setdefault(plan.structure, []).append(i)
    out = []
    for ids in by_key.values():
        out.extend(ids[j:j + max_sims] for j in range(0, len(ids), max_sims))
    return out


def run_batch(scenarios: Sequence[Scenario], *, nthread: int = 0, max_sims: int | None = None,
              on_result: ResultHandler | None = None, progress: Callable[[float], None] | None = None,
              recycle: bool = False, model_cache: dict | None = None) -> list["RunResult | BaseException | None"]:
    """Run every scenario with the compiled callback on Batches of ``nthread`` threads.

    Args:
        scenarios: scenarios with a compiled form (``twin.sim.compiled.check_compilable``).
        nthread: Batch threads (0: all CPUs).
        max_sims: simulations per Batch at most (default: 4 per thread, at least 8, at
            most :data:`BATCH_MAX_SIMS`); bounds the recordings held at once.
        on_result: called with (index, RunResult or the exception that prevented the
            run) as each run ends; results are also returned in order.
        progress: called with the fraction of simulated ticks done.
        recycle: reuse the recording arrays of finished runs for the next Batch (no fresh
            memory to fault in); ``on_result`` must then consume each result before it
            returns, and the returned list holds None for the runs that ran.
        model_cache: compiled models (and law numbers) by plant, kept across calls (a
            worker stepping several shards builds each plant once); default: this call's.

    Returns:
        One entry per scenario: its RunResult, or the exception raised while building it.
    """
    results: list[RunResult | BaseException | None] = [None] * len(scenarios)
    if max_sims is None:
        threads = nthread if nthread > 0 else (os.cpu_count() or 1)
        max_sims = min(BATCH_MAX_SIMS, max(8, 4 * threads))
    pool: list[np.ndarray] = []

    def finish(i: int, res: RunResult | BaseException) -> None:
        results[i] = res
        if on_result is not None:
            on_result(i, res)
        if recycle and isinstance(res, RunResult):
            pool.append(res.recording.buffer)
            res.recording = None  # type: ignore[assignment] - its array now serves another run
            results[i] = None

    plans: dict[int, RunPlan] = {}
    models: dict = {} if model_cache is None else model_cache  # one compiled model per distinct plant
    for i, sc in enumerate(scenarios):
        try:
            plans[i] = RunPlan(sc, model_cache=models)
        except Exception as err:  # noqa: BLE001 - a run that cannot be built is a failed run
            finish(i, err)
    total = sum(p.n_ticks for p in plans.values()) or 1
    done_ticks = [0]
    if plans:
        pointer = callback_pointer()
        for ids in _groups(plans, max_sims):
            _run_group([plans[i] for i in ids], ids, nthread, pointer, finish, done_ticks, total, progress, pool)
            for i in ids:
                del plans[i]  # free the recordings of a finished group
    return results  # type: ignore[return-value]


def _run_group(plans: list[RunPlan], ids: list[int], nthread: int, pointer, finish, done_ticks, total,
               progress, pool: list[np.ndarray]) -> None:
    n = len(plans)
    batch = mujoco.batch.Batch(plans[0].model, nsim=n, nthread=nthread)
    batch.set_models([p.model for p in plans])
    batch.reset(stage=mujoco.mjtStage.mjSTAGE_NONE)
    qpos, qvel, ud = batch.bind("qpos"), batch.bind("qvel"), batch.bind("userdata")
    for s, plan in enumerate(plans):
        shape = (plan.n_ticks, len(plan.columns))
        buf = next((b for b in pool if b.shape == shape), None)
        if buf is not None:
            pool.remove(buf)
        plan.load(qpos[s], qvel[s], ud[s], buffer=buf)
    spt = plans[0].scenario.steps_per_tick
    active = list(range(n))
    failed: dict[int, str] = {}
    divergence: dict[int, tuple[float, str]] = {}  # MuJoCo's bad-state warning of a run, when unambiguous
    interrupted = False
    t0 = time.perf_counter()
    warns = WarningCapture().install()
    try:
        with control_callback(pointer):
            while active:
                chunk = [plans[s].next_chunk() for s in active]
                ticks = chunk[0]  # one structure: every active simulation is at the same tick
                if ticks <= 0 or any(c != ticks for c in chunk):
                    break
                since, t_chunk = len(warns.events), plans[active[0]].done * plans[active[0]].scenario.control_period
                try:
                    batch.step(ids=np.asarray(active, dtype=np.int32), nstep=ticks * spt)
                except mujoco.batch.SimulationError as err:
                    for s in err.ids:
                        failed[int(s)] = f"MuJoCo error: {batch.error(int(s))}"
                still = []
                for s in active:
                    if s in failed:
                        continue
                    try:
                        plans[s].after_chunk(ud[s], ticks)
                        still.append(s)
                    except (NonFiniteStateError, CallbackSequenceError) as err:
                        failed[s] = str(err)
                        hit = warns.divergence_in(since, t_chunk, t_chunk + ticks * plans[s].scenario.control_period)
                        if hit is not None:
                            divergence[s] = hit
                done_ticks[0] += ticks * len(active)
                active = still
                if progress:
                    progress(done_ticks[0] / total)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        warns.uninstall()
    wall = (time.perf_counter() - t0) / n  # a Batch steps its runs together: wall time shared equally
    others = warns.unattributed(set(divergence.values()), n) if n > 1 else None
    for s, plan in enumerate(plans):
        if interrupted and s not in failed:
            res = plan.result("interrupted", "interrupted by the user", wall)
        elif s in failed:
            res = plan.result("failed", failed[s], wall)
        else:
            res = plan.result("ok", None, wall)
        if n == 1:
            res = warns.settle(res)  # a lone simulation: its warnings are all its own
        elif s in divergence:
            res = diverged(res, *divergence[s])
            res.warnings = f"MuJoCo: {divergence[s][1]}"
        else:
            res.warnings = others
        finish(ids[s], res)
    if interrupted:
        raise KeyboardInterrupt
