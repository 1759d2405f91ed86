"""Reference trajectories per axis: value, rate and acceleration at time t.

Every profile returns ``(r, r', r'')`` in rad, rad/s, rad/s^2 and lists the times at
which it changes (for reaching-time metrics). Angles are given in degrees in the
scenario file (keys ``*_deg``) and converted once at validation.

One source for both simulation backends: each profile packs itself into a flat float
vector (:meth:`Profile.pack`: ``[kind, p0, ..., p6]``, :data:`REF_SIZE` slots, plus a
table of :meth:`Profile.table` values for waypoints) and :func:`sample` evaluates any
packed profile with scalar arithmetic only, so that ``twin.sim.kernels`` compiles it
with numba; ``profile(t)`` calls the same :func:`sample`. PCHIP waypoints are
precomputed on the host into piecewise-cubic coefficients (scipy's, evaluated in
scipy's order).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["Profile", "Constant", "Step", "Square", "Sine", "SmoothedSquare", "Waypoints", "sample",
           "REF_SIZE", "REF_CONSTANT", "REF_STEP", "REF_SQUARE", "REF_SINE", "REF_SMOOTHED_SQUARE",
           "REF_WAYPOINTS", "REF_HOST"]

Sample = tuple[float, float, float]

REF_SIZE = 8
"""Slots of a packed profile: kind, then up to seven parameters."""
REF_CONSTANT, REF_STEP, REF_SQUARE, REF_SINE, REF_SMOOTHED_SQUARE, REF_WAYPOINTS = 0.0, 1.0, 2.0, 3.0, 4.0, 5.0
REF_HOST = -1.0
"""Kind of a reference the host writes each tick (a live reference of the viewer)."""


class Profile:
    """Base of the reference profiles: ``pack()`` gives the packed vector, ``profile(t)`` samples it."""

    def pack(self, table_at: int = 0) -> list[float]:  # pragma: no cover - interface
        """``[kind, parameters...]`` (:data:`REF_SIZE` slots); ``table_at``: where :meth:`table` will lie."""
        raise NotImplementedError

    def table(self) -> list[float]:
        """Extra values of the profile (waypoints only), placed at ``table_at`` of the same array."""
        return []

    def __call__(self, t: float) -> Sample:
        packed = getattr(self, "_packed", None)
        if packed is None:
            packed = np.zeros(REF_SIZE + len(self.table()))
            packed[:REF_SIZE] = _fill(self.pack(REF_SIZE))
            packed[REF_SIZE:] = self.table()
            object.__setattr__(self, "_packed", packed)
        return sample(packed, 0, t)

    def change_times(self, duration: float) -> list[float]:
        """Times in [0, duration) at which the reference starts to change."""
        return []


def _fill(values: list[float]) -> list[float]:
    return [float(v) for v in values] + [0.0] * (REF_SIZE - len(values))


@dataclass(frozen=True)
class Constant(Profile):
    value: float  # rad

    def pack(self, table_at: int = 0) -> list[float]:
        return _fill([REF_CONSTANT, self.value])


@dataclass(frozen=True)
class Step(Profile):
    initial: float  # rad
    final: float    # rad
    time: float     # s

    def pack(self, table_at: int = 0) -> list[float]:
        return _fill([REF_STEP, self.initial, self.final, self.time])

    def change_times(self, duration: float) -> list[float]:
        return [self.time] if self.time < duration else []


@dataclass(frozen=True)
class Square(Profile):
    """offset + amplitude * (+1 on the first half period, -1 on the second); starts at t = 0."""

    amplitude: float  # rad
    period: float     # s
    offset: float = 0.0

    def pack(self, table_at: int = 0) -> list[float]:
        return _fill([REF_SQUARE, self.amplitude, self.period, self.offset])

    def change_times(self, duration: float) -> list[float]:
        return [float(x) for x in np.arange(0.0, duration, 0.5 * self.period)]


@dataclass(frozen=True)
class Sine(Profile):
    """offset + amplitude sin(2 pi f t + phase)."""

    amplitude: float   # rad
    frequency: float   # Hz
    phase: float = 0.0  # rad
    offset: float = 0.0

    def pack(self, table_at: int = 0) -> list[float]:
        return _fill([REF_SINE, self.amplitude, self.frequency, self.phase, self.offset])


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

    def pack(self, table_at: int = 0) -> list[float]:
        return _fill([REF_SMOOTHED_SQUARE, self.amplitude, self.period, self.max_rate, self.max_accel,
                      self.offset])

    def change_times(self, duration: float) -> list[float]:
        return [float(x) for x in np.arange(0.0, duration, 0.5 * self.period)]


class Waypoints(Profile):
    """Through (time s, angle rad) points: ``linear`` (rates piecewise constant),
    ``pchip`` (shape-preserving cubic, continuous rate) or ``hold`` (each value held from
    its time to the next, rate and acceleration zero: a sampled reference, as a recorded
    one). Held constant outside the points.

    Table: the n times, the n values, then for ``pchip`` the 4 x (n - 1) coefficients
    of scipy's :class:`~scipy.interpolate.PchipInterpolator` (row k: power 3 - k).
    """

    def __init__(self, times: Sequence[float], values: Sequence[float], interpolation: str = "linear"):
        self.times = np.asarray(times, dtype=float)
        self.values = np.asarray(values, dtype=float)
        self.interpolation = interpolation
        self._coefficients = None
        if interpolation == "pchip":
            from scipy.interpolate import PchipInterpolator  # 0.2-0.4 s to import: only when used

            self._coefficients = PchipInterpolator(self.times, self.values).c

    def pack(self, table_at: int = 0) -> list[float]:
        mode = {"linear": _LINEAR, "pchip": _PCHIP, "hold": _HOLD}[self.interpolation]
        return _fill([REF_WAYPOINTS, table_at, len(self.times), mode])

    def table(self) -> list[float]:
        extra = [] if self._coefficients is None else self._coefficients.ravel().tolist()
        return self.times.tolist() + self.values.tolist() + extra

    def change_times(self, duration: float) -> list[float]:
        return [float(t) for t in self.times[:-1] if t < duration]


_LINEAR, _PCHIP, _HOLD = 0.0, 1.0, 2.0
"""Packed interpolation flag of :class:`Waypoints`."""


def _waypoints(a, base: int, n: int, mode: float, t: float) -> Sample:
    """(r, r', r'') of the waypoint table at ``a[base:]`` (see :class:`Waypoints`)."""
    vals = base + n
    if t <= a[base]:
        return a[vals], 0.0, 0.0
    if t >= a[base + n - 1]:
        return a[vals + n - 1], 0.0, 0.0
    lo, hi = 0, n - 1  # the segment i with times[i] <= t < times[i + 1] (bisection)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if a[base + mid] <= t:
            lo = mid
        else:
            hi = mid
    i = lo
    s = t - a[base + i]
    if mode == _HOLD:
        return a[vals + i], 0.0, 0.0
    if mode == _LINEAR:
        slope = (a[vals + i + 1] - a[vals + i]) / (a[base + i + 1] - a[base + i])
        return a[vals + i] + slope * s, slope, 0.0
    m = n - 1  # coefficients c[k, i] at vals + n + k m + i; evaluated in scipy's order (evaluate_poly1)
    c0, c1, c2, c3 = a[vals + n + i], a[vals + n + m + i], a[vals + n + 2 * m + i], a[vals + n + 3 * m + i]
    r = c3 + c2 * s + c1 * (s * s) + c0 * (s * s * s)
    rd = c2 * 1.0 * 1.0 + c1 * s * 2.0 + c0 * (s * s) * 3.0
    rdd = c1 * 1.0 * 2.0 + c0 * s * 6.0
    return r, rd, rdd


def sample(a, base: int, t: float) -> Sample:
    """(r, r', r'') at time t (s) of the profile packed at ``a[base:base + REF_SIZE]``."""
    kind = a[base]
    p0, p1, p2, p3, p4 = a[base + 1], a[base + 2], a[base + 3], a[base + 4], a[base + 5]
    if kind == REF_CONSTANT:
        return p0, 0.0, 0.0
    if kind == REF_STEP:  # initial, final, time
        return (p1 if t >= p2 else p0), 0.0, 0.0
    if kind == REF_SQUARE:  # amplitude, period, offset
        high = (t % p1) < 0.5 * p1
        return p2 + (p0 if high else -p0), 0.0, 0.0
    if kind == REF_SINE:  # amplitude, frequency (Hz), phase, offset
        w = 2 * math.pi * p1
        x = w * t + p2
        return p3 + p0 * math.sin(x), p0 * w * math.cos(x), -p0 * w * w * math.sin(x)
    if kind == REF_SMOOTHED_SQUARE:  # amplitude, period, max_rate, max_accel, offset
        half = 0.5 * p1
        n = int(t // half)
        tau = t - n * half
        if n == 0:
            start, delta = p4, p0
        else:
            sgn = 1.0 if n % 2 == 0 else -1.0
            start, delta = p4 - sgn * p0, 2 * sgn * p0
        r, rd, rdd = _transition(delta, tau, p2, p3)
        return start + r, rd, rdd
    # waypoints: table position, number of points, interpolation flag
    return _waypoints(a, int(p0), int(p1), p2, t)
