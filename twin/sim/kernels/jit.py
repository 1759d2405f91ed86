"""numba compilation of the tick's plain functions, and the entry points both backends call.

:func:`jitted` compiles a plain function of the kernel sources (and, recursively, the
plain functions of those sources it calls) without changing the source modules, which
stay importable and runnable without numba (:mod:`twin.sim.kernels.plain` runs them as
they are). The tick's steps (:mod:`twin.sim.kernels.tick`: ``due``, ``begin``, ``law``,
``end``, ``tick``) are inlined into each entry point (numba's ``inline="always"``), so an
entry point hands the arrays over once; every other piece (the laws, the plant
functions) compiles once into a function of its own that its callers link, and LLVM
inlines the small ones. Inlining every piece too makes each entry point one function but
compiles every law once per caller: 1.36 GB and about two minutes of CPU for the C
callback alone, against 0.3 GB and 24 s; it saves 0.1-0.3 us of the 0.7-1.0 us a tick
adds to a 4-6 us step of a loaded 2-core machine (``docs/performance.md``). The entry
points (:func:`entries`) and the C callback (:func:`c_callback`) are cached on disk
(numba's ``cache=True``, in ``__pycache__`` or ``NUMBA_CACHE_DIR``): they are closures
over a digest of every kernel source file, and numba keys its cache by a function's
bytecode and closure, so editing any piece recompiles them; :func:`cached_entries` loads
them from that cache without ever compiling (:mod:`twin.sim.kernels.build` fills it, in a
background process of its own).

Entry points (``ud``: the run's userdata; addresses of the arrays in its header):

* ``c_callback(offsets)``: the compiled backend's ``mjcb_control``, reading mjData's
  arrays at the struct offsets of :mod:`twin.core.mjdata_layout`;
* ``control_at(ud, time)``: one ``mjcb_control`` call with the arrays at the addresses
  the host wrote into ``ud`` (the Python backend's callback: one array argument, cheap
  to dispatch);
* ``tick_at(ud)``: one whole tick now, without call counting (the explicit loop driver);
* ``due_at(ud, time)``, ``begin_at(ud)``, ``law_at(ud)``, ``end_at(ud)``: the pieces,
  for a host that runs its own Controller or feeds references or disturbances;
* ``rows_at(uds, ids, half)``: ``begin_at`` (``half`` ``layout.HALF_BEGIN``) or ``end_at``
  (``layout.HALF_END``) on the rows ``ids`` of an (N, size) array of userdata rows, each with
  the addresses of its own arrays, in one call (the vector environment's N policy-driven
  ticks, :mod:`twin.envs.tick_rows`); 0, or the status of the first row that failed (flagged
  in that row).
"""

from __future__ import annotations

import hashlib
import sys
import types
from pathlib import Path

from numba import njit
from numba.core import config as numba_config
from numba.core import types as nbtypes

from twin.sim.kernels import tick as _tick
from twin.sim.kernels.layout import (BLOCK_ROWS, HALF_BEGIN, HAS_NOISE, HAS_RATE_NOISE, HEADER_SIZE, MAGIC, MAGIC_VALUE,
                                     N_COLUMNS, PTR_DATA, PTR_NOISE, PTR_RATE_NOISE, PTR_REC, SIZE, SIZES)
from twin.core.pointers import f64_at, i64_at

__all__ = ["jitted", "entries", "cached_entries", "ENTRY_SIGNATURES", "c_callback", "cache_dir", "buffers",
           "KERNEL_MODULES", "source_digest"]

KERNEL_MODULES = ("controllers.kernels", "controllers.open_loop", "twin.plant.references", "twin.plant.disturbances", "twin.plant.sensors",
                  "twin.plant.actuator", "twin.plant.dummy_mass", "twin.sim.kernels.layout",
                  "twin.sim.kernels.tick", "twin.sim.kernels.jit", "twin.core.pointers")
"""The modules whose plain functions make the tick (their files make the cache digest)."""
OPTIONS = dict(error_model="numpy", nogil=True)
_JITTED: dict = {}


def jitted(fn: types.FunctionType):
    """A numba dispatcher of the plain function ``fn`` (inlined into its callers if it is one of the tick's
    steps, :mod:`twin.sim.kernels.tick`; else linked by them); the plain kernel
    functions it calls are compiled the same way (a copy of its globals points them to their dispatchers)."""
    if fn in _JITTED:
        return _JITTED[fn]
    glob = dict(fn.__globals__)
    for name in fn.__code__.co_names:
        obj = glob.get(name)
        if isinstance(obj, types.FunctionType) and obj.__module__ in KERNEL_MODULES:
            glob[name] = jitted(obj)
    clone = types.FunctionType(fn.__code__, glob, fn.__name__, fn.__defaults__, fn.__closure__)
    clone.__qualname__, clone.__module__ = fn.__qualname__, fn.__module__
    _JITTED[fn] = out = njit(inline="always" if fn.__module__ == _tick.__name__ else "never", **OPTIONS)(clone)
    return out


def cache_dir() -> str:
    """Where numba caches the compiled entry points (``NUMBA_CACHE_DIR``, or ``__pycache__`` beside this file)."""
    return numba_config.CACHE_DIR or str(Path(__file__).resolve().parent / "__pycache__")


def source_digest() -> str:
    """sha256 of the kernel source files (:data:`KERNEL_MODULES`)."""
    h = hashlib.sha256()
    for name in KERNEL_MODULES:
        h.update(Path(sys.modules[name].__file__).read_bytes())
    return h.hexdigest()


@njit(**OPTIONS)
def buffers(ud):
    """Views of the host's recording and noise blocks at the addresses in ``ud``."""
    n = int(ud[BLOCK_ROWS])
    return (f64_at(int(ud[PTR_REC]), n * int(ud[N_COLUMNS])),
            f64_at(int(ud[PTR_NOISE]), 2 * n if ud[HAS_NOISE] != 0.0 else 0),
            f64_at(int(ud[PTR_RATE_NOISE]), 2 * n if ud[HAS_RATE_NOISE] != 0.0 else 0))


@njit(**OPTIONS)
def data_views(ud):
    """Views of mjData's qpos, qvel, act, ctrl, qfrc_applied, xpos and site_xpos at the addresses in ``ud``
    (written by the Python backend's host)."""
    d = PTR_DATA
    nq, nv, na, nu = int(ud[SIZES]), int(ud[SIZES + 1]), int(ud[SIZES + 2]), int(ud[SIZES + 3])
    nb, ns = int(ud[SIZES + 4]), int(ud[SIZES + 5])
    return (f64_at(int(ud[d]), nq), f64_at(int(ud[d + 1]), nv), f64_at(int(ud[d + 2]), na),
            f64_at(int(ud[d + 3]), nu), f64_at(int(ud[d + 4]), nv), f64_at(int(ud[d + 5]), 3 * nb),
            f64_at(int(ud[d + 6]), 3 * ns))


tick, due, begin, law, end = (jitted(f) for f in (_tick.tick, _tick.due, _tick.begin, _tick.law, _tick.end))
"""Dispatchers of the tick's functions (module globals: numba's cache key holds closures, not globals)."""


@njit(**OPTIONS)
def tick_views(ud):
    """One whole tick on the arrays at the addresses in ``ud``: the body ``control_at`` and ``tick_at`` share."""
    qpos, qvel, act, ctrl, qfrc, xpos, site_xpos = data_views(ud)
    rec, noise, rate_noise = buffers(ud)
    return tick(ud, qpos, qvel, act, ctrl, qfrc, xpos, site_xpos, rec, noise, rate_noise)


@njit(**OPTIONS)
def begin_views(ud):
    """The measurement half of a tick on the arrays at the addresses in ``ud``."""
    qpos, qvel, act, ctrl, qfrc, xpos, site_xpos = data_views(ud)
    rec, noise, rate_noise = buffers(ud)
    return begin(ud, qpos, qvel, noise, rate_noise)


@njit(**OPTIONS)
def end_views(ud):
    """The command half of a tick on the arrays at the addresses in ``ud``."""
    qpos, qvel, act, ctrl, qfrc, xpos, site_xpos = data_views(ud)
    rec, noise, rate_noise = buffers(ud)
    return end(ud, qpos, act, ctrl, qfrc, xpos, site_xpos, rec)


def _make_entries(digest: str) -> dict:
    """The entry points as closures over ``digest`` alone (each names it: numba's cache key follows the sources)."""

    def control_at(ud, time):  # twin.sim.kernels.tick.control
        _ = digest
        status = due(ud, time)
        if status != _tick.TICK_DUE:
            return status
        return tick_views(ud)

    def tick_at(ud):
        _ = digest
        return tick_views(ud)

    def due_at(ud, time):
        _ = digest
        return due(ud, time)

    def begin_at(ud):
        _ = digest
        return begin_views(ud)

    def law_at(ud):
        _ = digest
        law(ud)

    def end_at(ud):
        _ = digest
        return end_views(ud)

    def rows_at(uds, ids, half):
        _ = digest
        for j in range(ids.size):
            ud = uds[ids[j]]
            status = begin_views(ud) if half == HALF_BEGIN else end_views(ud)
            if status != _tick.STATUS_OK:
                return status
        return _tick.STATUS_OK

    return {"control_at": control_at, "tick_at": tick_at, "due_at": due_at,
            "begin_at": begin_at, "law_at": law_at, "end_at": end_at, "rows_at": rows_at}


def _make_c_callback(digest: str, offsets: tuple[int, ...]):
    """``void mjcb_control(const mjModel* m, mjData* d)`` over the mjData byte ``offsets``
    (time, qpos, qvel, act, ctrl, qfrc_applied, xpos, site_xpos, userdata; mjModel.nuserdata),
    a closure over them and ``digest`` (numba's cache key follows both)."""
    o_time, o_qpos, o_qvel, o_act, o_ctrl, o_qfrc, o_xpos, o_sxpos, o_ud, o_nud = offsets

    def mjcb_control(m, d):  # pragma: no cover - runs as C
        _ = digest
        if i64_at(m + o_nud) < HEADER_SIZE:
            return  # not a twin's model
        udp = i64_at(d + o_ud)
        ud = f64_at(udp, HEADER_SIZE)
        if ud[MAGIC] != MAGIC_VALUE:
            return  # not packed (or reset by MuJoCo after a divergence)
        ud = f64_at(udp, int(ud[SIZE]))
        if due(ud, f64_at(d + o_time, 1)[0]) != _tick.TICK_DUE:
            return  # between ticks (or a failure, flagged in ud)
        nq, nv, na, nu = int(ud[SIZES]), int(ud[SIZES + 1]), int(ud[SIZES + 2]), int(ud[SIZES + 3])
        nb, ns = int(ud[SIZES + 4]), int(ud[SIZES + 5])
        rec, noise, rate_noise = buffers(ud)
        tick(ud, f64_at(i64_at(d + o_qpos), nq), f64_at(i64_at(d + o_qvel), nv), f64_at(i64_at(d + o_act), na),
             f64_at(i64_at(d + o_ctrl), nu), f64_at(i64_at(d + o_qfrc), nv), f64_at(i64_at(d + o_xpos), 3 * nb),
             f64_at(i64_at(d + o_sxpos), 3 * ns), rec, noise, rate_noise)

    return mjcb_control


def c_callback(offsets: tuple[int, ...], *, cached_only: bool = False):
    """The compiled backend's C callback (a numba ``CFunc``, cached on disk like the entry points)
    for the mjData byte offsets ``offsets`` (see :func:`_make_c_callback`); with ``cached_only``,
    None unless it loads from the disk cache (nothing is compiled)."""
    from numba.core.ccallback import CFunc

    fn = CFunc(_make_c_callback(source_digest(), tuple(int(o) for o in offsets)), (_C_ARGS, nbtypes.void),
               locals={}, options=dict(OPTIONS))
    fn.enable_caching()
    if cached_only and fn._cache.load_overload(fn._sig, fn._targetdescr.target_context) is None:
        return None
    fn.compile()  # from the disk cache when it is there (what numba's cfunc(cache=True) does)
    return fn


_C_ARGS = (nbtypes.intp, nbtypes.intp)
"""``(const mjModel* m, mjData* d)`` as integers."""


_ENTRIES: dict | None = None

_UD = nbtypes.float64[::1]
ENTRY_SIGNATURES = {"control_at": (_UD, nbtypes.float64), "tick_at": (_UD,), "due_at": (_UD, nbtypes.float64),
                    "begin_at": (_UD,), "law_at": (_UD,), "end_at": (_UD,),
                    "rows_at": (nbtypes.float64[:, ::1], nbtypes.int64[::1], nbtypes.int64)}
"""The argument types each entry point is called with (``ud`` a C-contiguous float64 array, ``time`` a float;
``uds`` a C-contiguous (N, size) float64 array, ``ids`` int64 row numbers, ``half`` an integer)."""


def entries() -> dict:
    """The compiled entry points (module docstring), built once per process (from the disk cache)."""
    global _ENTRIES
    if _ENTRIES is None:
        _ENTRIES = {name: njit(cache=True, **OPTIONS)(fn) for name, fn in _make_entries(source_digest()).items()}
    return _ENTRIES


def cached_entries() -> dict | None:
    """The entry points of :func:`entries` with every signature of :data:`ENTRY_SIGNATURES` loaded from the
    disk cache, or None if any is not there (then nothing is compiled: the caller runs the plain tick)."""
    found = {}
    for name, disp in entries().items():
        sig = ENTRY_SIGNATURES[name]
        if sig in disp.overloads:
            continue
        cres = disp._cache.load_overload(sig, disp.targetctx)  # numba's own cache look-up, without compiling
        if cres is None:
            return None
        found[name] = cres
    for name, cres in found.items():  # what Dispatcher.compile does on a cache hit
        disp = _ENTRIES[name]
        disp._cache_hits[ENTRY_SIGNATURES[name]] += 1
        disp.targetctx.insert_user_function(cres.entry_point, cres.fndesc, [cres.library])
        disp.add_overload(cres)
    return _ENTRIES
