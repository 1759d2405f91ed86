"""Open-loop voltage programs: steps, pulses, chirps, PRBS, multisines, recorded samples.

A program is a sum of items per motor; :class:`OpenLoopController` plays one program per
motor and ignores the measurements (the experiments of docs/calibration.md, run on the
twin or exported with ``aero2-twin excite`` to play on the rig).
Every item is a pure function of time t (s) returning volts:

==============  ==================================================================
item            value at t
==============  ==================================================================
``Step``        ``value`` for t >= ``time``, else 0
``Pulse``       ``value`` for ``start`` <= t < ``start + width``, else 0
``Chirp``       ``amplitude sin(2 pi (f0 tau + (f1 - f0) tau^2 / (2 T)))`` for
                0 <= tau = t - start < T (linear sweep f0 -> f1 Hz), plus ``offset``
``Prbs``        ``offset +- amplitude``, one pseudo-random sign per ``bit`` s
                (seeded), for start <= t < start + duration
``Multisine``   ``offset + amplitude sum_k sin(2 pi f_k tau + phi_k) / n`` with
                Schroeder phases phi_k = -pi k (k - 1) / n (low crest factor)
``Samples``     the recorded value of the last sample at or before t (zero-order hold)
==============  ==================================================================

The kernel form (both backends, twin/sim/kernels): :func:`pack_program` flattens a
program into float64 slots, :func:`program_value` evaluates that table with the same
arithmetic as the items' ``__call__``, and :func:`open_loop_update` is the law's tick.
Packed item: ``[kind, size, numbers...]`` (``size`` counts every slot of the item)::

    step       [1, 4, time, value]
    pulse      [2, 5, start, width, value]
    chirp      [3, 8, amplitude, f0, f1, start, duration, offset]
    prbs       [4, 8 + n, amplitude, bit, start, duration, offset, n, signs (n)]
    multisine  [5, 7 + n, amplitude, start, duration, offset, n, frequencies (n)]
    samples    [6, 3 + 2n, n, times (n), values (n)]

and a program is ``[n_items, item, item, ...]``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from controllers.base import Reference
from controllers.kernels import IO_SIZE, IO_U

__all__ = ["Step", "Pulse", "Chirp", "Prbs", "Multisine", "Samples", "Program", "OpenLoopController",
           "pack_program", "program_table", "program_value", "open_loop_update"]

ITEM_STEP, ITEM_PULSE, ITEM_CHIRP, ITEM_PRBS, ITEM_MULTISINE, ITEM_SAMPLES = 1.0, 2.0, 3.0, 4.0, 5.0, 6.0


class _Item:
    """A program item: its value at time ``t`` (s), V, is its packed form's (one formula,
    :func:`_item_value`, shared with the kernel)."""

    def __call__(self, t: float) -> float:
        return _item_value(_pack_item(self), 0, t)


@dataclass(frozen=True)
class Step(_Item):
    time: float
    value: float


@dataclass(frozen=True)
class Pulse(_Item):
    start: float
    width: float
    value: float


@dataclass(frozen=True)
class Chirp(_Item):
    amplitude: float
    f0_hz: float
    f1_hz: float
    start: float
    duration: float
    offset: float = 0.0


@dataclass(frozen=True)
class Prbs(_Item):
    amplitude: float
    bit: float
    start: float
    duration: float
    seed: int = 0
    offset: float = 0.0
    _signs: tuple[float, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        n = max(1, math.ceil(self.duration / self.bit))
        bits = np.random.default_rng(self.seed).integers(0, 2, n)
        object.__setattr__(self, "_signs", tuple(float(2 * b - 1) for b in bits))


@dataclass(frozen=True)
class Multisine(_Item):
    amplitude: float
    frequencies_hz: tuple[float, ...]
    start: float
    duration: float
    offset: float = 0.0


@dataclass(frozen=True)
class Samples(_Item):
    """Recorded (time s, volts) samples, held from each sample to the next; 0 before the first."""

    times: tuple[float, ...]
    values: tuple[float, ...]


@dataclass(frozen=True)
class Program:
    """The sum of ``items`` (volts)."""

    items: tuple

    @functools.cached_property
    def packed(self) -> list[float]:
        """The slots of the program (:func:`pack_program`)."""
        return pack_program(self)

    def __call__(self, t: float) -> float:
        return program_value(self.packed, 0, t)

    def sample(self, times: np.ndarray) -> np.ndarray:
        """The program at each of ``times`` (s), V."""
        return np.array([self(float(t)) for t in times])


class OpenLoopController:
    """Plays ``front`` and ``back`` programs (V); the measurements are not used.

    One tick is :func:`open_loop_update` on the controller's array ``IO block | front
    program | back program`` (:func:`program_table`), as the kernel runs it:
    ``kernel_params`` are the programs' offsets from the first one, ``kernel_tables`` the
    programs' slots.
    """

    signal_names: tuple[str, ...] = ()
    sliding_names: tuple[str, ...] = ()

    def __init__(self, front: Program, back: Program) -> None:
        self.front, self.back = front, back
        table, self.back_at = program_table(front, back)
        self.a = np.concatenate([np.zeros(IO_SIZE), table])

    def kernel_params(self) -> tuple[float, ...]:
        return (0.0, float(self.back_at))

    def kernel_state(self) -> tuple[float, ...]:
        return ()

    def kernel_tables(self) -> tuple[float, ...]:
        return tuple(self.a[IO_SIZE:].tolist())

    def reset(self) -> None:
        pass

    def update(self, t: float, y: tuple[float, float], r: Reference) -> tuple[float, float]:
        open_loop_update(self.a, IO_SIZE, IO_SIZE + self.back_at, 0, t)
        return float(self.a[IO_U]), float(self.a[IO_U + 1])

    def signals(self) -> tuple[float, ...]:
        return ()


# ---- the kernel form (module docstring) ----------------------------------------------------

def _pack_item(item) -> list[float]:
    if isinstance(item, Step):
        body = [ITEM_STEP, item.time, item.value]
    elif isinstance(item, Pulse):
        body = [ITEM_PULSE, item.start, item.width, item.value]
    elif isinstance(item, Chirp):
        body = [ITEM_CHIRP, item.amplitude, item.f0_hz, item.f1_hz, item.start, item.duration, item.offset]
    elif isinstance(item, Prbs):
        body = [ITEM_PRBS, item.amplitude, item.bit, item.start, item.duration, item.offset,
                len(item._signs), *item._signs]
    elif isinstance(item, Multisine):
        body = [ITEM_MULTISINE, item.amplitude, item.start, item.duration, item.offset,
                len(item.frequencies_hz), *item.frequencies_hz]
    elif isinstance(item, Samples):
        body = [ITEM_SAMPLES, len(item.times), *item.times, *item.values]
    else:
        raise TypeError(f"no kernel form for the program item {type(item).__name__}")
    return [body[0], float(len(body) + 1)] + [float(v) for v in body[1:]]


def pack_program(program: Program) -> list[float]:
    """The slots of ``program`` (module docstring)."""
    out = [float(len(program.items))]
    for item in program.items:
        out += _pack_item(item)
    return out


def program_table(front: Program, back: Program) -> tuple[list[float], int]:
    """(both programs packed one after the other, the offset of the back one)."""
    f = pack_program(front)
    return f + pack_program(back), len(f)


def _bisect_right(a, lo, n, x):
    """The number of the ``n`` sorted values ``a[lo:lo + n]`` that are <= ``x``."""
    i, j = 0, n
    while i < j:
        mid = (i + j) // 2
        if x < a[lo + mid]:
            j = mid
        else:
            i = mid + 1
    return i


def _item_value(a, at, t):
    """The packed item at ``a[at]``, at time ``t`` (s), V."""
    kind = a[at]
    p = at + 2
    if kind == ITEM_STEP:
        return a[p + 1] if t >= a[p] else 0.0
    if kind == ITEM_PULSE:
        return a[p + 2] if a[p] <= t < a[p] + a[p + 1] else 0.0
    if kind == ITEM_CHIRP:
        amp, f0, f1, start, dur, off = a[p], a[p + 1], a[p + 2], a[p + 3], a[p + 4], a[p + 5]
        tau = t - start
        if not 0.0 <= tau < dur:
            return 0.0
        phase = f0 * tau + (f1 - f0) * tau * tau / (2.0 * dur)
        return off + amp * math.sin(2.0 * math.pi * phase)
    if kind == ITEM_PRBS:
        amp, bit, start, dur, off, n = a[p], a[p + 1], a[p + 2], a[p + 3], a[p + 4], int(a[p + 5])
        tau = t - start
        if not 0.0 <= tau < dur:
            return 0.0
        return off + amp * a[p + 6 + min(int(tau / bit), n - 1)]
    if kind == ITEM_MULTISINE:
        amp, start, dur, off, n = a[p], a[p + 1], a[p + 2], a[p + 3], int(a[p + 4])
        tau = t - start
        if not 0.0 <= tau < dur:
            return 0.0
        s = 0.0
        for k in range(1, n + 1):
            s += math.sin(2.0 * math.pi * a[p + 4 + k] * tau - math.pi * k * (k - 1) / n)
        return off + amp * s / n
    n = int(a[p])  # samples
    i = _bisect_right(a, p + 1, n, t + 1e-9) - 1
    return a[p + 1 + n + i] if i >= 0 else 0.0


def program_value(a, at, t):
    """The packed program at ``a[at]`` (:func:`pack_program`), at time ``t`` (s), V."""
    n = int(a[at])
    i = at + 1
    s = 0.0
    for _ in range(n):
        s += _item_value(a, i, t)
        i += int(a[i + 1])
    return s


def open_loop_update(ud, front_at, back_at, io, t):
    """The open-loop law's tick at time ``t`` (s): the programs packed at ``ud[front_at]`` and
    ``ud[back_at]`` give the volts of the IO block's u (controllers.kernels)."""
    ud[io + IO_U] = program_value(ud, front_at, t)
    ud[io + IO_U + 1] = program_value(ud, back_at, t)
