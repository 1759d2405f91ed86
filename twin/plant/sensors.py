"""Encoder model: quantized pitch/yaw angles with optional seeded Gaussian noise.

The controller sees only these measurements; true angles and rates are logged beside
them. Default resolutions are those of the vendor's Python API for the Aero 2:
2880 counts/rev on pitch and 4096 counts/rev on yaw.

:func:`quantize` is the encoder model of both simulation backends (``twin.sim.kernels``
compiles it); the noise is drawn up front, one (n_ticks, 2) array per run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["EncoderSpec", "Encoders", "PITCH_COUNTS_PER_REV", "YAW_COUNTS_PER_REV", "quantize",
           "encoder_noise"]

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
