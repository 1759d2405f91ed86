"""Exact zero-order-hold discretisation, the one every sampled model of the twin uses.

For x' = A x + B u with u held over a period T (s),

    x[k+1] = Ad x[k] + Bd u[k],   [[Ad, Bd], [0, I]] = expm([[A, B], [0, 0]] T)

(Franklin, Powell & Workman, *Digital Control of Dynamic Systems*, sec. 4.3.3): the observers
of controllers/luenberger.py and controllers/pi_observer.py (B holding their input and output
injection columns side by side) and the servo of twin/plant/actuator.py.
"""

from __future__ import annotations

import numpy as np

from controllers.matrix_exponential import expm

__all__ = ["zoh"]


def zoh(A: np.ndarray, B: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """(Ad (n x n), Bd (n x m)) of x' = A x + B u sampled every ``period`` s with u held."""
    A = np.atleast_2d(np.asarray(A, dtype=float))
    B = np.asarray(B, dtype=float).reshape(A.shape[0], -1)
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    E = expm(M * period)
    return E[:n, :n], E[:n, n:]
