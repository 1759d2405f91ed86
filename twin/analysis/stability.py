"""Stability of the sliding motion against actuator bandwidth, Park, Kim & Suk eqs. (17)-(39).

Each Aero 2 axis, seen through the voltage map (which inverts B's input block, so both
motors' common lag acts on the axis' commanded acceleration), is Park, Kim & Suk's regular-form
plant (17)-(19) with n = 2, m = 1 and an actuator (18) in front of it::

    x = [angle, rate],  A = [[0, 1], [a0, a1]],  B = [0, 1]^T,  C = [1, 0]     (17), (19)
    z' = Az z + Bz nu_cmd,  nu = Cz z,  G_z(p) = Cz (pI - Az)^-1 Bz              (18)

(a0 = -Ksp/Jp, a1 = -Dp/Jp for pitch; a0 = 0, a1 = -Dy/Jy for yaw; nu in rad/s^2). The
observer is the P or PI observer of controllers/pi_observer.py (eqs. 20-21, poles by
eqs. 40-41), the manifold ``s_hat = F x_hat`` with ``F = [lam, 1]`` (26). With the
estimation error ``xi = [x_tilde, h]`` (22)-(24)::

    G_xi(p) = C_xi (pI - A_xi)^-1 B_xi                                          (25)
    W_o(p)  = F B + F Lp C G_xi(p) (G_z(p) - I)                                  (29)
    A*(p)   = [[A11 - A12 F1, [A12 [F1 I], 0]], [-N(p) E_x, A_xi - N(p) E_xi]]   (37)
    N(p)    = B_xi (G_z(p) - I) W_o^-1(p)                                        (38)

with E_x, E_xi of eqs. (34)-(35). The sliding motion is stable when W_o is minimum phase
(condition i) and the roots of det(pI - A*(p)) = 0 (39) lie in the left half-plane (ii).
A*(p) differs from a constant matrix by the rank-one term [0; B_xi] g(p) [E_x E_xi] with
g = (G_z - 1) / W_o, so (matrix determinant lemma) the roots of (39) are those of the
polynomial::

    det(pI - A0) * num(W_o) + (num(G_z) - den(G_z)) den(G_xi) q(p)

where q / det(pI - A0) = [E_x E_xi] (pI - A0)^-1 [0; B_xi]. With an ideal actuator
(G_z = 1) it reduces to the separation principle: -lam and the observer poles.

Cross-check (:func:`zero_dynamics`): the sliding motion s_hat = 0 is the zero dynamics of
the closed path nu_cmd -> s_hat of the whole system (plant, actuator, observer); its
invariant zeros are the roots of (39) less the copies of the observer's and actuator's
own poles that (39) carries (both formulations cross zero at the same bandwidth).

:func:`boundary_layer_poles` is the linear closed loop of the twin's barrier law in its
sliding phase: ``M(s) sign(s) = Mscale s / (eps - |s|) ~ (Mscale/eps) s`` near the
surface, a finite gain k = Mscale/eps on s_hat instead of ideal sliding (k -> infinity).

Units: rad, s, rad/s (bandwidths); degrees never appear here.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.linalg import eigvals
from scipy.optimize import brentq
from scipy.signal import ss2tf

from controllers.pi_observer import observer_design

__all__ = ["AxisModel", "axis_models", "actuator_ss", "ACTUATORS", "observer_gains", "SlidingAnalysis",
           "analyze", "critical_bandwidth", "zero_dynamics", "boundary_layer_poles"]

ACTUATORS = ("first_order", "second_order", "seed001_stage")

SEED001_STAGE = {"delay": 0.028, "notch": {"frequency_hz": 12.5, "q": 1.0},
                 "second_order": {"omega_n": 50.54, "zeta": 0.5}}
"""The unmodeled stage of scenarios/self_excitation.yaml (Park, Kim & Suk's motor delay, flapping
notch and servo), in front of the motor lag whose bandwidth ``seed001_stage`` sweeps."""


def _pade(delay: float, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """(num, den) of the (n, n) Pade approximant of exp(-delay p)."""
    from math import factorial

    c = [factorial(2 * n - k) * factorial(n) / (factorial(2 * n) * factorial(k) * factorial(n - k)) * delay ** k
         for k in range(n + 1)]
    num = np.array([c[k] * (-1) ** k for k in range(n, -1, -1)])
    return num, np.array(c[::-1])


@dataclass(frozen=True)
class AxisModel:
    """One axis in regular form: angle'' = a0 angle + a1 angle' + nu (nu in rad/s^2)."""

    name: str
    a0: float   # 1/s^2
    a1: float   # 1/s

    @property
    def A(self) -> np.ndarray:
        return np.array([[0.0, 1.0], [self.a0, self.a1]])

    B = np.array([[0.0], [1.0]])
    C = np.array([[1.0, 0.0]])


def axis_models(model) -> tuple[AxisModel, AxisModel]:
    """(pitch, yaw) of a :class:`controllers.linear_model.LinearModel` (A is block-diagonal per axis)."""
    al = model.axis_stiffness()
    return AxisModel("pitch", float(al[0, 0]), float(al[0, 2])), AxisModel("yaw", float(al[1, 1]), float(al[1, 3]))


def actuator_ss(kind: str, bandwidth_rad_s: float, zeta: float = 0.5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Az, Bz, Cz) of eq. (18), unit DC gain: ``first_order`` w/(p + w) (the Aero 2 motor,
    w = 1/tau_m), ``second_order`` w^2/(p^2 + 2 zeta w p + w^2) (Park, Kim & Suk's servo), or
    ``seed001_stage``: the motor w/(p + w) behind :data:`SEED001_STAGE` (servo, notch
    (p^2 + w0^2)/(p^2 + (w0/q) p + w0^2), and the delay as its (3, 3) Pade approximant)."""
    w = float(bandwidth_rad_s)
    if not w > 0:
        raise ValueError(f"bandwidth: expected a positive number of rad/s, got {bandwidth_rad_s!r}")
    if kind == "first_order":
        return np.array([[-w]]), np.array([[w]]), np.array([[1.0]])
    if kind == "second_order":
        return (np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]]), np.array([[0.0], [w * w]]),
                np.array([[1.0, 0.0]]))
    if kind == "seed001_stage":
        from scipy.signal import tf2ss

        so, nt = SEED001_STAGE["second_order"], SEED001_STAGE["notch"]
        wn, w0 = so["omega_n"], 2 * np.pi * nt["frequency_hz"]
        pn, pd = _pade(SEED001_STAGE["delay"])
        num = np.polymul(np.polymul([w * wn * wn], [1.0, 0.0, w0 * w0]), pn)
        den = np.polymul(np.polymul(np.polymul([1.0, w], [1.0, 2 * so["zeta"] * wn, wn * wn]),
                                    [1.0, w0 / nt["q"], w0 * w0]), pd)
        Az, Bz, Cz, _ = tf2ss(num, den)
        return Az, Bz, Cz
    raise ValueError(f"actuator: expected one of {ACTUATORS}, got {kind!r}")


def observer_gains(axis: AxisModel, poles: Sequence[float], *, integral: bool) -> tuple[np.ndarray, np.ndarray]:
    """(Lp (2x1), Li (1x1)) placing eig(A' - L'C') (eqs. 40-41) at ``poles`` (3 for PI, 2 for P;
    Li = 0 for P); the gains of controllers/pi_observer.py (there ``dhat = -h``, ``l3 = Li``)."""
    L = observer_design(axis.a0, axis.a1, poles, integral=integral)[2]
    return L[:2, :], (L[2:, :] if integral else np.zeros((1, 1)))


def _error_system(axis: AxisModel, Lp: np.ndarray, Li: np.ndarray, integral: bool):
    """(A_xi, B_xi, C_xi) of eqs. (22)-(24)."""
    A, B, C = axis.A, axis.B, axis.C
    if integral:
        A_xi = np.block([[A - Lp @ C, B], [-Li @ C, np.zeros((1, 1))]])
        B_xi = np.vstack([B, [[0.0]]])
        C_xi = np.hstack([np.eye(2), np.zeros((2, 1))])
    else:
        A_xi, B_xi, C_xi = A - Lp @ C, B.copy(), np.eye(2)
    return A_xi, B_xi, C_xi


def _tf(A, B, C, D=0.0) -> tuple[np.ndarray, np.ndarray]:
    num, den = ss2tf(A, B, C, np.atleast_2d(D))
    return np.trim_zeros(np.atleast_1d(num[0]), "f") if np.any(num[0]) else np.zeros(1), den


@dataclass(frozen=True)
class SlidingAnalysis:
    """Conditions (i)-(ii) of Park, Kim & Suk at one actuator bandwidth.

    Attributes:
        bandwidth_rad_s: actuator bandwidth w.
        wo_zeros: zeros of W_o(p) (29), 1/s.
        minimum_phase: every zero of W_o in the open left half-plane (condition i).
        poles: roots of det(pI - A*(p)) = 0 (39), 1/s.
        max_real: the largest real part of ``poles`` (Fig. 5's ordinate), 1/s.
    """

    bandwidth_rad_s: float
    wo_zeros: np.ndarray
    minimum_phase: bool
    poles: np.ndarray
    max_real: float

    @property
    def stable(self) -> bool:
        return self.minimum_phase and self.max_real < 0


def analyze(axis: AxisModel, *, lam: float, poles: Sequence[float], integral: bool, actuator: str,
            bandwidth_rad_s: float, zeta: float = 0.5) -> SlidingAnalysis:
    """W_o (29) and the roots of (39) for one axis (module docstring)."""
    Lp, Li = observer_gains(axis, poles, integral=integral)
    A, B, C = axis.A, axis.B, axis.C
    F = np.array([[lam, 1.0]])
    F1 = F[:, :1]
    A_xi, B_xi, C_xi = _error_system(axis, Lp, Li, integral)
    Az, Bz, Cz = actuator_ss(actuator, bandwidth_rad_s, zeta)
    nz, dz = _tf(Az, Bz, Cz)
    gz_minus_1 = np.polysub(nz, dz)                             # num of G_z - 1 (over dz)
    n1, d1 = _tf(A_xi, B_xi, F @ Lp @ C @ C_xi)                # F Lp C G_xi (scalar)
    FB = float((F @ B)[0, 0])
    wo_num = np.polyadd(FB * np.polymul(d1, dz), np.polymul(n1, gz_minus_1))   # W_o = wo_num / (d1 dz)
    wo_zeros = np.roots(wo_num) if len(np.trim_zeros(wo_num, "f")) > 1 else np.zeros(0, complex)
    # eqs. (34)-(35), (37): A* = A0 - [0; B_xi] g(p) [E_x, E_xi]
    FA = F @ A
    FA1, FA2 = FA[:, :1], FA[:, 1:]
    E_x = FA1 - FA2 @ F1
    F1I = np.hstack([F1, np.eye(1)])
    E_xi_x = FA2 @ F1I - FA
    E_xi = np.hstack([E_xi_x, -FB * np.ones((1, 1))]) if integral else E_xi_x
    A11, A12 = A[:1, :1], A[:1, 1:]
    top = np.hstack([A11 - A12 @ F1, A12 @ F1I, np.zeros((1, A_xi.shape[0] - 2))])
    A0 = np.vstack([top, np.hstack([np.zeros((A_xi.shape[0], 1)), A_xi])])
    b0 = np.vstack([[[0.0]], B_xi])
    e = np.hstack([E_x, E_xi])
    q_num, dA0 = _tf(A0, b0, e)
    char = np.polyadd(np.polymul(dA0, wo_num), np.polymul(np.polymul(gz_minus_1, d1), q_num))
    roots = np.roots(np.trim_zeros(char, "f"))
    minimum_phase = bool(np.all(wo_zeros.real < 0))
    return SlidingAnalysis(float(bandwidth_rad_s), wo_zeros, minimum_phase, roots, float(np.max(roots.real)))


def _closed_path(axis: AxisModel, *, lam: float, poles: Sequence[float], integral: bool, actuator: str,
                 bandwidth_rad_s: float, zeta: float = 0.5):
    """State space (A, B, C) of nu_cmd -> (plant x, actuator z, observer xhat [, dhat]) -> s_hat,
    the observer fed with nu_cmd, the plant with the actuator's output; and the index ranges."""
    Lp, Li = observer_gains(axis, poles, integral=integral)
    A, B, C = axis.A, axis.B, axis.C
    Az, Bz, Cz = actuator_ss(actuator, bandwidth_rad_s, zeta)
    nzs = Az.shape[0]
    no = 3 if integral else 2
    N = 2 + nzs + no
    M = np.zeros((N, N))
    M[:2, :2] = A
    M[:2, 2:2 + nzs] = B @ Cz
    M[2:2 + nzs, 2:2 + nzs] = Az
    o = 2 + nzs
    M[o:o + 2, o:o + 2] = A - Lp @ C
    M[o:o + 2, :2] = Lp @ C
    if integral:                      # xhat' = ... - B h, h' = -Li C (x - xhat)
        M[o:o + 2, o + 2:o + 3] = -B
        M[o + 2:o + 3, :2] = -Li @ C
        M[o + 2:o + 3, o:o + 2] = Li @ C
    Bc = np.zeros((N, 1))
    Bc[2:2 + nzs, :] = Bz
    Bc[o:o + 2, :] = B
    Cc = np.zeros((1, N))
    Cc[0, o:o + 2] = [lam, 1.0]
    return M, Bc, Cc, o


def zero_dynamics(axis: AxisModel, **kw) -> np.ndarray:
    """Invariant zeros of nu_cmd -> s_hat (the sliding motion s_hat = 0 of the whole system),
    the finite generalized eigenvalues of the Rosenbrock pencil; same keywords as :func:`analyze`."""
    M, Bc, Cc, _ = _closed_path(axis, **kw)
    N = M.shape[0]
    P = np.block([[M, Bc], [Cc, np.zeros((1, 1))]])
    Q = np.zeros((N + 1, N + 1))
    Q[:N, :N] = np.eye(N)
    z = eigvals(P, Q)
    return z[np.isfinite(z)]


def boundary_layer_poles(axis: AxisModel, *, gain: float, h_feedback: bool, **kw) -> np.ndarray:
    """Eigenvalues of the twin's linear closed loop near the surface: the law of
    controllers/smc_barrier.py with the voltage map's cancellation on the estimate,
    ``nu_cmd = -(a0 xhat1 + a1 xhat2) - lam xhat2 - gain s_hat (+ h)`` (gain = Mscale/eps)."""
    M, Bc, Cc, o = _closed_path(axis, **kw)
    lam = kw["lam"]
    K = np.zeros((1, M.shape[0]))
    K[0, o:o + 2] = [-axis.a0, -axis.a1 - lam]
    K -= gain * Cc
    if h_feedback and kw["integral"]:
        K[0, o + 2] = 1.0             # + h (eq. 42), h = -dhat in acceleration units
    return np.linalg.eigvals(M + Bc @ K)


def critical_bandwidth(fn: Callable[[float], float], lo: float, hi: float, *, n: int = 200) -> float | None:
    """The largest bandwidth in [lo, hi] (rad/s) where ``fn`` (a largest real part, 1/s) changes
    sign from >= 0 below to < 0 above: the stability boundary. None when fn < 0 on the whole
    range (always stable) or >= 0 at hi (unstable on the whole range)."""
    grid = np.geomspace(lo, hi, n)
    vals = np.array([fn(w) for w in grid])
    if vals[-1] >= 0:
        return None
    bad = np.nonzero(vals >= 0)[0]
    if not bad.size:
        return None
    i = int(bad[-1])
    return float(brentq(fn, grid[i], grid[i + 1], xtol=1e-9 * grid[i]))
