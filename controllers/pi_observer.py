"""Per-axis proportional (P) and proportional-integral (PI) observers, Park, Kim & Suk.

The Aero 2 model (eq. 3 of Fellag & Belhocine) is block-diagonal in A: per axis
``angle'' = a0 angle + a1 angle' + w + d`` with ``w = (B_lower u)_axis`` the acceleration
the two motors give the axis (rad/s^2) and ``d`` an unknown input-equivalent disturbance.
Only the angle is measured (encoders). Park, Kim & Suk's PI observer, eqs. (20)-(21)::

    xhat' = A xhat + B nu_cmd + Lp C (x - xhat) - B h                          (20)
    h'    = -Li C (x - xhat)                                                   (21)

is written per axis in acceleration units with ``dhat = -B h`` (so ``h = -B^-1 dhat``,
volts)::

    angle_hat'  = rate_hat + l1 (y - angle_hat)
    rate_hat'   = a0 angle_hat + a1 rate_hat + w + dhat + l2 (y - angle_hat)
    dhat'       = l3 (y - angle_hat)

The gains place the eigenvalues of ``A' - L' C'`` (eqs. 40-41) with
``A' = [[A, B], [0, 0]]`` and ``C' = [C 0]`` (per axis ``[[0, 1, 0], [a0, a1, 1], [0, 0, 0]]``,
``[1, 0, 0]``). The P observer is the same without the integral state (l3 = 0, order 2).

Pole sets (Park, Kim & Suk, Section IV.C): nominal (-1, -9, -10, -10), fast (-1, -15, -16, -16)
and very fast (-1, -21, -22, -22). Park, Kim & Suk's longitudinal observer has order 4 (three
states u, q, theta and one integral state) and measures the angle *and* the rate; the
repeated pole belongs to the rate channel ("accumulates the integral error through the
pitch rate error"). An Aero 2 axis has order 3 (angle, rate, integral) and measures
the angle only, so the repeated pole is dropped: nominal (-1, -9, -10), fast
(-1, -15, -16), very fast (-1, -21, -22) -- the slow integral pole and the two
proportional poles. The P observer of an axis uses the two proportional poles.

Discretisation: exact zero-order hold at the controller period (Van Loan), as the
Luenberger observer of the foundation.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from controllers import kernels
from controllers.discretize import zoh
from controllers.base import KernelBlock
from controllers.linear_model import LinearModel
from controllers.pole_placement import place_real_poles

__all__ = ["POLE_SETS", "axis_poles", "AxisObserver", "AxisObserverPair"]

POLE_SETS: dict[str, tuple[float, float, float]] = {
    "nominal": (-1.0, -9.0, -10.0),
    "fast": (-1.0, -15.0, -16.0),
    "very_fast": (-1.0, -21.0, -22.0),
}
"""Park, Kim & Suk's three sets, adapted to the per-axis order 3 of the Aero 2 (see module docstring)."""


def observer_design(a0: float, a1: float, poles: Sequence[float], *, integral: bool
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A (n x n), C (1 x n), L (n x 1)) of one axis's P (n = 2) or PI (n = 3) observer, eqs. (20)-(21):
    the axis angle'' = a0 angle + a1 angle' + w (+ the integral state's disturbance for PI), its
    angle measured, and L placing eig(A - L C) (eqs. 40-41) at ``poles`` (1/s)."""
    n = 3 if integral else 2
    if len(poles) != n:
        raise ValueError(f"expected {n} poles, got {len(poles)}")
    A = np.array([[0.0, 1.0, 0.0], [a0, a1, 1.0], [0.0, 0.0, 0.0]])[:n, :n]
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    L = place_real_poles(A.T, C.T, poles).T  # (n, 1)
    return A, C, L


def axis_poles(poles: str | Sequence[float], *, integral: bool) -> tuple[float, ...]:
    """The per-axis poles (1/s) of a named set or an explicit list (3 for PI, 2 for P).

    A named set gives the P observer its two proportional poles (the integral pole dropped).
    """
    if isinstance(poles, str):
        if poles not in POLE_SETS:
            raise ValueError(f"expected a pole set name, one of {sorted(POLE_SETS)}, got {poles!r}")
        p = POLE_SETS[poles]
        p = p if integral else p[1:]
    else:
        p = tuple(float(v) for v in poles)
    want = 3 if integral else 2
    if len(p) != want:
        raise ValueError(f"expected {want} observer poles per axis, got {len(p)}")
    if any(v >= 0 for v in p) or len(set(p)) != len(p):
        raise ValueError("observer poles must be negative and distinct (single measured output)")
    return p


class AxisObserver(KernelBlock):
    """One axis' P or PI observer (module docstring), exact ZOH at ``period``.

    :func:`controllers.kernels.axis_observer_step` on the block ``Ad (3x3, row-major; the P
    observer's 2x2 in its top left) bw ly | z``.

    Args:
        a0, a1: the axis row of ``A_lower`` (1/s^2, 1/s): angle'' = a0 angle + a1 angle' + ...
        poles: per-axis eigenvalues (1/s), see :func:`axis_poles`.
        integral: PI observer (order 3) or P observer (order 2).
        period: controller period, s.
    """

    def __init__(self, a0: float, a1: float, poles: Sequence[float], *, integral: bool, period: float) -> None:
        n = 3 if integral else 2
        A, C, L = observer_design(a0, a1, poles, integral=integral)
        self.L = L[:, 0]
        Bw = np.zeros((n, 1))
        Bw[1, 0] = 1.0
        Ad, BL = zoh(A - L @ C, np.hstack([Bw, L]), period)
        ad, bw, ly = np.zeros((3, 3)), np.zeros(3), np.zeros(3)
        ad[:n, :n], bw[:n], ly[:n] = Ad, BL[:, 0], BL[:, 1]
        self.n = n
        self.integral = integral
        self._own(np.concatenate([ad.ravel(), bw, ly]), (0.0, 0.0, 0.0))

    def reset(self, angle: float = 0.0, rate: float = 0.0) -> None:
        self.a[self.state_at:self.state_at + 3] = (angle, rate, 0.0)

    @property
    def z(self) -> list[float]:
        """The estimate (angle rad, rate rad/s[, dhat rad/s^2])."""
        return self.a[self.state_at:self.state_at + self.n].tolist()

    @property
    def discrete(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(Ad, bw, ly) of the exact discretisation: ``z <- Ad z + bw w + ly y``."""
        p, n = self.par_at, self.n
        return (self.a[p:p + 9].reshape(3, 3)[:n, :n].copy(), self.a[p + 9:p + 9 + n].copy(),
                self.a[p + 12:p + 12 + n].copy())

    @property
    def disturbance(self) -> float:
        """dhat, rad/s^2 (0 for the P observer)."""
        return float(self.a[self.state_at + 2]) if self.integral else 0.0

    def step(self, w: float, y: float) -> None:
        """Advance one period with the axis acceleration input w (rad/s^2) and measured angle y (rad)."""
        kernels.axis_observer_step(self.a, self.par_at, self.state_at, self.n, w, y)


class AxisObserverPair(KernelBlock):
    """P or PI observers on both axes fed with the voltages (V) through ``B_lower``.

    ``x`` is the estimate ``[pitch, yaw, pitch_rate, yaw_rate]``; ``dhat`` the integral
    states (rad/s^2); ``h_volts`` eq. (21)'s h in volts, ``-B_lower^-1 dhat``.
    :func:`controllers.kernels.axis_observers_step` and ``h_volts`` on the block
    ``(the two axes' parameters) B_lower B_lower^-1 | (the two axes' z)`` (the leading
    slots of the kernels' axis-frame layout).
    """

    def __init__(self, model: LinearModel, poles: str | Sequence[float], *, integral: bool,
                 period: float, x0: Sequence[float] = (0.0, 0.0, 0.0, 0.0)) -> None:
        al = model.axis_stiffness()
        p = axis_poles(poles, integral=integral)
        self.axes = (AxisObserver(float(al[0, 0]), float(al[0, 2]), p, integral=integral, period=period),
                     AxisObserver(float(al[1, 1]), float(al[1, 3]), p, integral=integral, period=period))
        self._x0 = tuple(float(v) for v in x0)
        if len(self._x0) != 4:
            raise ValueError("x0: expected 4 values")
        self.integral = integral
        bl = model.input_block
        self._own([*self.axes[0].params(), *self.axes[1].params(), *np.ravel(bl), *np.ravel(np.linalg.inv(bl))],
                  [0.0] * 6)
        self.bind(self.a, self.par_at, self.state_at)
        self.reset()

    def bind(self, a: np.ndarray, par_at: int, state_at: int) -> None:
        super().bind(a, par_at, state_at)
        for i, axis in enumerate(self.axes):
            axis.bind(a, par_at + kernels.AX_OBS + i * kernels.AX_OBS_STRIDE, state_at + 3 * i)

    def reset(self) -> None:
        x0 = self._x0
        self.axes[0].reset(x0[0], x0[2])
        self.axes[1].reset(x0[1], x0[3])

    @property
    def x(self) -> list[float]:
        p, q = self.axes[0].z, self.axes[1].z
        return [p[0], q[0], p[1], q[1]]

    @property
    def dhat(self) -> tuple[float, float]:
        return self.axes[0].disturbance, self.axes[1].disturbance

    def h_volts(self) -> tuple[float, float]:
        d0, d1 = self.dhat
        return kernels.h_volts(self.a, self.par_at + kernels.AX_BINV, d0, d1)

    def step(self, u0: float, u1: float, y0: float, y1: float) -> None:
        p = self.par_at
        kernels.axis_observers_step(self.a, p + kernels.AX_OBS, p + kernels.AX_B, self.state_at, self.axes[0].n,
                                    u0, u1, y0, y1)
