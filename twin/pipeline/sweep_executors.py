"""Where a sweep's runs execute; every executor gives the same records.

* ``batch``: the compiled callback on ``mujoco.batch`` (:mod:`twin.sim.batch`), the
  default when :func:`twin.pipeline.batchable.batchable`: with N > 1 workers, shards of
  runs on N worker processes (:func:`twin.sim.pool.run_batch_shards`: each steps its
  shard with one thread and writes its records, so metrics and files are spread too);
  with one, in this process.
* ``local``: the worker pool of :mod:`twin.sim.pool`, N processes, one run per task with
  the run's own ``controller.backend`` (a four-wing MAV run: :mod:`twin.pipeline.fwmav_sweep`).
* ``ray``: the same tasks as Ray remote functions; ``address`` joins a cluster, none
  starts a local one with N CPUs (shut down when the sweep ends, on errors and Ctrl-C
  too). Optional extra: ``pip install 'aero2-twin[cluster]'``.

Each executor calls ``on_record`` with every run's record (:mod:`twin.pipeline.sweep_records`)
as the run ends, in the calling process.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Literal

from twin.pipeline.batchable import batchable
from twin.pipeline.fwmav_sweep import execute_fwmav_run, is_fwmav_run
from twin.pipeline.sweep_records import failed, finish
from twin.core.errors import ScenarioError
from twin.config.sweep_runs import SweepRun
from twin.sim.pool import error_line, run_batch_shards, run_clean, run_pool, warm_up

__all__ = ["Executor", "EXECUTORS", "RAY_MISSING", "compilable", "execute_run", "run_on"]

Executor = Literal["batch", "local", "ray"]
EXECUTORS = ("batch", "local", "ray")
RAY_MISSING = ("the ray executor needs Ray, an optional extra: pip install 'aero2-twin[cluster]' "
               "(or pip install 'ray>=2.9')")

OnRecord = Callable[[dict], None]

_MODEL_CACHE: dict = {}
"""Compiled models and law numbers a reused worker keeps from earlier tasks (read-only)."""


def compilable(runs: Sequence[SweepRun]) -> bool:
    """Whether the valid runs can go to the batch executor (:func:`twin.pipeline.batchable.batchable`)."""
    if any(is_fwmav_run(r) for r in runs):
        return False
    return batchable(r.scenario for r in runs if r.scenario is not None)


def execute_run(run: SweepRun, out_dir: str | None, logs: bool = False) -> dict:
    """One task of the ``local`` and ``ray`` executors: simulate one run, write its record."""
    from twin.sim.backends import make_simulation

    out = Path(out_dir) if out_dir is not None else None
    if run.scenario is None:
        return failed(run, run.invalid or "invalid scenario", out)
    if is_fwmav_run(run):  # the four-wing MAV (twin/pipeline/fwmav_sweep.py)
        return execute_fwmav_run(run, out_dir, logs)
    try:
        scenario = run.scenario
        if scenario.controller.backend == "compiled":
            from twin.sim.compiled import CompiledSimulation

            if len(_MODEL_CACHE) > 64:
                _MODEL_CACHE.clear()
            sim = CompiledSimulation(scenario, source=f"run {run.id}", model_cache=_MODEL_CACHE)
        else:
            sim = make_simulation(scenario)
        return finish(run, sim.run(), out, logs)
    except Exception as err:  # noqa: BLE001 - a failing run is recorded, the sweep goes on
        return failed(run, error_line(err), out)


def _task(args: tuple) -> dict:
    return execute_run(*args)


def run_on(executor: Executor, todo: list[SweepRun], out: Path, *, logs: bool, workers: int,
           address: str | None, on_record: OnRecord, progress: Callable[[float], None] | None) -> None:
    """Run ``todo`` on ``executor``; ``progress`` (the simulated fraction) is the batch's."""
    if executor == "batch":
        _batch(todo, out, logs, workers, on_record, progress)
    elif executor == "local":
        _local(todo, out, logs, workers, on_record)
    else:
        _ray(todo, out, logs, workers, address, on_record)


def _batch(todo: list[SweepRun], out: Path, logs: bool, workers: int, on_record: OnRecord,
           progress: Callable[[float], None] | None) -> None:
    valid = []
    for run in todo:
        if run.scenario is None:
            on_record(failed(run, run.invalid or "invalid scenario", out))
        else:
            valid.append(run)
    if not valid:
        return
    if workers > 1:  # shards in worker processes: the metrics and files are spread too
        run_batch_shards(_handle, [((run, out, logs), run.scenario) for run in valid], workers,
                         on_result=on_record, on_crash=lambda key, err: on_record(failed(key[0], error_line(err), out)))
        return
    from twin.sim.batch import run_batch

    run_batch([r.scenario for r in valid], nthread=1, recycle=True, progress=progress,
              on_result=lambda i, res: on_record(_handle((valid[i], out, logs), res)))


def _handle(key: tuple, res) -> dict:
    """A batch run's record (in the worker of its shard, or here)."""
    run, out, logs = key
    return failed(run, error_line(res), out) if isinstance(res, BaseException) else finish(run, res, out, logs)


def _local(todo: list[SweepRun], out: Path, logs: bool, workers: int, on_record: OnRecord) -> None:
    warm_up(r.scenario for r in todo if r.scenario is not None)  # inherited by the forked workers
    tasks = [(run, str(out), logs) for run in todo]
    run_pool(_task, tasks, workers, on_result=on_record,
             on_crash=lambda task, err: on_record(failed(task[0], error_line(err), out)))


def _ray(todo: list[SweepRun], out: Path, logs: bool, workers: int, address: str | None,
         on_record: OnRecord) -> None:
    try:
        import ray
    except ImportError:
        raise ScenarioError("--executor ray", "", RAY_MISSING) from None
    started = False  # a local Ray this sweep started: shut down at the end, errors and Ctrl-C included
    if not ray.is_initialized():
        if address:
            ray.init(address=address, log_to_driver=False)
        else:
            root = str(Path(__file__).resolve().parents[2])
            path = os.pathsep.join([root] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])
            started = True
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False,
                     runtime_env={"env_vars": {"PYTHONPATH": path}})
    pending: dict = {}
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(run_clean)
        pending = {remote.remote(_task, (run, str(out), logs)): run for run in todo}
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                run = pending.pop(ref)
                try:
                    rec = ray.get(ref)
                except Exception as err:  # noqa: BLE001 - a task died: record and go on
                    rec = failed(run, error_line(err), out)
                on_record(rec)
    except BaseException:
        for ref in pending:
            try:
                ray.cancel(ref, force=True)
            except Exception:  # noqa: BLE001 - Ray going down: the shutdown below stops the rest
                pass
        raise
    finally:
        if started:
            ray.shutdown()
