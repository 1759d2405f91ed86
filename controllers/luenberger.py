"""Luenberger state observer, Fellag & Belhocine (2024) eqs. (5)-(7).

Continuous law (6): ``xhat' = A xhat + B u + L (y - C xhat)``, error dynamics (7):
``e' = (A - L C) e``. L places the eigenvalues of ``A - L C`` at the given poles
(``scipy.signal.place_poles`` on the dual pair (A^T, C^T)).

Discretisation: the observer is run at the controller period T. Between ticks the
input u and the measurement y are held constant (zero-order hold, as the sampled
controller sees them), so the observer ODE ``xhat' = (A - L C) xhat + [B L] [u; y]`` is
integrated *exactly* over one period with the matrix exponential of the augmented
matrix ``[[A - LC, [B L]], [0, 0]] T`` (Van Loan): ``xhat[k+1] = Ad xhat[k] + Bd u[k] + Ld y[k]``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.linalg import expm
from scipy.signal import place_poles

from controllers.linear_model import LinearModel

__all__ = ["LuenbergerObserver", "observer_gain", "discretize_observer"]


def observer_gain(model: LinearModel, poles: Sequence[float]) -> np.ndarray:
    """L (4x2) such that eig(A - L C) = poles (1/s, negative reals).

    With two outputs the same pole may appear at most twice (the rank of C).
    """
    poles = np.asarray(poles, dtype=float)
    if poles.shape != (model.A.shape[0],):
        raise ValueError(f"expected {model.A.shape[0]} observer poles, got {poles.shape[0]}")
    if np.any(poles >= 0):
        raise ValueError("observer poles must be negative (stable)")
    return place_poles(model.A.T, model.C.T, poles).gain_matrix.T


def discretize_observer(model: LinearModel, L: np.ndarray, period: float):
    """Exact ZOH discretisation of the observer (see module docstring): (Ad, Bd, Ld)."""
    n, m = model.B.shape
    p = model.C.shape[0]
    M = np.zeros((n + m + p, n + m + p))
    M[:n, :n] = model.A - L @ model.C
    M[:n, n:n + m] = model.B
    M[:n, n + m:] = L
    E = expm(M * period)
    return E[:n, :n], E[:n, n:n + m], E[:n, n + m:]


class LuenbergerObserver:
    """Sampled Luenberger observer, eqs. (5)-(7), exact at the controller period.

    Args:
        model: the linear plant (eq. 4) the observer copies.
        poles: four eigenvalues of A - L C, 1/s.
        period: controller period T, s.
        x0: initial estimate [theta, psi, theta', psi'] (eq. 5), default zero.
    """

    def __init__(self, model: LinearModel, poles: Sequence[float], period: float,
                 x0: Sequence[float] = (0.0, 0.0, 0.0, 0.0)) -> None:
        self.L = observer_gain(model, poles)
        Ad, Bd, Ld = discretize_observer(model, self.L, period)
        self.Ad, self.Bd, self.Ld = Ad, Bd, Ld
        # Plain nested tuples: scalar arithmetic beats 4x4 numpy calls at 1 kHz.
        self._ad = tuple(tuple(float(v) for v in row) for row in Ad)
        self._bd = tuple(tuple(float(v) for v in row) for row in Bd)
        self._ld = tuple(tuple(float(v) for v in row) for row in Ld)
        self._x0 = tuple(float(v) for v in x0)
        if len(self._x0) != 4:
            raise ValueError("x0: expected 4 values")
        self.x = list(self._x0)

    def reset(self) -> None:
        self.x = list(self._x0)

    def step(self, u0: float, u1: float, y0: float, y1: float) -> None:
        """Advance one period: x <- Ad x + Bd u + Ld y (u applied volts, y measured rad)."""
        x0, x1, x2, x3 = self.x
        a0, a1, a2, a3 = self._ad
        b0, b1, b2, b3 = self._bd
        c0, c1, c2, c3 = self._ld
        self.x = [
            a0[0] * x0 + a0[1] * x1 + a0[2] * x2 + a0[3] * x3 + b0[0] * u0 + b0[1] * u1 + c0[0] * y0 + c0[1] * y1,
            a1[0] * x0 + a1[1] * x1 + a1[2] * x2 + a1[3] * x3 + b1[0] * u0 + b1[1] * u1 + c1[0] * y0 + c1[1] * y1,
            a2[0] * x0 + a2[1] * x1 + a2[2] * x2 + a2[3] * x3 + b2[0] * u0 + b2[1] * u1 + c2[0] * y0 + c2[1] * y1,
            a3[0] * x0 + a3[1] * x1 + a3[2] * x2 + a3[3] * x3 + b3[0] * u0 + b3[1] * u1 + c3[0] * y0 + c3[1] * y1,
        ]
