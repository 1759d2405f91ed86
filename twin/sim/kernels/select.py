"""Which tick the Python backend runs: the compiled one from numba's disk cache, or the plain Python one.

A first run on a machine finds numba's cache empty; compiling the tick then costs about
25-34 s of CPU and 0.3 GB, which a user would wait for before the first line. Instead:

* ``auto`` (the default): the compiled entry points when they load from the disk cache
  (milliseconds); otherwise the plain Python tick (:mod:`twin.sim.kernels.plain`,
  bit-identical, 7-12x a bare step per tick) while a background process compiles the
  cache for the next run (:mod:`twin.sim.kernels.build`; one at a time per machine,
  nothing to wait for, and ``AERO2_TWIN_BUILD=off`` keeps it from starting);
* ``plain``: always the plain tick (no numba compile at all);
* ``compiled``: always the compiled tick, compiled here and now if the cache holds none.

The mode is ``$AERO2_TWIN_TICK`` (read at each choice). Results do not depend on it:
the two ticks give the same recording to the last bit.
"""

from __future__ import annotations

import os
from typing import Literal

from twin.core.errors import ScenarioError

__all__ = ["TICK_ENV", "TickMode", "tick_mode", "compiled_entries"]

TICK_ENV = "AERO2_TWIN_TICK"
TickMode = Literal["auto", "plain", "compiled"]
_MODES = ("auto", "plain", "compiled")
_BUILD_STARTED = [False]


def tick_mode() -> TickMode:
    """``$AERO2_TWIN_TICK`` (default ``auto``); a value outside :data:`_MODES` is an error of one line."""
    mode = os.environ.get(TICK_ENV, "").strip().lower() or "auto"
    if mode not in _MODES:
        raise ScenarioError(f"${TICK_ENV}", "", f"expected one of {', '.join(_MODES)}, got {mode!r}")
    return mode  # type: ignore[return-value]


def compiled_entries() -> dict | None:
    """The compiled entry points to run (:func:`twin.sim.kernels.jit.entries`), or None for the plain tick.

    In ``auto`` mode a cache miss starts the background build (once per process)."""
    mode = tick_mode()
    if mode == "plain":
        return None
    from twin.sim.kernels import jit

    if mode == "compiled":
        return jit.entries()
    found = jit.cached_entries()
    if found is None and not _BUILD_STARTED[0]:
        from twin.sim.kernels.build import start_background_build

        _BUILD_STARTED[0] = True
        start_background_build()
    return found
