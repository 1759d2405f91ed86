"""Hover trim of the four-wing MAV and the paper-axes Euler angles of the MJCF body.

At hover (zero velocity and rates) eqs. (1)-(3), (14) with the forces (4)-(16) balance when::

    D_x(0) = -b_x1 = m g sin(theta0)             (1), (8): a slightly negative trim pitch
    T_l + T_r = 2 T_single(f0, de0) = m g cos(theta0)   (2), (9)
    -l1 D_x(0) + 2 M_single(f0, de0) = 0         (3), (6)
    F_y(0) = -b_y1 = -m g sin(phi0) cos(theta0)  (14)

(the total aerodynamic force then equals m g: ``T^2 + D_x^2 = (m g)^2``). The two last
unknowns (f0, de0) are solved by a fixed-point iteration (the moment equation is linear in
de0 inside the +-50 % knee and the thrust equation linear in f0).

Angles: the paper's roll phi, pitch theta (nose up), yaw psi are Z-Y-X Euler angles of its
body axes (x fwd, y right, z down) in a north-east-down world; the MJCF body (x fwd, y
left, z up) in MuJoCo's z-up world has ``R_mj = S R_paper S`` with ``S = diag(1, -1, -1)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from twin.plant.fwmav.aero import moment_shape, moment_single, thrust_single
from twin.plant.fwmav.params import GRAVITY, FwmavParams

__all__ = ["HoverTrim", "hover_trim", "trim_quat", "euler_from_xmat"]


@dataclass(frozen=True)
class HoverTrim:
    """flap_hz (Hz), delta_e (normalised), pitch_rad, roll_rad (paper axes), thrust_n (T_l + T_r, N)."""

    flap_hz: float
    delta_e: float
    pitch_rad: float
    roll_rad: float
    thrust_n: float


def hover_trim(p: FwmavParams, *, iterations: int = 100) -> HoverTrim:
    """The hover trim (module docstring); raises ``ValueError`` if it needs |delta_e| beyond the knee."""
    w = p.mass * GRAVITY
    theta = math.asin(-p.b_x1 / w)
    phi = math.asin(p.b_y1 / (w * math.cos(theta)))
    thrust = w * math.cos(theta)
    f, de = p.hover_hz, 0.0
    m_target = -p.l1 * p.b_x1 / 2.0          # M_single that cancels -l1 D_x(0)
    for _ in range(iterations):
        scale = moment_single(p, f, 1.0 if m_target >= 0 else -1.0) / moment_shape(p, 1.0 if m_target >= 0 else -1.0)
        de = m_target / scale
        if abs(de) > p.moment_knee:
            raise ValueError(f"hover trim needs |delta_e| = {abs(de):.3f} beyond the linear range {p.moment_knee}")
        f = p.thrust_zero_hz + (thrust / 2.0 - p.thrust_deflection * de * de) / p.thrust_slope
    residual = (2.0 * thrust_single(p, f, de) - thrust, -p.l1 * (-p.b_x1) + 2.0 * moment_single(p, f, de))
    if max(abs(residual[0]), abs(residual[1])) > 1e-12:
        raise ValueError(f"hover trim did not converge (residual {residual})")
    return HoverTrim(f, de, theta, phi, thrust)


def trim_quat(pitch_rad: float, roll_rad: float = 0.0, yaw_rad: float = 0.0) -> np.ndarray:
    """The MJCF free joint's quaternion (w, x, y, z) for paper-axes Euler angles:
    ``R_mj = Rz(-psi) Ry(-theta) Rx(phi)``."""
    def q(axis: int, angle: float) -> np.ndarray:
        out = np.zeros(4)
        out[0], out[1 + axis] = math.cos(angle / 2), math.sin(angle / 2)
        return out

    a, b = np.zeros(4), np.zeros(4)
    mujoco.mju_mulQuat(a, q(2, -yaw_rad), q(1, -pitch_rad))
    mujoco.mju_mulQuat(b, a, q(0, roll_rad))
    return b


def euler_from_xmat(R: list[float] | np.ndarray) -> tuple[float, float, float]:
    """(roll phi, pitch theta, yaw psi) in rad, paper axes, from the MJCF body's row-major
    rotation matrix ``R_mj`` (9 values): ``R_paper = S R_mj S``."""
    r = R.tolist() if isinstance(R, np.ndarray) else R
    # S R S flips the signs of the entries (0,1), (0,2), (1,0), (2,0)
    r20, r21, r22, r10, r00 = -r[6], r[7], r[8], -r[3], r[0]
    return math.atan2(r21, r22), math.asin(max(-1.0, min(1.0, -r20))), math.atan2(r10, r00)
