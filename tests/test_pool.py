"""The worker pool of compare and sweep (twin/sim/pool.py): results, errors, a dead worker, no fork after Ray."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import types
from pathlib import Path

from twin.sim import pool


def _task(x: int) -> int:
    if x == 3:
        os.kill(os.getpid(), signal.SIGKILL)  # the worker dies in the middle of a task
    if x == 5:
        raise ValueError("five")
    return x * x


def _check_pool(method: str) -> None:
    assert pool.start_method() == method
    results, crashed = [], {}
    pool.run_pool(_task, range(12), 2, on_result=results.append,
                  on_crash=lambda item, err: crashed.update({item: err}))
    assert sorted(results) == [x * x for x in range(12) if x not in (3, 5)]
    assert set(crashed) == {3, 5}
    assert isinstance(crashed[3], pool.WorkerDied) and "killed by SIGKILL" in str(crashed[3])
    assert isinstance(crashed[5], ValueError) and str(crashed[5]) == "five"


def test_a_dead_worker_fails_only_its_own_task_and_an_error_goes_back_with_its_item():
    """Forked workers, in a fresh process (this one may have loaded Ray: then it does not fork)."""
    code = "import test_pool; test_pool._check_pool('fork'); print('checked')"
    res = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).parent, capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0 and "checked" in res.stdout, res.stderr


def test_once_ray_is_loaded_the_workers_start_from_a_fork_server(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", sys.modules.get("ray") or types.ModuleType("ray"))
    _check_pool("forkserver")


def _seen(name: str) -> tuple[str | None, bool]:
    return os.environ.get(name), "/aero2-twin-test-path" in sys.path


def test_a_fork_servers_workers_see_the_environment_and_path_as_they_are_now(monkeypatch):
    """The fork server starts at its first use; a switch set later (a policy's trust, its folder) still reaches a task."""
    monkeypatch.setitem(sys.modules, "ray", sys.modules.get("ray") or types.ModuleType("ray"))
    _check_pool("forkserver")  # the server is running from here on
    monkeypatch.setenv("AERO2_TWIN_POOL_TEST", "set after the server started")
    monkeypatch.syspath_prepend("/aero2-twin-test-path")
    seen = []
    pool.run_pool(_seen, ["AERO2_TWIN_POOL_TEST"], 1, on_result=seen.append, on_crash=lambda item, err: seen.append(err))
    assert seen == [("set after the server started", True)]


class _TwoArgError(Exception):
    def __init__(self, a, b):  # pickles, but does not unpickle (its args are one string)
        super().__init__(f"{a} {b}")


def _awkward(x):
    if x == "unreadable":
        raise _TwoArgError(1, 2)
    return x


def test_an_item_that_cannot_be_sent_or_an_answer_that_cannot_be_read_fails_alone():
    import threading

    results, crashed = [], []
    pool.run_pool(_awkward, ["a", threading.Lock(), "unreadable", "b"], 1, on_result=results.append,
                  on_crash=lambda item, err: crashed.append(type(err).__name__ + ": " + str(err)))
    assert results == ["a", "b"]
    assert crashed[0].startswith("TypeError") and "pickle" in crashed[0]
    assert crashed[1].startswith("RuntimeError: the answer could not be read")


def test_the_workers_are_gone_when_the_pool_returns():
    import multiprocessing

    pool.run_pool(_task, [1, 2, 4], 2, on_result=lambda r: None, on_crash=lambda i, e: None)
    assert multiprocessing.active_children() == []
