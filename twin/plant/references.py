"""Reference trajectories per axis: value, rate and acceleration at time t.

Every profile returns ``(r, r', r'')`` in rad, rad/s, rad/s^2 and lists the times at
which it changes (for reaching-time metrics). Angles are given in degrees in the
scenario file (keys ``*_deg``) and converted once at validation.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import PchipInterpolator

__all__ = ["Profile", "Constant", "Step", "Square", "Sine", "SmoothedSquare", "Waypoints"]

Sample = tuple[float, float, float]


class Profile:
    """Base of the reference profiles."""

    def __call__(self, t: float) -> Sample:  # pragma: no cover - interface
        raise NotImplementedError

    def change_times(self, duration: float) -> list[float]:
        """Times in [0, duration) at which the reference starts to change."""
        return []


@dataclass(frozen=True)
class Constant(Profile):
    value: float  # rad

    def __call__(self, t: float) -> Sample:
        return self.value, 0.0, 0.0


@dataclass(frozen=True)
class Step(Profile):
    initial: float  # rad
    final: float    # rad
    time: float     # s

    def __call__(self, t: float) -> Sample:
        return (self.final if t >= self.time else self.initial), 0.0, 0.0

    def change_times(self, duration: float) -> list[float]:
        return [self.time] if self.time < duration else []


@dataclass(frozen=True)
class Square(Profile):
    """offset + amplitude * (+1 on the first half period, -1 on the second); starts at t = 0."""

    amplitude: float  # rad
    period: float     # s
    offset: float = 0.0

    def __call__(self, t: float) -> Sample:
        high = (t % self.period) < 0.5 * self.period
        return self.offset + (self.amplitude if high else -self.amplitude), 0.0, 0.0

    def change_times(self, duration: float) -> list[float]:
        return [float(x) for x in np.arange(0.0, duration, 0.5 * self.period)]


@dataclass(frozen=True)
class Sine(Profile):
    """offset + amplitude sin(2 pi f t + phase)."""

    amplitude: float   # rad
    frequency: float   # Hz
    phase: float = 0.0  # rad
    offset: float = 0.0

    def __call__(self, t: float) -> Sample:
        w = 2 * math.pi * self.frequency
        a = w * t + self.phase
        return (self.offset + self.amplitude * math.sin(a), self.amplitude * w * math.cos(a),
                -self.amplitude * w * w * math.sin(a))


def _transition(delta: float, tau: float, vmax: float, amax: float) -> Sample:
    """Rest-to-rest move by ``delta`` with |r'| <= vmax and |r''| <= amax (trapezoidal
    velocity, triangular when vmax is not reached), evaluated ``tau`` s after its start."""
    s = math.copysign(1.0, delta)
    d = abs(delta)
    ta = vmax / amax
    if amax * ta * ta >= d:  # triangular: never reaches vmax
        ta = math.sqrt(d / amax)
        vpk, tc = amax * ta, 0.0
    else:
        vpk, tc = vmax, (d - amax * ta * ta) / vmax
    total = 2 * ta + tc
    if tau <= 0:
        return 0.0, 0.0, 0.0
    if tau < ta:
        return s * 0.5 * amax * tau * tau, s * amax * tau, s * amax
    if tau < ta + tc:
        return s * (0.5 * amax * ta * ta + vpk * (tau - ta)), s * vpk, 0.0
    if tau < total:
        rem = total - tau
        return s * (d - 0.5 * amax * rem * rem), s * amax * rem, -s * amax
    return delta, 0.0, 0.0


@dataclass(frozen=True)
class SmoothedSquare(Profile):
    """A square wave whose edges are rate- and acceleration-limited moves.

    Starts at ``offset`` at t = 0, moves to ``offset + amplitude``, at each half period to
    the other level. Each edge must finish within the half period (checked at validation).
    """

    amplitude: float  # rad
    period: float     # s
    max_rate: float   # rad/s
    max_accel: float  # rad/s^2
    offset: float = 0.0

    def __post_init__(self) -> None:
        if self.edge_duration(2 * abs(self.amplitude)) > 0.5 * self.period:
            raise ValueError("edge takes longer than half the period; raise max_rate/max_accel")

    def edge_duration(self, d: float) -> float:
        ta = self.max_rate / self.max_accel
        if self.max_accel * ta * ta >= d:
            return 2 * math.sqrt(d / self.max_accel)
        return 2 * ta + (d - self.max_accel * ta * ta) / self.max_rate

    def __call__(self, t: float) -> Sample:
        half = 0.5 * self.period
        n = int(t // half)
        tau = t - n * half
        a = self.amplitude
        if n == 0:
            start, delta = self.offset, a
        else:
            sgn = 1.0 if n % 2 == 0 else -1.0
            start, delta = self.offset - sgn * a, 2 * sgn * a
        r, rd, rdd = _transition(delta, tau, self.max_rate, self.max_accel)
        return start + r, rd, rdd

    def change_times(self, duration: float) -> list[float]:
        return [float(x) for x in np.arange(0.0, duration, 0.5 * self.period)]


class Waypoints(Profile):
    """Through (time s, angle rad) points: ``linear`` (rates piecewise constant) or
    ``pchip`` (shape-preserving cubic, continuous rate). Held constant outside the points."""

    def __init__(self, times: Sequence[float], values: Sequence[float], interpolation: str = "linear"):
        self.times = np.asarray(times, dtype=float)
        self.values = np.asarray(values, dtype=float)
        self.interpolation = interpolation
        self._pchip = PchipInterpolator(self.times, self.values) if interpolation == "pchip" else None

    def __call__(self, t: float) -> Sample:
        ts = self.times
        if t <= ts[0]:
            return float(self.values[0]), 0.0, 0.0
        if t >= ts[-1]:
            return float(self.values[-1]), 0.0, 0.0
        if self._pchip is not None:
            p = self._pchip
            return float(p(t)), float(p(t, 1)), float(p(t, 2))
        i = int(np.searchsorted(ts, t, side="right")) - 1
        slope = (self.values[i + 1] - self.values[i]) / (ts[i + 1] - ts[i])
        return float(self.values[i] + slope * (t - ts[i])), float(slope), 0.0

    def change_times(self, duration: float) -> list[float]:
        return [float(t) for t in self.times[:-1] if t < duration]
