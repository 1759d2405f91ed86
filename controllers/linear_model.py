"""The linear Aero 2 model of Fellag & Belhocine (2024), eqs. (1)-(4).

State ``x = [theta, psi, theta_dot, psi_dot]`` (rad, rad, rad/s, rad/s), input
``u = [Vp, Vy]`` (front/pitch and back/yaw motor voltages, V), output
``y = [theta, psi]`` (rad)::

    Jp theta'' + Dp theta' + Ksp theta = Dt (Kpp Vp + Kpy Vy)      (1)-(2)
    Jy psi''   + Dy psi'               = Dt (Kyp Vp + Kyy Vy)

Imports no MuJoCo: every control law can be unit-tested on these matrices.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["LinearModel", "aero2_linear_model"]


@dataclass(frozen=True)
class LinearModel:
    """Continuous-time ``x' = A x + B u``, ``y = C x`` (eq. 4).

    Attributes:
        A: (4, 4) state matrix, 1/s and 1/s^2.
        B: (4, 2) input matrix, rad/(s^2 V) in its lower block.
        C: (2, 4) output matrix (the two encoders).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    @property
    def input_block(self) -> np.ndarray:
        """Lower 2x2 block of B: angular accelerations (rad/s^2) per volt."""
        return self.B[2:, :]

    def axis_stiffness(self) -> np.ndarray:
        """Per-axis known acceleration terms ``A[2:, :]`` (the rows cancelled by the laws)."""
        return self.A[2:, :]


def aero2_linear_model(
    *, Jp: float, Jy: float, Dp: float, Dy: float, Ksp: float,
    Kpp: float, Kpy: float, Kyp: float, Kyy: float, Dt: float,
) -> LinearModel:
    """Eq. (3)-(4) matrices from Table 1 style parameters (SI units)."""
    A = np.array([
        [0.0, 0.0, 1.0, 0.0],
        [0.0, 0.0, 0.0, 1.0],
        [-Ksp / Jp, 0.0, -Dp / Jp, 0.0],
        [0.0, 0.0, 0.0, -Dy / Jy],
    ])
    B = np.array([
        [0.0, 0.0],
        [0.0, 0.0],
        [Dt * Kpp / Jp, Dt * Kpy / Jp],
        [Dt * Kyp / Jy, Dt * Kyy / Jy],
    ])
    C = np.hstack([np.eye(2), np.zeros((2, 2))])
    return LinearModel(A=A, B=B, C=C)
