"""The tick's entry points as plain Python: the same source as the compiled ones, run without numba.

:func:`plain_entries` gives the entry points of :func:`twin.sim.kernels.jit.entries`
(``control_at``, ``tick_at``, ``due_at``, ``begin_at``, ``law_at``, ``end_at``, same
arguments) for one run's arrays, calling the functions of :mod:`twin.sim.kernels.tick`
as they are. They read and write the arrays through ``memoryview`` (indexing one gives a
Python float, several times cheaper than a numpy scalar), so every value is the same
IEEE double the compiled tick computes: both give the same recording to the last bit
(tests/test_kernels.py). The Python backend runs this tick while numba's disk cache
holds no compiled one (:mod:`twin.sim.kernels.select`): 30-60 us of CPU per tick on a
loaded 2-core machine, instead of a compile of 25-34 s of CPU.

One difference: a division by zero gives an inf or a NaN in the compiled tick (numba's
numpy error model) and raises ``ZeroDivisionError`` in plain Python; the tick guards its
divisions, so neither happens in a run of a valid scenario.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from twin.sim.kernels import tick as _tick

__all__ = ["plain_entries"]


def _view(a: np.ndarray | None) -> memoryview:
    """A flat float64 memoryview of ``a`` (its own memory: ``a`` must be C-contiguous); empty for None."""
    if a is None or a.size == 0:  # None, or a model without that array (no actuator state: act)
        return memoryview(np.zeros(0))
    flat = a.reshape(-1)
    if not (flat.flags.c_contiguous and flat.dtype == np.float64) or not np.shares_memory(flat, a):
        raise ValueError("kernel buffers must be C-contiguous float64 arrays")
    return memoryview(flat)


def plain_entries(ud: np.ndarray, data, recording: np.ndarray, noise: np.ndarray | None,
                  rate_noise: np.ndarray | None) -> dict[str, Callable]:
    """The entry points over the run's userdata ``ud``, the MjData ``data`` (qpos, qvel, act, ctrl,
    qfrc_applied, xpos, site_xpos), its recording rows and noise samples.

    The ``ud`` argument each entry takes (as the compiled ones do) is ignored: they work on
    the memory of the arrays given here, which must stay the same for the run.
    """
    u = _view(ud)
    qpos, qvel, act, ctrl = _view(data.qpos), _view(data.qvel), _view(data.act), _view(data.ctrl)
    qfrc, xpos, sxpos = _view(data.qfrc_applied), _view(data.xpos), _view(data.site_xpos)
    rec, noi, rnoi = _view(recording), _view(noise), _view(rate_noise)

    def control_at(_ud, time):
        return _tick.control(u, time, qpos, qvel, act, ctrl, qfrc, xpos, sxpos, rec, noi, rnoi)

    def tick_at(_ud):
        return _tick.tick(u, qpos, qvel, act, ctrl, qfrc, xpos, sxpos, rec, noi, rnoi)

    def due_at(_ud, time):
        return _tick.due(u, time)

    def begin_at(_ud):
        return _tick.begin(u, qpos, qvel, noi, rnoi)

    def law_at(_ud):
        _tick.law(u)

    def end_at(_ud):
        return _tick.end(u, qpos, act, ctrl, qfrc, xpos, sxpos, rec)

    return {"control_at": control_at, "tick_at": tick_at, "due_at": due_at,
            "begin_at": begin_at, "law_at": law_at, "end_at": end_at}
