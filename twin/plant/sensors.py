"""Encoder model: quantized pitch/yaw angles with optional seeded Gaussian noise.

The controller sees only these measurements; true angles and rates are logged beside
them. Default resolutions are those of the vendor's Python API for the Aero 2:
2880 counts/rev on pitch and 4096 counts/rev on yaw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["EncoderSpec", "Encoders", "RateDifferentiator", "RATE_SOURCES", "PITCH_COUNTS_PER_REV",
           "YAW_COUNTS_PER_REV"]

RATE_SOURCES = ("measured", "differentiated")
"""Where the rate input of a law without an observer comes from (``plant.sensors.rate``):
``measured`` (a rate sensor: the true rate plus seeded noise) or ``differentiated``
(:class:`RateDifferentiator` on the encoder angles, the information an observer law has)."""

PITCH_COUNTS_PER_REV = 2880  # vendor Python API, Aero 2 pitch encoder
YAW_COUNTS_PER_REV = 4096    # vendor Python API, Aero 2 yaw encoder


@dataclass(frozen=True)
class EncoderSpec:
    """Resolution (counts/rev; 0 = no quantization) and noise standard deviation (rad)."""

    pitch_counts_per_rev: int = PITCH_COUNTS_PER_REV
    yaw_counts_per_rev: int = YAW_COUNTS_PER_REV
    noise_std: float = 0.0


class Encoders:
    """Measurements for ``n_ticks`` control ticks; noise drawn up front from ``rng``.

    ``measure(k, theta, psi)`` returns ``(round(theta/q_p) q_p + n_p, round(psi/q_y) q_y + n_y)``
    with ``q = 2 pi / counts`` and the k-th noise sample (no per-tick random calls).
    """

    def __init__(self, spec: EncoderSpec, n_ticks: int, rng: np.random.Generator) -> None:
        self.spec = spec
        self._qp = 2 * math.pi / spec.pitch_counts_per_rev if spec.pitch_counts_per_rev else 0.0
        self._qy = 2 * math.pi / spec.yaw_counts_per_rev if spec.yaw_counts_per_rev else 0.0
        if spec.noise_std > 0:
            self._noise = (rng.standard_normal((n_ticks, 2)) * spec.noise_std).tolist()
        else:
            self._noise = None

    def measure(self, k: int, theta: float, psi: float) -> tuple[float, float]:
        qp, qy = self._qp, self._qy
        if qp:
            theta = round(theta / qp) * qp
        if qy:
            psi = round(psi / qy) * qy
        if self._noise is not None:
            n = self._noise[k]
            return theta + n[0], psi + n[1]
        return theta, psi


class RateDifferentiator:
    """Rates (rad/s) from the encoder angles: backward difference through a first-order
    low-pass of cut-off ``cutoff_hz``, exact for a difference held over the period::

        r[k] = a r[k-1] + (1 - a) (y[k] - y[k-1]) / T,    a = exp(-2 pi cutoff_hz T)

    The first call (and after :meth:`reset`) returns zero rates.
    """

    def __init__(self, period: float, cutoff_hz: float) -> None:
        self.T = float(period)
        self.a = math.exp(-2 * math.pi * cutoff_hz * period)
        self.reset()

    def reset(self) -> None:
        self._prev: tuple[float, float] | None = None
        self._r = [0.0, 0.0]

    def step(self, y0: float, y1: float) -> tuple[float, float]:
        if self._prev is not None:
            a, b, T = self.a, 1.0 - self.a, self.T
            p0, p1 = self._prev
            self._r = [a * self._r[0] + b * (y0 - p0) / T, a * self._r[1] + b * (y1 - p1) / T]
        self._prev = (y0, y1)
        return self._r[0], self._r[1]
