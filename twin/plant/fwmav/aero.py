"""Cycle-averaged aerodynamics of the four-wing MAV, Park, Kim & Suk (2025) eqs. (4)-(16).

Plain functions of floats, in the paper's body axes (x forward, y right, z down; velocities
at the CoM ``u, v, w`` in m/s, rates ``p, q, r`` in rad/s), shared by every path that
applies them (the physics callback, the trim, the tests)::

    u_c = u - l1 q,  w_c = w                                        (12)-(13)
    D_x = -b_x0 u_c - b_x1,  D_z = -b_z0 w_c                        (10)-(11)
    T_i = T_single(f_i, delta_e),  f_l,r = f +- df_max delta_f     (Fig. 4a-b; one wing pair per side)
    F_x = D_x                                                       (4)
    F_y = -b_y0 v - b_y1                                            (15)
    F_z = D_z - (T_l + T_r)                                         (5)
    L   = r_y (T_l - T_r)                                           (16)
    M   = -l1 D_x + M_single(f_l, delta_e) + M_single(f_r, delta_e) (6), r0 (T_f - T_r) = 2 M_single
    N   = n_delta delta_r - n_r r                                   (the yaw loop of Fig. 3; not modelled in the paper)

with the fitted maps of Fig. 4 in the forms the paper describes::

    T_single(f, de) = k_T (f - f_zero) + k_e de^2                   (linear in f, quadratic in de)
    M_single(f, de) = k_M g(de) (1 + c(de) (f - f_hover))           (linear within +-knee, then slope ratio rho)
    g(de) = de for |de| <= knee,  sign(de) (knee + rho (|de| - knee)) beyond

The flapping itself adds a periodic force along body z and a pitch moment at the flapping
phase (:func:`flap_wrench`); the cycle average of both is zero.

:func:`paper_to_mj` and :func:`mj_to_paper` map vectors between the paper's axes and the
MJCF body frame (x forward, y left, z up): ``diag(1, -1, -1)`` on forces, moments,
velocities and rates alike.
"""

from __future__ import annotations

import math

from twin.plant.fwmav.params import FwmavParams

__all__ = ["thrust_single", "moment_shape", "moment_single", "wrench", "flap_wrench", "paper_to_mj",
           "mj_to_paper"]

Wrench = tuple[float, float, float, float, float, float]


def thrust_single(p: FwmavParams, f_hz: float, delta_e: float) -> float:
    """Thrust of one wing pair, N (Fig. 4a-b)."""
    return p.thrust_slope * (f_hz - p.thrust_zero_hz) + p.thrust_deflection * delta_e * delta_e


def moment_shape(p: FwmavParams, delta_e: float) -> float:
    """g(delta_e): linear within +-knee, slope ``moment_beyond`` beyond (Fig. 4c)."""
    a = abs(delta_e)
    if a <= p.moment_knee:
        return delta_e
    return math.copysign(p.moment_knee + p.moment_beyond * (a - p.moment_knee), delta_e)


def moment_single(p: FwmavParams, f_hz: float, delta_e: float) -> float:
    """Pitching moment of one wing pair, N m (Fig. 4c-d), positive nose up."""
    c = p.moment_freq_pos if delta_e >= 0.0 else p.moment_freq_neg
    return p.moment_slope * moment_shape(p, delta_e) * (1.0 + c * (f_hz - p.hover_hz))


def wrench(p: FwmavParams, u: float, v: float, w: float, q: float, r: float,
           f_hz: float, delta_e: float, delta_f: float, delta_r: float) -> Wrench:
    """(F_x, F_y, F_z, L, M, N) at the CoM in the paper's body axes (N, N m): eqs. (4)-(16)."""
    u_c = u - p.l1 * q
    d_x = -p.b_x0 * u_c - p.b_x1
    d_z = -p.b_z0 * w
    f_l = f_hz + p.diff_freq_max_hz * delta_f
    f_r = f_hz - p.diff_freq_max_hz * delta_f
    t_l = thrust_single(p, f_l, delta_e)
    t_r = thrust_single(p, f_r, delta_e)
    moment = -p.l1 * d_x + moment_single(p, f_l, delta_e) + moment_single(p, f_r, delta_e)
    return (d_x, -p.b_y0 * v - p.b_y1, d_z - (t_l + t_r), p.r_y * (t_l - t_r), moment,
            p.yaw_moment * delta_r - p.yaw_damping * r)


def flap_wrench(p: FwmavParams, phase: float) -> tuple[float, float]:
    """(F_z, M) of the flapping at ``phase`` (rad), paper axes: ``flap_force sin(phase)`` and
    ``flap_moment cos(phase)`` (N, N m); zero on the cycle average."""
    return p.flap_force * math.sin(phase), p.flap_moment * math.cos(phase)


def paper_to_mj(x: float, y: float, z: float) -> tuple[float, float, float]:
    """A vector in the paper's axes (x fwd, y right, z down) in the MJCF body frame (x fwd, y left, z up)."""
    return x, -y, -z


mj_to_paper = paper_to_mj
"""The same map (it is its own inverse)."""
