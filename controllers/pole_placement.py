"""Robust pole placement for real poles, in numpy alone.

``place_real_poles(A, B, poles)`` returns K with ``eig(A - B K) = poles``. The observers use
it on the dual pair: ``L = place_real_poles(A.T, C.T, poles).T`` gives ``eig(A - L C) = poles``.

The algorithm is Tits & Yang's (A. L. Tits and Y. Yang, "Globally convergent algorithms for
robust pole assignment by state feedback", IEEE Trans. Automatic Control 41(10), 1996),
with Kautsky, Nichols & Van Dooren's update for a lone pole (J. Kautsky, N. K. Nichols and
P. Van Dooren, "Robust pole assignment in linear state feedback", Int. J. Control 41(5),
1985), step for step as ``scipy.signal.place_poles`` (method ``"YT"``, the default)
implements it for real poles:

1. ``B = [U0 U1] [Z; 0]`` (QR), rank r;
2. for each pole p_j, an orthonormal basis S_j of the kernel of ``U1^T (A - p_j I)``, and the
   first eigenvector guess x_j, the normalised sum of S_j's columns;
3. with r > 1, Tits & Yang's sweeps: the pair (x_i, x_j) is replaced by the pair in
   span(S_i) x span(S_j) that maximises ``|det X|`` given the other columns (section 6.1),
   until ``|det X|`` changes by less than ``rtol`` relatively (at most ``maxiter`` sweeps);
4. ``M = X diag(p) X^-1`` and ``K = -Z^-1 U0^T (M - A)``.

A square B of full rank has the one answer ``K = B^+ (A - diag(p))``. Only real poles:
the observers of the twin place real ones. The same LAPACK steps as scipy (QR, SVD, LU
solve) run in the same order, so the gains equal scipy's (tests/test_pole_placement.py);
what this module spares is ``import scipy.signal`` (about a second: the package imports
``scipy.stats`` and parses docstrings).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence

import numpy as np

__all__ = ["place_real_poles"]


def place_real_poles(A: np.ndarray, B: np.ndarray, poles: Sequence[float], *,
                     rtol: float = 1e-3, maxiter: int = 30) -> np.ndarray:
    """K (m x n) such that ``eig(A - B K)`` are the real ``poles`` (n values, any sign).

    Args:
        A: state matrix, n x n.
        B: input matrix, n x m.
        poles: n real eigenvalues; a value may repeat at most rank(B) times.
        rtol: relative change of ``|det X|`` that ends the sweeps.
        maxiter: most sweeps.

    Raises:
        ValueError: shapes that do not match, a pole repeated more than rank(B) times, or
            poles that cannot be placed (an uncontrollable pair).
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    poles = np.sort(np.asarray(poles, dtype=float))
    n = A.shape[0]
    if A.ndim != 2 or A.shape != (n, n) or B.ndim != 2 or B.shape[0] != n:
        raise ValueError(f"expected A (n x n) and B (n x m), got {A.shape} and {B.shape}")
    if poles.shape != (n,):
        raise ValueError(f"expected {n} poles, got {poles.size}")
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B)) and np.all(np.isfinite(poles))):
        raise ValueError("array must not contain infs or NaNs")
    rank = np.linalg.matrix_rank(B)
    if any(np.sum(p == poles) > rank for p in poles):
        raise ValueError("at least one of the requested pole is repeated more than rank(B) times")
    u, z = np.linalg.qr(B, mode="complete")
    u0, u1, z = u[:, :rank], u[:, rank:], z[:rank, :]
    if rank == n:
        return np.real(-np.linalg.lstsq(B, np.diag(poles) - A, rcond=-1)[0])
    kernels, columns = [], []
    for p in poles:
        pole_space = np.dot(u1.T, A - p * np.eye(n)).T
        q, _ = np.linalg.qr(pole_space, mode="complete")
        kernel = q[:, pole_space.shape[1]:]
        x = np.sum(kernel, axis=1)[:, np.newaxis]
        kernels.append(kernel)
        columns.append(x / np.linalg.norm(x))
    X = np.hstack(columns)
    if rank > 1:
        _tits_yang_sweeps(kernels, X, maxiter, rtol)
    X = X.astype(complex)  # scipy solves in complex arithmetic (its complex pairs): the same rounding
    try:
        M = np.linalg.solve(X.T, np.dot(np.diag(poles), X.T)).T
        K = np.linalg.solve(z, np.dot(u0.T, M - A))
    except np.linalg.LinAlgError as err:
        raise ValueError("The poles you've chosen can't be placed. Check the controllability matrix "
                         "and try another set of poles") from err
    return np.real(-K)


def _update_order(n: int) -> np.ndarray:
    """The (i, j) column pairs of one Tits & Yang sweep over n real poles (0-based), in the
    order of their IEEE paper (p. 1442); (0, 0) is a lone-pole update."""
    half = n // 2
    first, second = [n], [1]
    r_p = np.arange(1, half + n % 2)
    first.extend(2 * r_p)
    second.extend(2 * r_p + 1)
    r_p = np.arange(1, half + 1)
    first.extend(2 * r_p - 1)
    second.extend(2 * r_p)
    lone = half == 0
    if lone:
        first.append(1)
        second.append(1)
    for j in np.arange(2, half + n % 2):
        for i in range(1, half + 1):
            first.append(i)
            second.append(i + j)
    if lone:
        first.append(1)
        second.append(1)
    for j in np.arange(2, half + n % 2):
        for i in range(half + 1, n + 1):
            first.append(i)
            second.append(i + j if i + j <= n else i + j - n)
    if lone:
        first.append(1)
        second.append(1)
    for i in range(1, half + 1):
        first.append(i)
        second.append(i + half)
    if lone:
        first.append(1)
        second.append(1)
    return np.array([first, second]).T - 1


def _tits_yang_sweeps(kernels: list[np.ndarray], X: np.ndarray, maxiter: int, rtol: float) -> None:
    """Tits & Yang's sweeps on the eigenvector guesses X (columns, in place)."""
    order = _update_order(X.shape[1])
    floor = np.sqrt(np.spacing(1))
    stop, tries, change = False, 0, 0.0
    while tries < maxiter and not stop:
        det_before = np.abs(np.linalg.det(X))
        for i, j in order:
            if i == j:
                _lone_pole_update(kernels, X, i)
            else:
                q, _ = np.linalg.qr(np.delete(X, (i, j), axis=1), mode="complete")
                _pair_update(kernels, q, X, i, j)
        det_after = np.max((floor, np.abs(np.linalg.det(X))))
        change = np.abs((det_after - det_before) / det_after)
        stop = change < rtol and det_after > floor
        tries += 1
    if not stop and rtol > 0:
        warnings.warn("Convergence was not reached after maxiter iterations.\n"
                      f"You asked for a tolerance of {rtol}, we got {change}.", stacklevel=3)


def _lone_pole_update(kernels: list[np.ndarray], X: np.ndarray, j: int) -> None:
    """Kautsky, Nichols & Van Dooren's update of column j: the projection on span(S_j) of the
    direction orthogonal to the other columns."""
    q, _ = np.linalg.qr(np.delete(X, j, axis=1), mode="complete")
    y = np.dot(np.dot(kernels[j], kernels[j].T), q[:, -1])
    if not np.allclose(y, 0):
        X[:, j] = y / np.linalg.norm(y)


def _pair_update(kernels: list[np.ndarray], q: np.ndarray, X: np.ndarray, i: int, j: int) -> None:
    """Tits & Yang's update of the real pair (i, j), section 6.1 (p. 19), formulas of 6.2 (p. 20);
    ``q`` is the full QR basis of the other columns (its last two columns span their complement)."""
    u = q[:, -2, np.newaxis]
    v = q[:, -1, np.newaxis]
    m = np.dot(np.dot(kernels[i].T, np.dot(u, v.T) - np.dot(v, u.T)), kernels[j])
    um, sm, vm = np.linalg.svd(m)
    mu1, mu2 = um.T[:2, :, np.newaxis]
    nu1, nu2 = vm[:2, :, np.newaxis]
    pair = np.vstack((X[:, i, np.newaxis], X[:, j, np.newaxis]))
    if not np.allclose(sm[0], sm[1]):
        basis = np.vstack((np.dot(kernels[i], mu1), np.dot(kernels[j], nu1)))
    else:
        blocks = np.vstack((np.hstack((kernels[i], np.zeros(kernels[i].shape))),
                            np.hstack((np.zeros(kernels[j].shape), kernels[j]))))
        basis = np.dot(blocks, np.vstack((np.hstack((mu1, mu2)), np.hstack((nu1, nu2)))))
    new = np.dot(np.dot(basis, basis.T), pair)
    n = X.shape[0]
    if not np.allclose(new, 0):
        new = np.sqrt(2) * new / np.linalg.norm(new)
        X[:, i], X[:, j] = new[:n, 0], new[n:, 0]
    else:
        X[:, i], X[:, j] = basis[:n, 0], basis[n:, 0]
