"""Compile the tick into numba's disk cache, in the foreground or in a background process of its own.

``python -m twin.sim.kernels.build`` compiles every entry point of
:mod:`twin.sim.kernels.jit` and the compiled backend's C callback, and numba saves them
in its cache (``NUMBA_CACHE_DIR``, else ``__pycache__`` beside the sources); later
processes load them in milliseconds. On 2 cores this takes about 20-40 s of CPU and
stays under 0.6 GB (``benchmarks/bench_first_run.py``).

:func:`start_background_build` starts it detached (its own session, lowered priority,
output in a log file of the temporary folder) and returns at once: the Python backend
calls it when it finds the cache empty and runs its plain tick meanwhile
(:mod:`twin.sim.kernels.select`). At most one build runs per cache (a lock file held
while it runs); ``AERO2_TWIN_BUILD=off`` keeps builds from starting (a read-only
machine, a test that must not leave a process behind).
"""

from __future__ import annotations

import argparse
import hashlib
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["BUILD_ENV", "build", "start_background_build", "lock_path", "log_path", "main"]

BUILD_ENV = "AERO2_TWIN_BUILD"
NICENESS = 10
"""How much the background build lowers its priority (the user's runs go first)."""


def _key(numba_cache_dir: str | None) -> str:
    """One name per kernel install and cache folder (the lock and the log are named after it)."""
    cache = os.environ.get("NUMBA_CACHE_DIR", "") if numba_cache_dir is None else numba_cache_dir
    where = f"{Path(__file__).resolve().parent}|{cache}"
    return hashlib.sha256(where.encode()).hexdigest()[:16]


def lock_path(numba_cache_dir: str | None = None) -> Path:
    """The lock file a running build holds (``flock``; released when the build ends, however it ends),
    for the cache of ``numba_cache_dir`` (default: ``$NUMBA_CACHE_DIR``; empty: numba's own choice)."""
    return Path(tempfile.gettempdir()) / f"aero2-twin-build-{_key(numba_cache_dir)}.lock"


def log_path(numba_cache_dir: str | None = None) -> Path:
    """Where a background build writes what it did (seconds, CPU and peak memory, or its error)."""
    return Path(tempfile.gettempdir()) / f"aero2-twin-build-{_key(numba_cache_dir)}.log"


def build(*, callback: bool = True) -> dict[str, float]:
    """Compile (or load from the cache) every entry point and, with ``callback``, the C callback;
    the seconds each took."""
    from twin.sim.kernels import jit

    took: dict[str, float] = {}
    for name, disp in jit.entries().items():
        t0 = time.perf_counter()
        disp.compile(jit.ENTRY_SIGNATURES[name])
        took[name] = time.perf_counter() - t0
    if callback:
        from twin.sim.kernels.pointer import callback_pointer, compile_info

        callback_pointer()
        took["c_callback"] = compile_info()["kernel_s"]
    return took


def start_background_build() -> bool:
    """Start a detached build unless ``$AERO2_TWIN_BUILD`` is ``off`` or the platform cannot fork;
    True if one was started (it exits at once if another build of this cache is running)."""
    if os.environ.get(BUILD_ENV, "").strip().lower() in ("off", "0", "no", "false") or os.name != "posix":
        return False
    try:
        subprocess.run([sys.executable, "-m", "twin.sim.kernels.build", "--detach"], stdin=subprocess.DEVNULL,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
                       timeout=30, check=True)
    except (OSError, subprocess.SubprocessError):
        return False
    return True


def _build_holding_lock(log) -> int:
    import fcntl
    import resource

    with open(lock_path(), "a") as lock:
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            print("another build of this cache is running", file=log, flush=True)
            return 0
        t0 = time.perf_counter()
        try:
            took = build()
        except Exception as err:  # noqa: BLE001 - a background build reports into its log, never to a user
            print(f"build failed: {type(err).__name__}: {err}", file=log, flush=True)
            return 1
        parts = ", ".join(f"{k} {v:.1f} s" for k, v in took.items())
        usage = resource.getrusage(resource.RUSAGE_SELF)
        print(f"built in {time.perf_counter() - t0:.1f} s wall, {usage.ru_utime + usage.ru_stime:.1f} s CPU, "
              f"peak RSS {usage.ru_maxrss / 1024:.0f} MB: {parts}", file=log, flush=True)
        return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m twin.sim.kernels.build", description=__doc__.splitlines()[0])
    ap.add_argument("--detach", action="store_true",
                    help="fork, return at once, and build in the background (log: the temporary folder)")
    args = ap.parse_args(argv)
    if not args.detach:
        took = build()
        print(", ".join(f"{k} {v:.1f} s" for k, v in took.items()))
        return 0
    if os.fork():
        os._exit(0)  # the caller's child ends here; the grandchild builds on, in the caller's new session
    try:
        os.nice(NICENESS)
    except OSError:
        pass
    with open(log_path(), "a") as log:
        return _build_holding_lock(log)


if __name__ == "__main__":
    sys.exit(main())
