"""The compiled tick as MuJoCo's ``mjcb_control``: one C function pointer per process.

:func:`callback_pointer` builds the C callback of :func:`twin.sim.kernels.jit.c_callback`
for this MuJoCo build's mjData layout (:mod:`twin.core.mjdata_layout`, checked once per
process): from numba's disk cache, or compiled there and then. The compiled backend
(:mod:`twin.sim.compiled`, :mod:`twin.sim.batch`) installs it; so does the Python backend
(:mod:`twin.sim.runtime`) for a run with nothing of the host's in the tick, when the
cache holds it.
"""

from __future__ import annotations

import time

__all__ = ["callback_pointer", "compile_info"]

_CALLBACK = None
_COMPILE_INFO: dict = {}


def callback_pointer(*, cached_only: bool = False):
    """The C callback (a ctypes function pointer for ``mujoco.set_mjcb_control``), built once per process;
    with ``cached_only``, None unless it loads from numba's disk cache (then nothing is compiled)."""
    global _CALLBACK
    if _CALLBACK is None:
        from twin.sim.kernels.jit import c_callback, cache_dir
        from twin.core.mjdata_layout import checked_offsets

        t0 = time.perf_counter()
        off = checked_offsets()
        t1 = time.perf_counter()
        mjcb_control = c_callback((off.time, off.qpos, off.qvel, off.act, off.ctrl, off.qfrc_applied, off.xpos,
                                   off.site_xpos, off.userdata, off.model_nuserdata), cached_only=cached_only)
        if mjcb_control is None:
            return None
        t2 = time.perf_counter()
        _COMPILE_INFO.update(check_s=t1 - t0, kernel_s=t2 - t1, kernel_from_cache=bool(mjcb_control.cache_hits),
                             total_s=t2 - t0, cache_dir=cache_dir())
        _CALLBACK = mjcb_control
    return _CALLBACK.ctypes


def compile_info() -> dict:
    """How long the C callback (the whole tick) took to compile or to load from the on-disk cache
    (``kernel_s``, ``kernel_from_cache``, ``cache_dir``), and the mjData layout check (``check_s``)."""
    callback_pointer()
    return dict(_COMPILE_INFO)
