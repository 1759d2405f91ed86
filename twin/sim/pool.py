"""The worker-process pool of ``compare`` and ``sweep``: start, Ctrl-C, teardown, written once.

``mujoco.set_mjcb_control`` is process-global, so runs with a Python callback go to
worker processes, one run per task:

* start method: ``fork`` where the platform has it (the workers inherit the imported
  modules, and what :func:`warm_up` loaded: no per-worker import, numba cache load or
  callback build), else ``spawn``; but never ``fork`` once Ray is loaded in this process
  (:func:`start_method`);
* Ctrl-C: the workers start with SIGINT ignored (the parent ignores it while it starts
  them, and the initializer again), so a terminal's Ctrl-C reaches only the parent,
  which stops them: no traceback from a worker. SIGTERM, which the CLI turns into an
  interrupt (twin/sim/interrupts.py), is blocked in the parent while it starts them and
  back to its default (end the process) in the workers, so that stopping them works;
* every task ends with the control callback cleared, so a reused worker starts clean;
* :func:`run_batch_shards`: compiled runs dealt into shards, each worker stepping its
  shard on ``mujoco.batch`` with one thread and handling (writing) each run as it ends,
  so that stepping and the per-run work (metrics, logs) are both spread over the workers;
* teardown: on an exception in the parent (Ctrl-C included) the queued tasks are
  cancelled and the workers terminated and joined before the exception goes on; a worker
  that dies is reported (``on_crash``) with every task it left unfinished.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable, Sequence
from typing import Any, TypeVar

__all__ = ["run_pool", "run_batch_shards", "warm_up", "run_clean", "error_line", "default_workers",
           "single_threaded_blas", "start_method"]

T = TypeVar("T")
R = TypeVar("R")

_BLAS_LIMITED = [False]
_MODELS: dict = {}
"""Compiled models and law numbers a worker keeps across its batch shards (read-only)."""


def default_workers() -> int:
    """The CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def start_method() -> str:
    """``fork`` where the platform has it and Ray is not loaded in this process, else
    ``forkserver`` (else ``spawn``).

    A process that has run Ray (the ``ray`` executor, a user's notebook) keeps Ray's C++
    objects; a forked child that finalizes one crashes in ``_raylet.so`` (segfaults seen
    here, at a moment set by the child's garbage collection: now and then in the middle of
    a run, which broke the pool and failed the runs still queued). A fork server is a
    fresh process that has never loaded Ray; its workers load the twin's modules and
    numba cache themselves.
    """
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and "ray" not in sys.modules:
        return "fork"
    return "forkserver" if "forkserver" in methods else "spawn"


def single_threaded_blas() -> None:
    """Limit the OpenBLAS builds loaded by numpy and scipy to one thread (once per process).

    A law's set-up calls LAPACK on 4x4 matrices (pole placement, expm); OpenBLAS threads
    then spin-wait on the other cores and steal them from the workers stepping physics
    (measured here: two workers at half speed each). Best effort, via ctypes.
    """
    if _BLAS_LIMITED[0]:
        return
    _BLAS_LIMITED[0] = True
    import ctypes

    import scipy.linalg  # noqa: F401 - load scipy's OpenBLAS now, so that the limit reaches it

    try:
        with open("/proc/self/maps") as f:
            libs = {line.split()[-1] for line in f if "openblas" in line.lower() and line.split()[-1].startswith("/")}
    except OSError:  # pragma: no cover - not Linux
        return
    for path in libs:
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in ("openblas_set_num_threads", "scipy_openblas_set_num_threads",
                     "openblas_set_num_threads64_", "scipy_openblas_set_num_threads64_"):
            fn = getattr(lib, name, None)
            if fn is not None:
                fn(1)


def error_line(err: BaseException) -> str:
    """``Type: message``, first line only: how a failed task is recorded."""
    return (f"{type(err).__name__}: {err}".splitlines() or [type(err).__name__])[0]


def _worker_init() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the parent's: it stops the workers
    signal.signal(signal.SIGTERM, signal.SIG_DFL)  # not the parent's interrupt: terminate() ends a worker
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})
    single_threaded_blas()


def run_clean(fn: Callable[[Any], Any], arg: Any) -> Any:
    """``fn(arg)``, then the control callback cleared: one task of a reused worker
    (this pool's, or another's such as Ray's)."""
    import mujoco

    try:
        return fn(arg)
    finally:
        mujoco.set_mjcb_control(None)  # a reused worker starts clean


def _new_pool(workers: int) -> cf.ProcessPoolExecutor:
    ctx = multiprocessing.get_context(start_method())
    if ctx.get_start_method() == "forkserver":  # the server imports these once, its workers inherit them
        ctx.set_forkserver_preload(["twin.sim.batch", "twin.sim.run", "twin.analysis.sweep_executors"])
    return cf.ProcessPoolExecutor(max_workers=workers, mp_context=ctx, initializer=_worker_init)


def _submit_all(pool: cf.ProcessPoolExecutor, fn, items: list) -> dict:
    """Submit every item with SIGINT ignored meanwhile: the pool starts its workers here,
    and they inherit the ignored signal (kept across exec, so also while spawned ones import)."""
    old = signal.getsignal(signal.SIGINT)
    mask = threading.current_thread() is threading.main_thread() and old is not None
    if mask:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})  # held, not lost: delivered below
    try:
        return {pool.submit(run_clean, fn, item): item for item in items}
    finally:
        if mask:
            signal.signal(signal.SIGINT, old)
            signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGTERM})


def _stop(pool: cf.ProcessPoolExecutor) -> None:
    procs = list((getattr(pool, "_processes", None) or {}).values())
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:  # a task already running in a worker cannot be cancelled: stop the worker
        proc.terminate()
    for proc in procs:
        proc.join(timeout=5)


def warm_up(scenarios: Iterable[Any], *, batch: bool = False) -> None:
    """Run one control tick here, before the workers fork, so that they inherit what the
    first run of a process loads (numba caches, the compiled callback): of the first
    scenario of each ``controller.backend``, or with ``batch`` of the first on mujoco.batch.
    A scenario that fails here is left to its own run to report."""
    from twin.sim.run import make_simulation

    seen: set[str] = set()
    for sc in scenarios:
        key = "batch" if batch else sc.controller.backend
        if key in seen:
            continue
        seen.add(key)
        one = sc.model_copy(update={"duration": sc.control_period})  # one tick
        try:
            if batch:
                from twin.sim.batch import run_batch

                run_batch([one], nthread=1)
            else:
                make_simulation(one).run()
        except Exception:  # noqa: BLE001 - the run itself records what is wrong
            pass
        finally:
            import mujoco

            mujoco.set_mjcb_control(None)


def run_pool(fn: Callable[[T], R], items: Iterable[T], workers: int, *, on_result: Callable[[R], None],
             on_crash: Callable[[T, BaseException], None]) -> None:
    """Run ``fn(item)`` for every item on ``workers`` processes; ``on_result`` gets each
    return value as it arrives (in the parent), ``on_crash`` each item whose worker died
    (a dead worker breaks the pool: the tasks not finished then fail too) or whose result
    could not come back. ``fn`` must be a module-level function."""
    todo = list(items)
    if not todo:
        return
    single_threaded_blas()  # before the fork: the workers inherit the limit
    pool = _new_pool(max(1, min(workers, len(todo))))
    try:
        futures = _submit_all(pool, fn, todo)
        for fut in cf.as_completed(futures):
            try:
                res = fut.result()
            except Exception as err:  # noqa: BLE001 - the worker died: record and go on
                on_crash(futures[fut], err)
                continue
            on_result(res)
        pool.shutdown(wait=True)
    except BaseException:
        _stop(pool)
        raise


def _shard(task: tuple) -> list:
    from twin.sim.batch import run_batch

    handle, items = task
    out: list = []

    def done(i: int, res) -> None:
        try:
            out.append(handle(items[i][0], res))
        except Exception as err:  # noqa: BLE001 - the handler failed: hand it the error instead
            out.append(handle(items[i][0], err))

    if len(_MODELS) > 64:
        _MODELS.clear()
    run_batch([sc for _, sc in items], nthread=1, on_result=done, recycle=True, model_cache=_MODELS)
    return out


def run_batch_shards(handle: Callable[[T, Any], R], items: Sequence[tuple[T, Any]], workers: int, *,
                     on_result: Callable[[R], None], on_crash: Callable[[T, BaseException], None],
                     shards_per_worker: int = 4) -> None:
    """Step every ``(key, scenario)`` of ``items`` (each with a compiled form) on mujoco.batch
    in ``workers`` processes, a shard of runs per task. In the worker, ``handle(key, result)``
    gets each run's RunResult (or the exception that stopped it) as it ends and must consume
    it (its arrays then serve the next run); ``on_result`` gets what it returned, in this
    process; ``on_crash`` each key of a shard whose worker died. ``handle`` must be a
    module-level function. Several shards per worker even out the load and show progress."""
    items = list(items)
    warm_up((sc for _, sc in items), batch=True)  # before the fork: the workers inherit it
    n = max(1, min(len(items), shards_per_worker * workers))
    shards = [(handle, items[i::n]) for i in range(n)]

    def crashed(task: tuple, err: BaseException) -> None:
        for key, _ in task[1]:
            on_crash(key, err)

    run_pool(_shard, shards, workers, on_result=lambda results: [on_result(r) for r in results],
             on_crash=crashed)
