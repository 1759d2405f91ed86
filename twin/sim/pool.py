"""The worker-process pool of ``compare`` and ``sweep``: start, Ctrl-C, teardown, written once.

``mujoco.set_mjcb_control`` is process-global, so runs with a Python callback go to
worker processes, one run per task:

* start method: ``fork`` where the platform has it (the workers inherit the imported
  modules, and what :func:`warm_up` loaded: no per-worker import, numba cache load or
  callback build), else ``spawn``; but never ``fork`` once Ray is loaded in this process
  (:func:`start_method`). A fork server's workers descend from the process it started at
  its first use, so each task carries this process's ``sys.path`` and environment
  (the trust switch of policies, a policy module's folder), adopted by the worker;
* Ctrl-C: the workers start with SIGINT ignored (the parent ignores it while it starts
  them, and the initializer again), so a terminal's Ctrl-C reaches only the parent,
  which stops them: no traceback from a worker. SIGTERM, which the CLI turns into an
  interrupt (twin/sim/interrupts.py), is blocked in the parent while it starts them and
  back to its default (end the process) in the workers, so that stopping them works;
* every task ends with the control callback cleared, so a reused worker starts clean;
* :func:`run_batch_shards`: compiled runs dealt into shards, each worker stepping its
  shard on ``mujoco.batch`` with one thread and handling (writing) each run as it ends,
  so that stepping and the per-run work (metrics, logs) are both spread over the workers;
* the pool is this module's own (``multiprocessing.Process`` workers, one pipe each, the
  parent waiting on the pipes and the process sentinels in its main thread): no helper
  thread, so nothing holds the process open after an interrupt;
* a worker that dies (a crash in native code, a kill) fails only the task it was
  running, reported (``on_crash``) with its exit status; a fresh worker takes its place
  for the tasks left;
* teardown: on an exception in the parent (Ctrl-C included) the workers are terminated
  and joined before the exception goes on; at the end they are told to stop and joined.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import sys
import threading
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from multiprocessing.reduction import ForkingPickler
from typing import Any, TypeVar

from twin.sim import interrupts

__all__ = ["run_pool", "run_batch_shards", "warm_up", "run_clean", "error_line", "default_workers",
           "single_threaded_blas", "start_method", "WorkerDied"]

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


def _worker_init(parent: int | None) -> None:
    interrupts.worker_defaults()  # Ctrl-C is the parent's; terminate() and the other signals end a worker
    _end_with_parent(parent)
    single_threaded_blas()


def _end_with_parent(parent: int | None) -> None:
    """SIGTERM this worker when its parent process dies, even by SIGKILL (Linux
    ``prctl(PR_SET_PDEATHSIG)``): a forked worker holds copies of the pipes, so it would not
    see their other end close. ``parent``: the pid it must have (None for a fork server's
    worker, whose parent is the server: the server ends with the pool's process)."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:
            ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover - no prctl
            return
        if parent is not None and os.getppid() != parent:  # the parent died before prctl took effect
            os._exit(1)


def run_clean(fn: Callable[[Any], Any], arg: Any) -> Any:
    """``fn(arg)``, then the control callback cleared: one task of a reused worker
    (this pool's, or another's such as Ray's)."""
    import mujoco

    try:
        return fn(arg)
    finally:
        mujoco.set_mjcb_control(None)  # a reused worker starts clean


class WorkerDied(RuntimeError):
    """The worker process running a task ended without answering (a crash, a kill)."""


def _worker_main(conn, parent: int | None) -> None:
    """A worker: run ``fn(item)`` for each ``(fn, item)`` received, answer ``(True, result)`` or
    ``(False, exception)``; stop on ``None`` or when the pipe breaks (its parent's death ends
    it too: :func:`_end_with_parent`)."""
    _worker_init(parent)
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        except Exception as err:  # noqa: BLE001 - a task that does not unpickle here (not importable, say)
            conn.send((False, RuntimeError(f"the task could not be read in the worker: {error_line(err)}")))
            continue
        if task is None:
            return
        fn, item, context = task
        if context is not None:
            _adopt(context)
        try:
            answer = (True, run_clean(fn, item))
        except BaseException as err:  # noqa: BLE001 - the task's error (even an exit) goes back to the parent
            answer = (False, err)
        try:
            conn.send(answer)
        except Exception as err:  # noqa: BLE001 - an answer that does not pickle: its error instead
            conn.send((False, RuntimeError(f"the result could not be sent back: {error_line(err)}")))


def _context() -> tuple[list[str], dict[str, str]]:
    """What a task carries to a worker not forked from this process: ``sys.path`` and the environment."""
    return list(sys.path), dict(os.environ)


def _adopt(context: tuple[list[str], dict[str, str]]) -> None:
    """Take the parent's ``sys.path`` and environment as they are now (see :func:`_context`)."""
    path, environ = context
    sys.path[:] = path
    if environ != os.environ:
        os.environ.clear()
        os.environ.update(environ)


def _exit_text(code: int | None) -> str:
    if code is not None and code < 0:
        try:
            return f"killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit status {code}"


class _Workers:
    """The pool's processes: start, hand out tasks, replace the dead, stop (module docstring)."""

    def __init__(self) -> None:
        self.ctx = multiprocessing.get_context(start_method())
        if self.ctx.get_start_method() == "forkserver":  # the server imports these once, its workers inherit them
            self.ctx.set_forkserver_preload(["twin.sim.batch", "twin.sim.backends"])
        self.idle: list = []  # connections of the workers waiting for a task
        self.busy: dict = {}  # connection -> index of the task its worker runs
        self.proc_of: dict = {}  # connection -> its live worker process

    def start(self) -> None:
        """One more worker, started with SIGINT ignored and SIGTERM held in this process meanwhile:
        it inherits the ignored SIGINT (kept across exec, so also while a spawned one imports)."""
        ours, theirs = self.ctx.Pipe()
        parent = None if self.ctx.get_start_method() == "forkserver" else os.getpid()
        proc = self.ctx.Process(target=_worker_main, args=(theirs, parent), daemon=True)
        main = threading.current_thread() is threading.main_thread()
        old = signal.getsignal(signal.SIGINT) if main else None
        if old is not None:
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            held = set(interrupts.SIGNALS) - {signal.SIGINT}
            mask = signal.pthread_sigmask(signal.SIG_BLOCK, held)  # held, not lost: delivered below
        try:
            proc.start()
        finally:
            if old is not None:
                signal.signal(signal.SIGINT, old)
                signal.pthread_sigmask(signal.SIG_SETMASK, mask)
        theirs.close()
        self.proc_of[ours] = proc
        self.idle.append(ours)

    def give(self, payload: bytes, index: int) -> None:
        """Send a pickled task to an idle worker (one that died after its last answer is replaced)."""
        conn = self.idle.pop()
        with interrupts.pipe_errors_handled():  # a dead worker's pipe: BrokenPipeError, not SIGPIPE
            try:
                conn.send_bytes(payload)
            except (BrokenPipeError, ConnectionResetError):
                self._replace(conn, again=True)
                conn = self.idle.pop()
                conn.send_bytes(payload)
        self.busy[conn] = index

    def _replace(self, conn, *, again: bool) -> None:
        """Forget a dead worker; start a fresh one if tasks are left (``again``)."""
        self.proc_of.pop(conn).join(timeout=5)
        conn.close()
        if again:
            self.start()

    def wait(self, more: bool) -> list:
        """[(task index, ok, result or exception)] of the tasks that ended, waiting for one at least;
        ``more``: tasks are still queued (a dead worker is then replaced)."""
        busy = list(self.busy)
        ready = set(multiprocessing.connection.wait(busy + [self.proc_of[c].sentinel for c in busy]))
        ended = []
        for conn in busy:
            proc = self.proc_of[conn]
            answered = conn in ready or conn.poll(0)
            if not answered and proc.sentinel not in ready:
                continue
            index = self.busy.pop(conn)
            try:
                if not answered:
                    raise EOFError
                data = conn.recv_bytes()
            except (EOFError, OSError):  # the worker died: its task fails, a fresh worker takes its place
                self._replace(conn, again=more)
                ended.append((index, False, WorkerDied(f"the worker process died ({_exit_text(proc.exitcode)})")))
                continue
            self.idle.append(conn)
            try:
                ok, value = pickle.loads(data)
            except Exception as err:  # noqa: BLE001 - an answer that does not unpickle here
                ok, value = False, RuntimeError(f"the answer could not be read: {error_line(err)}")
            ended.append((index, ok, value))
        return ended

    def stop(self, *, force: bool) -> None:
        """End the workers: told to stop (``force``: terminated), then joined."""
        with interrupts.pipe_errors_handled():
            for conn in self.idle + list(self.busy):
                if not force:
                    try:
                        conn.send(None)
                    except OSError:
                        pass
        procs = list(self.proc_of.values())  # the dead ones were joined when they were replaced
        for proc in procs:
            if force and proc.is_alive():
                proc.terminate()  # a task already running cannot be cancelled: stop the worker
        for proc in procs:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=5)
        for conn in self.idle + list(self.busy):
            conn.close()


def warm_up(scenarios: Iterable[Any], *, batch: bool = False) -> None:
    """Run one control tick here, before the workers fork, so that they inherit what the
    first run of a process loads (numba caches, the compiled callback): of the first
    scenario of each ``controller.backend``, or with ``batch`` of the first on mujoco.batch.
    A scenario that fails here is left to its own run to report."""
    import mujoco

    from twin.sim.backends import load_tick

    seen: set[str] = set()
    for sc in scenarios:
        key = "batch" if batch else sc.controller.backend
        if key in seen:
            continue
        seen.add(key)
        try:
            if batch:
                from twin.sim.batch import run_batch

                run_batch([sc.model_copy(update={"duration": sc.control_period})], nthread=1)  # one tick
            else:
                load_tick(sc)
        except Exception:  # noqa: BLE001 - the run itself records what is wrong
            pass
        finally:
            mujoco.set_mjcb_control(None)


def run_pool(fn: Callable[[T], R], items: Iterable[T], workers: int, *, on_result: Callable[[R], None],
             on_crash: Callable[[T, BaseException], None]) -> None:
    """Run ``fn(item)`` for every item on ``workers`` processes; ``on_result`` gets each
    return value as it arrives (in the parent), ``on_crash`` each item whose ``fn`` raised
    or whose worker died (:class:`WorkerDied`, with its exit status; the other items go on).
    ``fn`` must be a module-level function."""
    todo = list(items)
    if not todo:
        return
    single_threaded_blas()  # before the fork: the workers inherit the limit
    pool = _Workers()
    context = None if pool.ctx.get_start_method() == "fork" else _context()
    queue = deque(range(len(todo)))
    try:
        for _ in range(max(1, min(workers, len(todo)))):
            pool.start()
        while queue or pool.busy:
            while queue and pool.idle:
                index = queue.popleft()
                try:
                    payload = bytes(ForkingPickler.dumps((fn, todo[index], context)))
                except Exception as err:  # noqa: BLE001 - an item that cannot be sent fails alone
                    on_crash(todo[index], err)
                    continue
                pool.give(payload, index)
            if pool.busy:
                for index, ok, value in pool.wait(more=bool(queue)):
                    if ok:
                        on_result(value)
                    else:
                        on_crash(todo[index], value)
    except BaseException:
        pool.stop(force=True)
        raise
    pool.stop(force=False)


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
