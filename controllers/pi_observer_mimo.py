"""The proportional-integral observer of Park, Kim & Suk (2025) on a multi-output axis model.

For an axis model ``x' = A x + B nu`` (one input) with the outputs ``y = C x`` (the paper:
``x = [u, q, theta]``, ``y = [q, theta]``, the onboard estimate's rate and angle)::

    xhat' = A xhat + B nu_cmd + Lp (y - C xhat) - B h                  (20)
    h'    = -Li (y - C xhat)                                           (21)

``h`` (input units) is the integral of the output error: it settles at minus a constant
input-equivalent disturbance, which eq. (42)'s ``+ h`` cancels. The gains place the
eigenvalues of ``A' - L' C'`` with ``A' = [[A, B], [0, 0]]``, ``C' = [C, 0]``,
``L' = [Lp; Li]`` (eqs. 40-41); with two outputs a pole may repeat (the paper's sets
(-1, -9, -10, -10), (-1, -15, -16, -16), (-1, -21, -22, -22)). The P observer is the
same without h (``integral=False``: a set without its slow integral pole). A model with
fewer states than a set's poles (the roll axis ``[p, phi]``: the lateral velocity does not
reach the measured outputs, eqs. 14-16) drops the repeated pole (:func:`set_poles`).

Discretisation: exact zero-order hold of the observer's own linear system (inputs
``nu_cmd`` and ``y``) at the controller period. One step is the plain function
:func:`observer_step` over a flat array (numba-compatible; the compiled MAV flight runs it).

The Aero 2's per-axis observers (:mod:`controllers.pi_observer`) measure the angle only;
this one is the paper's own structure.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from controllers.pole_placement import place_real_poles

__all__ = ["PAPER_POLE_SETS", "set_poles", "observer_gains", "observer_step", "MimoObserver"]

PAPER_POLE_SETS: dict[str, tuple[float, float, float, float]] = {
    "nominal": (-1.0, -9.0, -10.0, -10.0),
    "fast": (-1.0, -15.0, -16.0, -16.0),
    "very_fast": (-1.0, -21.0, -22.0, -22.0),
}
"""The paper's three sets (Section IV.C), 1/s."""


def set_poles(name: str, n: int, *, integral: bool) -> tuple[float, ...]:
    """The poles of the named set for an observer of ``n`` model states (module docstring)."""
    if name not in PAPER_POLE_SETS:
        raise ValueError(f"poles: expected one of {sorted(PAPER_POLE_SETS)}, got {name!r}")
    poles = list(PAPER_POLE_SETS[name])
    if len(poles) > n + 1:                      # drop the repeated copy
        poles.pop()
    poles = poles if integral else poles[1:]
    want = n + 1 if integral else n
    if len(poles) != want:
        raise ValueError(f"poles: the set {name!r} has no {want} poles for an observer of {n} states")
    return tuple(poles)


def observer_gains(A: np.ndarray, B: np.ndarray, C: np.ndarray, poles: Sequence[float], *,
                   integral: bool) -> tuple[np.ndarray, np.ndarray]:
    """(Lp (n x l), Li (1 x l)) placing eig(A' - L'C') (eqs. 40-41) at ``poles`` (n + 1 for
    the PI observer, n for the P observer; Li = 0 then)."""
    n, l = A.shape[0], C.shape[0]
    p = np.asarray(poles, dtype=float)
    if integral:
        Ap = np.block([[A, B], [np.zeros((1, n + 1))]])
        Cp = np.hstack([C, np.zeros((l, 1))])
        if p.size != n + 1:
            raise ValueError(f"expected {n + 1} poles for the PI observer, got {p.size}")
        L = place_real_poles(Ap.T, Cp.T, p).T
        return L[:n], L[n:]
    if p.size != n:
        raise ValueError(f"expected {n} poles for the P observer, got {p.size}")
    return place_real_poles(A.T, C.T, p).T, np.zeros((1, l))


def observer_step(a, fd: int, gd: int, z: int, k: int, nu_cmd: float, y0: float, y1: float) -> None:
    """``z <- Fd z + Gd [nu_cmd, y0, y1]`` in place on ``a``: ``Fd`` (k x k) at ``a[fd:]`` and
    ``Gd`` (k x 3) at ``a[gd:]`` row-major, the state (k values) at ``a[z:]`` and k scratch values after it."""
    for i in range(k):
        acc = 0.0
        for j in range(k):
            acc += a[fd + i * k + j] * a[z + j]
        g = gd + 3 * i
        a[z + k + i] = acc + (a[g] * nu_cmd + a[g + 1] * y0 + a[g + 2] * y1)
    for i in range(k):
        a[z + i] = a[z + k + i]


class MimoObserver:
    """Eqs. (20)-(21) (module docstring) at the period ``period`` s.

    Args:
        A (n x n), B (n x 1), C (l x n): the nominal axis model.
        poles: a name of :data:`PAPER_POLE_SETS` or n + 1 (PI) / n (P) values, 1/s.
        integral: PI (True) or P observer.
        period: controller period, s.
    """

    def __init__(self, A: np.ndarray, B: np.ndarray, C: np.ndarray, poles: str | Sequence[float], *,
                 integral: bool, period: float) -> None:
        A, B, C = (np.asarray(M, dtype=float) for M in (A, B, C))
        if isinstance(poles, str):
            poles = set_poles(poles, A.shape[0], integral=integral)
        self.Lp, self.Li = observer_gains(A, B, C, poles, integral=integral)
        n, l = A.shape[0], C.shape[0]
        self.n, self.integral = n, integral
        k = n + 1                                      # observer state [xhat, h]
        F = np.zeros((k, k))                           # continuous observer: z' = F z + G [nu; y]
        F[:n, :n] = A - self.Lp @ C
        F[:n, n:] = -B
        F[n:, :n] = self.Li @ C
        G = np.zeros((k, 1 + l))
        G[:n, :1] = B
        G[:n, 1:] = self.Lp
        G[n:, 1:] = -self.Li
        M = np.zeros((k + 1 + l, k + 1 + l))
        M[:k, :k], M[:k, k:] = F, G
        if l != 2:
            raise ValueError(f"the observer takes two outputs (rate, angle), got {l}")
        from scipy.linalg import expm  # here: importing the module loads no scipy

        E = expm(M * period)
        self.Fd, self.Gd = E[:k, :k], E[:k, k:]
        self.k = k
        self.packed = np.concatenate([self.Fd.ravel(), self.Gd.ravel()])
        """Fd then Gd, row-major: the parameters of :func:`observer_step`."""
        self.a = np.concatenate([self.packed, np.zeros(2 * k)])

    @property
    def z(self) -> np.ndarray:
        """The observer state [xhat, h] (a view)."""
        return self.a[self.packed.size:self.packed.size + self.k]

    def reset(self, xhat: Sequence[float] | None = None) -> None:
        self.z[:] = 0.0
        if xhat is not None:
            self.z[:self.n] = xhat

    @property
    def xhat(self) -> np.ndarray:
        return self.z[:self.n]

    @property
    def h(self) -> float:
        """Eq. (21)'s h, input units (0 for the P observer)."""
        return float(self.z[self.n])

    def step(self, nu_cmd: float, y: Sequence[float]) -> None:
        """Advance one period with the command ``nu_cmd`` and the outputs ``y`` (rate, angle)."""
        k = self.k
        observer_step(self.a, 0, k * k, self.packed.size, k, float(nu_cmd), float(y[0]), float(y[1]))
