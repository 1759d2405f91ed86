"""Encoder model: quantized pitch/yaw angles with optional seeded Gaussian noise.

The controller sees only these measurements; true angles and rates are logged beside
them. Default resolutions are those of the vendor's Python API for the Aero 2:
2880 counts/rev on pitch and 4096 counts/rev on yaw.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["EncoderSpec", "Encoders", "PITCH_COUNTS_PER_REV", "YAW_COUNTS_PER_REV"]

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
