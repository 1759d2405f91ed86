"""Luenberger state observer, Fellag & Belhocine (2024) eqs. (5)-(7).

Continuous law (6): ``xhat' = A xhat + B u + L (y - C xhat)``, error dynamics (7):
``e' = (A - L C) e``. L places the eigenvalues of ``A - L C`` at the given poles
(Tits & Yang's robust placement on the dual pair (A^T, C^T), :mod:`controllers.pole_placement`).

Discretisation: the observer is run at the controller period T. Between ticks the
input u and the measurement y are held constant (zero-order hold, as the sampled
controller sees them), so the observer ODE ``xhat' = (A - L C) xhat + [B L] [u; y]`` is
integrated *exactly* over one period with the matrix exponential of the augmented
matrix ``[[A - LC, [B L]], [0, 0]] T`` (Van Loan): ``xhat[k+1] = Ad xhat[k] + Bd u[k] + Ld y[k]``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from controllers import kernels
from controllers.base import KernelBlock
from controllers.discretize import zoh
from controllers.linear_model import LinearModel
from controllers.pole_placement import place_real_poles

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
    return place_real_poles(model.A.T, model.C.T, poles).T


def discretize_observer(model: LinearModel, L: np.ndarray, period: float):
    """Exact ZOH discretisation of the observer (see module docstring): (Ad, Bd, Ld)."""
    m = model.B.shape[1]
    Ad, BL = zoh(model.A - L @ model.C, np.hstack([model.B, L]), period)
    return Ad, BL[:, :m], BL[:, m:]


class LuenbergerObserver(KernelBlock):
    """Sampled Luenberger observer, eqs. (5)-(7), exact at the controller period.

    :func:`controllers.kernels.luenberger_step` on the block ``Ad (4x4) Bd Ld (4x2), row-major | xhat``.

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
        if len(x0) != 4:
            raise ValueError("x0: expected 4 values")
        self._own(np.concatenate([Ad.ravel(), Bd.ravel(), Ld.ravel()]), x0)

    @property
    def x(self) -> list[float]:
        """The estimate [theta, psi, theta', psi'] (rad, rad/s)."""
        return self.a[self.state_at:self.state_at + 4].tolist()

    def step(self, u0: float, u1: float, y0: float, y1: float) -> None:
        """Advance one period: x <- Ad x + Bd u + Ld y (u applied volts, y measured rad)."""
        p = self.par_at
        kernels.luenberger_step(self.a, p, p + 16, p + 24, self.state_at, u0, u1, y0, y1)
