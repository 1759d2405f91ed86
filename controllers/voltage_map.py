"""From desired angular accelerations to motor voltages (inverse of eq. 3's input block).

Eq. (3) per axis reads ``x'' = A_lower x + B_lower u`` with ``B_lower`` the 2x2 block
``[[Dt Kpp/Jp, Dt Kpy/Jp], [Dt Kyp/Jy, Dt Kyy/Jy]]`` (rad/s^2 per V). A law that wants the
accelerations ``a = [theta'', psi'']`` gets them, on the model, from

    u = B_lower^-1 (a - A_lower xhat)

i.e. the known stiffness and damping terms of A are cancelled with the *estimated*
state and the cross-coupling of the two rotors is decoupled exactly at theta = 0. The
determinant ``Dt^2 (Kpp Kyy - Kpy Kyp) / (Jp Jy)`` is positive for Table 1, so the
inverse exists. This is the design choice of the twin (the paper leaves the mapping
implicit); the cos(theta) couplings the linear model drops are left to the robustness
of the law.
"""

from __future__ import annotations

import numpy as np

from controllers import kernels
from controllers.linear_model import LinearModel

__all__ = ["VoltageMap"]


class VoltageMap:
    """``u = B_lower^-1 (a - A_lower x)``; see the module docstring.

    ``packed``: ``B_lower^-1`` (row-major) then ``A_lower`` (the kernels' voltage-map block,
    :func:`controllers.kernels.volts`).
    """

    def __init__(self, model: LinearModel) -> None:
        bl = model.input_block
        if abs(np.linalg.det(bl)) < 1e-12:
            raise ValueError("the input block of B is singular: the rotors cannot be decoupled")
        self.packed = np.concatenate([np.linalg.inv(bl).ravel(), np.asarray(model.axis_stiffness()).ravel()])

    def volts(self, a0: float, a1: float, x) -> tuple[float, float]:
        """Voltages (V) that produce accelerations (a0, a1) rad/s^2 at estimated state x."""
        return kernels.volts(self.packed, 0, x[0], x[1], x[2], x[3], a0, a1)
