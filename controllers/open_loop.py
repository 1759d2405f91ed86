"""Open-loop voltage programs: steps, pulses, chirps, PRBS, multisines, recorded samples.

A program is a sum of items per motor; :class:`OpenLoopController` plays one program per
motor and ignores the measurements (the experiments of "Calibrate the twin to your rig"
in the README, run on the twin or exported with ``aero2-twin excite`` to play on the rig).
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
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from controllers.base import Reference

__all__ = ["Step", "Pulse", "Chirp", "Prbs", "Multisine", "Samples", "Program", "OpenLoopController"]


@dataclass(frozen=True)
class Step:
    time: float
    value: float

    def __call__(self, t: float) -> float:
        return self.value if t >= self.time else 0.0


@dataclass(frozen=True)
class Pulse:
    start: float
    width: float
    value: float

    def __call__(self, t: float) -> float:
        return self.value if self.start <= t < self.start + self.width else 0.0


@dataclass(frozen=True)
class Chirp:
    amplitude: float
    f0_hz: float
    f1_hz: float
    start: float
    duration: float
    offset: float = 0.0

    def __call__(self, t: float) -> float:
        tau = t - self.start
        if not 0.0 <= tau < self.duration:
            return 0.0
        phase = self.f0_hz * tau + (self.f1_hz - self.f0_hz) * tau * tau / (2.0 * self.duration)
        return self.offset + self.amplitude * math.sin(2.0 * math.pi * phase)


@dataclass(frozen=True)
class Prbs:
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

    def __call__(self, t: float) -> float:
        tau = t - self.start
        if not 0.0 <= tau < self.duration:
            return 0.0
        return self.offset + self.amplitude * self._signs[min(int(tau / self.bit), len(self._signs) - 1)]


@dataclass(frozen=True)
class Multisine:
    amplitude: float
    frequencies_hz: tuple[float, ...]
    start: float
    duration: float
    offset: float = 0.0

    def __call__(self, t: float) -> float:
        tau = t - self.start
        if not 0.0 <= tau < self.duration:
            return 0.0
        n = len(self.frequencies_hz)
        s = sum(math.sin(2.0 * math.pi * f * tau - math.pi * k * (k - 1) / n)
                for k, f in enumerate(self.frequencies_hz, start=1))
        return self.offset + self.amplitude * s / n


@dataclass(frozen=True)
class Samples:
    """Recorded (time s, volts) samples, held from each sample to the next; 0 before the first."""

    times: tuple[float, ...]
    values: tuple[float, ...]

    def __call__(self, t: float) -> float:
        i = bisect.bisect_right(self.times, t + 1e-9) - 1
        return self.values[i] if i >= 0 else 0.0


@dataclass(frozen=True)
class Program:
    """The sum of ``items`` (volts)."""

    items: tuple

    def __call__(self, t: float) -> float:
        return sum(item(t) for item in self.items) if self.items else 0.0

    def sample(self, times: np.ndarray) -> np.ndarray:
        """The program at each of ``times`` (s), V."""
        return np.array([self(float(t)) for t in times])


class OpenLoopController:
    """Plays ``front`` and ``back`` programs (V); the measurements are not used."""

    signal_names: tuple[str, ...] = ()
    sliding_names: tuple[str, ...] = ()

    def __init__(self, front: Program, back: Program) -> None:
        self.front, self.back = front, back

    def reset(self) -> None:
        pass

    def update(self, t: float, y: tuple[float, float], r: Reference) -> tuple[float, float]:
        return self.front(t), self.back(t)

    def signals(self) -> tuple[float, ...]:
        return ()
