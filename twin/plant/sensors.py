"""Encoder model: quantized pitch/yaw angles with optional seeded Gaussian noise.

The controller sees only these measurements; true angles and rates are logged beside
them. Default resolutions are those of the vendor's Python API for the Aero 2:
2880 counts/rev on pitch and 4096 counts/rev on yaw.

:func:`quantize` is the encoder model of both simulation backends (``twin.sim.kernels``
compiles it); the noise is drawn up front, one (n_ticks, 2) array per run.
:func:`differentiate` gives the rates of a law without observer from those encoder
angles when ``plant.sensors.rate`` is ``differentiated`` (both backends too).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["EncoderSpec", "Encoders", "PITCH_COUNTS_PER_REV", "YAW_COUNTS_PER_REV", "quantize",
           "encoder_noise", "RATE_SOURCES", "RATE_DIFF_SIZE", "rate_diff_params", "differentiate"]

RATE_SOURCES = ("measured", "differentiated")
"""Where the rate input of a law without an observer comes from (``plant.sensors.rate``):
``measured`` (a rate sensor: the true rate plus seeded noise) or ``differentiated``
(:func:`differentiate` on the encoder angles, the information an observer law has)."""

PITCH_COUNTS_PER_REV = 2880  # vendor Python API, Aero 2 pitch encoder
YAW_COUNTS_PER_REV = 4096    # vendor Python API, Aero 2 yaw encoder


@dataclass(frozen=True)
class EncoderSpec:
    """Resolution (counts/rev; 0 = no quantization) and noise standard deviation (rad)."""

    pitch_counts_per_rev: int = PITCH_COUNTS_PER_REV
    yaw_counts_per_rev: int = YAW_COUNTS_PER_REV
    noise_std: float = 0.0


def quantize(x: float, q: float) -> float:
    """``round(x / q) q`` (rad), rounding half to even as Python's ``round``; ``q = 0``: no quantization."""
    if q == 0.0:
        return x
    v = x / q
    r = math.floor(v)
    diff = v - r
    if diff > 0.5 or (diff == 0.5 and r % 2.0 != 0.0):
        r += 1.0
    return r * q


def encoder_noise(spec: EncoderSpec, n_ticks: int, rng: np.random.Generator) -> np.ndarray | None:
    """The (n_ticks, 2) noise samples (rad) of a run, or None without noise."""
    if spec.noise_std > 0:
        return rng.standard_normal((n_ticks, 2)) * spec.noise_std
    return None


class Encoders:
    """Measurements for ``n_ticks`` control ticks; noise drawn up front from ``rng``.

    ``measure(k, theta, psi)`` returns ``(round(theta/q_p) q_p + n_p, round(psi/q_y) q_y + n_y)``
    with ``q = 2 pi / counts`` and the k-th noise sample (no per-tick random calls).
    """

    def __init__(self, spec: EncoderSpec, n_ticks: int, rng: np.random.Generator) -> None:
        self.spec = spec
        self._qp = 2 * math.pi / spec.pitch_counts_per_rev if spec.pitch_counts_per_rev else 0.0
        self._qy = 2 * math.pi / spec.yaw_counts_per_rev if spec.yaw_counts_per_rev else 0.0
        noise = encoder_noise(spec, n_ticks, rng)
        self._noise = noise.tolist() if noise is not None else None

    @property
    def quanta(self) -> tuple[float, float]:
        """(pitch, yaw) quantization steps, rad (0: none)."""
        return self._qp, self._qy

    def measure(self, k: int, theta: float, psi: float) -> tuple[float, float]:
        theta = quantize(theta, self._qp)
        psi = quantize(psi, self._qy)
        if self._noise is not None:
            n = self._noise[k]
            return theta + n[0], psi + n[1]
        return theta, psi


# ---- rate differentiator (plant.sensors.rate: differentiated), a kernel piece ------------------
# block at ``base``: a (filter pole), T (s), has_prev, y_prev pitch, yaw (rad), r pitch, yaw (rad/s)
RATE_DIFF_SIZE = 7


def rate_diff_params(period: float, cutoff_hz: float) -> list[float]:
    """The initial block of :func:`differentiate`: ``a = exp(-2 pi cutoff_hz T)``, T, no previous sample."""
    return [math.exp(-2 * math.pi * cutoff_hz * period), float(period), 0.0, 0.0, 0.0, 0.0, 0.0]


def differentiate(a, base, y0, y1):
    """Rates (rad/s) from the encoder angles (y0, y1) (rad): backward difference through a
    first-order low-pass of cut-off f_c, exact for a difference held over the period::

        r[k] = a r[k-1] + (1 - a) (y[k] - y[k-1]) / T,    a = exp(-2 pi f_c T)

    The first tick returns zero rates. Reads and advances the block ``a[base:base + RATE_DIFF_SIZE]``.
    """
    if a[base + 2] != 0.0:
        c, T = a[base], a[base + 1]
        b = 1.0 - c
        a[base + 5] = c * a[base + 5] + b * (y0 - a[base + 3]) / T
        a[base + 6] = c * a[base + 6] + b * (y1 - a[base + 4]) / T
    a[base + 2] = 1.0
    a[base + 3], a[base + 4] = y0, y1
    return a[base + 5], a[base + 6]
