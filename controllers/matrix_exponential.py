"""The matrix exponential in numpy alone: scaling and squaring with a Padé approximant.

N. J. Higham, "The scaling and squaring method for the matrix exponential revisited",
SIAM J. Matrix Anal. Appl. 26(4), 2005, Algorithm 2.3: with the 1-norm of A at most
theta_m (Table 2.3), the [m/m] Padé approximant r_m(A) for the smallest such m of
3, 5, 7, 9; else r_13(A / 2^s) squared s times, s the least with ||A||_1 / 2^s <= theta_13.
``r_m = (V - U)^-1 (V + U)`` with U the odd and V the even part of the numerator. The
backward error is below the unit roundoff for every A (Higham's bound). Against a
40-digit reference, relative to the largest entry, the error stays within
8 ulps x max(1, ||A||_1) (tests/test_matrix_exponential.py; ``scipy.linalg.expm``, Al-Mohy
& Higham's 2009 refinement, is an ulp or two closer on small norms, further on large ones).
The twin's sampled models (a period of 1 ms) have small norms; their matrices agree with
scipy's to a few ulps. Importing this
module spares ``import scipy.linalg`` (0.1-0.3 s of a command's start).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["expm"]

_THETA = {3: 1.495585217958292e-2, 5: 2.539398330063230e-1, 7: 9.504178996162932e-1,
          9: 2.097847961257068e0, 13: 5.371920351148152e0}
"""Higham (2005), Table 2.3: the largest ||A||_1 for which r_m is accurate to the unit roundoff."""

_PADE = {
    3: (120.0, 60.0, 12.0, 1.0),
    5: (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0),
    7: (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0),
    9: (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0, 110880.0,
        3960.0, 90.0, 1.0),
    13: (64764752532480000.0, 32382376266240000.0, 7771770303897600.0, 1187353796428800.0,
         129060195264000.0, 10559470521600.0, 670442572800.0, 33522128640.0, 1323241920.0,
         40840800.0, 960960.0, 16380.0, 182.0, 1.0),
}
"""The coefficients b_0 ... b_m of the [m/m] Padé numerator of exp (Higham 2005, eq. 2.2)."""


def expm(A: np.ndarray) -> np.ndarray:
    """exp(A) of a real square matrix A (n x n)."""
    A = np.asarray(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1]:
        raise ValueError(f"expected a square matrix, got the shape {A.shape}")
    if not np.all(np.isfinite(A)):
        raise ValueError("array must not contain infs or NaNs")
    norm = float(np.abs(A).sum(axis=0).max()) if A.size else 0.0
    for m in (3, 5, 7, 9):
        if norm <= _THETA[m]:
            return _pade(A, m)
    s = max(0, math.ceil(math.log2(norm / _THETA[13])))
    E = _pade(A / 2.0 ** s, 13)
    for _ in range(s):
        E = E @ E
    return E


def _pade(A: np.ndarray, m: int) -> np.ndarray:
    """r_m(A), the [m/m] Padé approximant of exp(A)."""
    b = _PADE[m]
    ident = np.eye(A.shape[0])
    A2 = A @ A
    if m < 13:
        powers = [ident, A2]
        while len(powers) <= m // 2:
            powers.append(powers[-1] @ A2)
        U = A @ sum(b[2 * k + 1] * powers[k] for k in range(len(powers)))
        V = sum(b[2 * k] * powers[k] for k in range(len(powers)))
    else:
        A4 = A2 @ A2
        A6 = A4 @ A2
        U = A @ (A6 @ (b[13] * A6 + b[11] * A4 + b[9] * A2) + b[7] * A6 + b[5] * A4 + b[3] * A2 + b[1] * ident)
        V = A6 @ (b[12] * A6 + b[10] * A4 + b[8] * A2) + b[6] * A6 + b[4] * A4 + b[2] * A2 + b[0] * ident
    return np.linalg.solve(V - U, V + U)
