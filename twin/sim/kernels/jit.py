"""numba compilation of the tick's plain functions, and the entry points both backends call.

:func:`jitted` compiles a plain function of the kernel sources (and, recursively, the
plain functions of those sources it calls) without changing the source modules, which
stay importable and runnable without numba. The entry points (:func:`entries`) are
cached on disk (numba's ``cache=True``, in ``__pycache__``): they are closures over a
digest of every kernel source file, and numba keys its cache by a function's bytecode
and closure, so editing any piece recompiles them.

Entry points (``ud``: the run's userdata; addresses of the arrays in its header):

* ``control(ud, time, qpos, qvel, act, ctrl, qfrc, xpos, site_xpos, rec, noise, rate_noise)``:
  one ``mjcb_control`` call (the compiled backend's C callback passes views of mjData);
* ``control_at(ud, time)``: the same with the arrays at the addresses the host wrote
  into ``ud`` (the Python backend's callback: one array argument, cheap to dispatch);
* ``tick_at(ud)``: one whole tick now, without call counting (the explicit loop driver);
* ``due_at(ud, time)``, ``begin_at(ud)``, ``law_at(ud)``, ``end_at(ud)``: the pieces,
  for a host that runs its own Controller or feeds references or disturbances.
"""

from __future__ import annotations

import hashlib
import sys
import types
from pathlib import Path

from numba import njit

from twin.sim.kernels import tick as _tick
from twin.sim.pointers import f64_at, i64_at
from twin.sim.kernels.layout import (HAS_NOISE, HAS_RATE_NOISE, N_COLUMNS, N_TICKS, PTR_DATA, PTR_NOISE,
                                     PTR_RATE_NOISE, PTR_REC, SIZES)

__all__ = ["jitted", "entries", "buffers", "KERNEL_MODULES", "source_digest"]

KERNEL_MODULES = ("controllers.kernels", "controllers.open_loop", "twin.plant.references", "twin.plant.disturbances", "twin.plant.sensors",
                  "twin.plant.actuator", "twin.plant.dummy_mass", "twin.sim.kernels.layout",
                  "twin.sim.kernels.tick", "twin.sim.kernels.jit", "twin.sim.pointers")
"""The modules whose plain functions make the tick (their files make the cache digest)."""
OPTIONS = dict(error_model="numpy", nogil=True)
_JITTED: dict = {}


def jitted(fn: types.FunctionType):
    """A numba dispatcher of the plain function ``fn``; the plain kernel functions it calls are
    compiled the same way (a copy of its globals points them to their dispatchers)."""
    if fn in _JITTED:
        return _JITTED[fn]
    glob = dict(fn.__globals__)
    for name in fn.__code__.co_names:
        obj = glob.get(name)
        if isinstance(obj, types.FunctionType) and obj.__module__ in KERNEL_MODULES:
            glob[name] = jitted(obj)
    clone = types.FunctionType(fn.__code__, glob, fn.__name__, fn.__defaults__, fn.__closure__)
    clone.__qualname__, clone.__module__ = fn.__qualname__, fn.__module__
    _JITTED[fn] = out = njit(**OPTIONS)(clone)
    return out


def source_digest() -> str:
    """sha256 of the kernel source files (:data:`KERNEL_MODULES`)."""
    h = hashlib.sha256()
    for name in KERNEL_MODULES:
        h.update(Path(sys.modules[name].__file__).read_bytes())
    return h.hexdigest()


@njit(**OPTIONS)
def buffers(ud):
    """Views of the host's recording rows and noise samples at the addresses in ``ud``."""
    n = int(ud[N_TICKS])
    return (f64_at(int(ud[PTR_REC]), n * int(ud[N_COLUMNS])),
            f64_at(int(ud[PTR_NOISE]), 2 * n if ud[HAS_NOISE] != 0.0 else 0),
            f64_at(int(ud[PTR_RATE_NOISE]), 2 * n if ud[HAS_RATE_NOISE] != 0.0 else 0))


control, tick, due, begin, law, end = (jitted(f) for f in (_tick.control, _tick.tick, _tick.due, _tick.begin,
                                                           _tick.law, _tick.end))
"""Dispatchers of the tick's functions (module globals: numba's cache key holds closures, not globals)."""


def _make_entries(digest: str) -> dict:
    """The entry points as closures over ``digest`` alone (each names it: numba's cache key follows the sources)."""

    def control_c(ud, time, qpos, qvel, act, ctrl, qfrc, xpos, site_xpos, rec, noise, rate_noise):
        _ = digest
        return control(ud, time, qpos, qvel, act, ctrl, qfrc, xpos, site_xpos, rec, noise, rate_noise)

    def control_at(ud, time):
        _ = digest
        d = PTR_DATA
        nq, nv, na, nu = int(ud[SIZES]), int(ud[SIZES + 1]), int(ud[SIZES + 2]), int(ud[SIZES + 3])
        nb, ns = int(ud[SIZES + 4]), int(ud[SIZES + 5])
        return control(ud, time, f64_at(int(ud[d]), nq), f64_at(int(ud[d + 1]), nv), f64_at(int(ud[d + 2]), na),
                       f64_at(int(ud[d + 3]), nu), f64_at(int(ud[d + 4]), nv), f64_at(int(ud[d + 5]), 3 * nb),
                       f64_at(int(ud[d + 6]), 3 * ns), *buffers(ud))

    def tick_at(ud):
        _ = digest
        d = PTR_DATA
        nq, nv, na, nu = int(ud[SIZES]), int(ud[SIZES + 1]), int(ud[SIZES + 2]), int(ud[SIZES + 3])
        nb, ns = int(ud[SIZES + 4]), int(ud[SIZES + 5])
        return tick(ud, f64_at(int(ud[d]), nq), f64_at(int(ud[d + 1]), nv), f64_at(int(ud[d + 2]), na),
                    f64_at(int(ud[d + 3]), nu), f64_at(int(ud[d + 4]), nv), f64_at(int(ud[d + 5]), 3 * nb),
                    f64_at(int(ud[d + 6]), 3 * ns), *buffers(ud))

    def due_at(ud, time):
        _ = digest
        return due(ud, time)

    def begin_at(ud):
        _ = digest
        d = PTR_DATA
        rec, noise, rate_noise = buffers(ud)
        return begin(ud, f64_at(int(ud[d]), int(ud[SIZES])), f64_at(int(ud[d + 1]), int(ud[SIZES + 1])), noise,
                     rate_noise)

    def law_at(ud):
        _ = digest
        law(ud)

    def end_at(ud):
        _ = digest
        d = PTR_DATA
        nq, nv, na, nu = int(ud[SIZES]), int(ud[SIZES + 1]), int(ud[SIZES + 2]), int(ud[SIZES + 3])
        nb, ns = int(ud[SIZES + 4]), int(ud[SIZES + 5])
        return end(ud, f64_at(int(ud[d]), nq), f64_at(int(ud[d + 2]), na), f64_at(int(ud[d + 3]), nu),
                   f64_at(int(ud[d + 4]), nv), f64_at(int(ud[d + 5]), 3 * nb), f64_at(int(ud[d + 6]), 3 * ns),
                   buffers(ud)[0])

    return {"control": control_c, "control_at": control_at, "tick_at": tick_at, "due_at": due_at,
            "begin_at": begin_at, "law_at": law_at, "end_at": end_at}


_ENTRIES: dict | None = None


def entries() -> dict:
    """The compiled entry points (module docstring), built once per process (from the disk cache)."""
    global _ENTRIES
    if _ENTRIES is None:
        _ENTRIES = {name: njit(cache=True, **OPTIONS)(fn) for name, fn in _make_entries(source_digest()).items()}
    return _ENTRIES
