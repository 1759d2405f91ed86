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
of the law. This is ``mode = "full"``.

``mode = "decoupled"`` is the design of Fellag & Belhocine as written ("assuming decoupled system",
Sect. 3.2.1): each axis is its own double integrator with one motor, so only the diagonal
of ``B_lower`` is inverted and nothing is cancelled::

    Vp = a_pitch / (Dt Kpp / Jp),    Vy = a_yaw / (Dt Kyy / Jy)

The stiffness and damping of eq. (3) and the other rotor's cross-coupling are then left
in ``f`` of eqs. (12)-(13), for the integral state P (``x5 = P + f``) to reconstruct.
:func:`uncancelled_acceleration` is that f on the model.
"""

from __future__ import annotations

import numpy as np

from controllers import kernels
from controllers.linear_model import LinearModel

__all__ = ["VoltageMap", "VOLTAGE_MAPS", "uncancelled_acceleration"]

VOLTAGE_MAPS = ("full", "decoupled")


def _map_matrices(model: LinearModel, mode: str) -> tuple[np.ndarray, np.ndarray]:
    """(inverse input matrix, cancelled rows of A) of a map mode (module docstring)."""
    bl = model.input_block
    if mode == "full":
        if abs(np.linalg.det(bl)) < 1e-12:
            raise ValueError("the input block of B is singular: the rotors cannot be decoupled")
        return np.linalg.inv(bl), model.axis_stiffness()
    if mode == "decoupled":
        if abs(bl[0, 0]) < 1e-12 or abs(bl[1, 1]) < 1e-12:
            raise ValueError("a diagonal gain of B's input block is zero: an axis has no motor of its own")
        return np.diag([1.0 / bl[0, 0], 1.0 / bl[1, 1]]), np.zeros((2, 4))
    raise ValueError(f"voltage_map: expected one of {VOLTAGE_MAPS}, got {mode!r}")


def uncancelled_acceleration(model: LinearModel, mode: str, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """f of Fellag & Belhocine eqs. (12)-(13): the model's acceleration at state x (..., 4) under volts u
    (..., 2) minus what the map was asked for, ``A_lower x + B_lower u - a`` with ``a`` the
    acceleration the map turns into u; rad/s^2, shape (..., 2). Zero for ``full``."""
    inv, al = _map_matrices(model, mode)
    bl = model.input_block
    asked = np.asarray(u) @ np.linalg.inv(inv).T + np.asarray(x) @ al.T
    return np.asarray(x) @ model.axis_stiffness().T + np.asarray(u) @ bl.T - asked


class VoltageMap:
    """``u = B_lower^-1 (a - A_lower x)`` (``full``) or ``diag(B_lower)^-1 a`` (``decoupled``);
    see the module docstring.

    ``packed``: the inverse input matrix (V s^2/rad, row-major) then the 2x4 rows of A the
    map cancels, ``u = inverse (a - cancelled x)`` (the kernels' voltage-map block,
    :func:`controllers.kernels.volts`).
    """

    def __init__(self, model: LinearModel, mode: str = "full") -> None:
        inv, al = _map_matrices(model, mode)
        self.mode = mode
        self.packed = np.concatenate([inv.ravel(), np.asarray(al, dtype=float).ravel()])

    def volts(self, a0: float, a1: float, x) -> tuple[float, float]:
        """Voltages (V) that produce accelerations (a0, a1) rad/s^2 at estimated state x."""
        return kernels.volts(self.packed, 0, x[0], x[1], x[2], x[3], a0, a1)
