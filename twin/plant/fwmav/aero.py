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

Every function takes the coefficient vector ``c`` of :func:`coefficients` (a tuple on the
Python path, a float64 array in the compiled callback of :mod:`twin.sim.fwmav_compiled`),
indexed by the constants named after the :class:`~twin.plant.fwmav.params.FwmavParams`
fields, so one source serves both (numba compiles these functions as they are).

The flapping itself adds a periodic force along body z and a pitch moment at the flapping
phase (:func:`flap_wrench`); the cycle average of both is zero.

:func:`paper_to_mj` and :func:`mj_to_paper` map vectors between the paper's axes and the
MJCF body frame (x forward, y left, z up): ``diag(1, -1, -1)`` on forces, moments,
velocities and rates alike.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from twin.plant.fwmav.params import FwmavParams

__all__ = ["COEFFICIENTS", "N_COEFFICIENTS", "coefficients", "thrust_single", "moment_shape", "moment_single", "wrench", "flap_wrench", "advance_phase", "paper_to_mj",
           "mj_to_paper"]

Wrench = tuple[float, float, float, float, float, float]
Coefficients = Sequence[float]

COEFFICIENTS = ("thrust_slope", "thrust_zero_hz", "thrust_deflection", "moment_slope", "moment_knee", "moment_beyond",
                "moment_freq_pos", "moment_freq_neg", "hover_hz", "l1", "b_x0", "b_x1", "b_y0", "b_y1", "b_z0",
                "r_y", "diff_freq_max_hz", "yaw_moment", "yaw_damping", "flap_force", "flap_moment")
"""The :class:`~twin.plant.fwmav.params.FwmavParams` fields the aerodynamics read, in vector order."""
N_COEFFICIENTS = len(COEFFICIENTS)
(THRUST_SLOPE, THRUST_ZERO_HZ, THRUST_DEFLECTION, MOMENT_SLOPE, MOMENT_KNEE, MOMENT_BEYOND, MOMENT_FREQ_POS,
 MOMENT_FREQ_NEG, HOVER_HZ, L1, B_X0, B_X1, B_Y0, B_Y1, B_Z0, R_Y, DIFF_FREQ_MAX_HZ, YAW_MOMENT, YAW_DAMPING,
 FLAP_FORCE, FLAP_MOMENT) = range(N_COEFFICIENTS)


def coefficients(p: FwmavParams) -> tuple[float, ...]:
    """The coefficient vector of ``p`` (:data:`COEFFICIENTS` order)."""
    return tuple(float(getattr(p, name)) for name in COEFFICIENTS)


def thrust_single(c: Coefficients, f_hz: float, delta_e: float) -> float:
    """Thrust of one wing pair, N (Fig. 4a-b)."""
    return c[THRUST_SLOPE] * (f_hz - c[THRUST_ZERO_HZ]) + c[THRUST_DEFLECTION] * delta_e * delta_e


def moment_shape(c: Coefficients, delta_e: float) -> float:
    """g(delta_e): linear within +-knee, slope ``moment_beyond`` beyond (Fig. 4c)."""
    a = abs(delta_e)
    if a <= c[MOMENT_KNEE]:
        return delta_e
    return math.copysign(c[MOMENT_KNEE] + c[MOMENT_BEYOND] * (a - c[MOMENT_KNEE]), delta_e)


def moment_single(c: Coefficients, f_hz: float, delta_e: float) -> float:
    """Pitching moment of one wing pair, N m (Fig. 4c-d), positive nose up."""
    rel = c[MOMENT_FREQ_POS] if delta_e >= 0.0 else c[MOMENT_FREQ_NEG]
    return c[MOMENT_SLOPE] * moment_shape(c, delta_e) * (1.0 + rel * (f_hz - c[HOVER_HZ]))


def wrench(c: Coefficients, u: float, v: float, w: float, q: float, r: float,
           f_hz: float, delta_e: float, delta_f: float, delta_r: float) -> Wrench:
    """(F_x, F_y, F_z, L, M, N) at the CoM in the paper's body axes (N, N m): eqs. (4)-(16)."""
    u_c = u - c[L1] * q
    d_x = -c[B_X0] * u_c - c[B_X1]
    d_z = -c[B_Z0] * w
    f_l = f_hz + c[DIFF_FREQ_MAX_HZ] * delta_f
    f_r = f_hz - c[DIFF_FREQ_MAX_HZ] * delta_f
    t_l = thrust_single(c, f_l, delta_e)
    t_r = thrust_single(c, f_r, delta_e)
    moment = -c[L1] * d_x + moment_single(c, f_l, delta_e) + moment_single(c, f_r, delta_e)
    return (d_x, -c[B_Y0] * v - c[B_Y1], d_z - (t_l + t_r), c[R_Y] * (t_l - t_r), moment,
            c[YAW_MOMENT] * delta_r - c[YAW_DAMPING] * r)


def flap_wrench(c: Coefficients, phase: float) -> tuple[float, float]:
    """(F_z, M) of the flapping at ``phase`` (rad), paper axes: ``flap_force sin(phase)`` and
    ``flap_moment cos(phase)`` (N, N m); zero on the cycle average."""
    return c[FLAP_FORCE] * math.sin(phase), c[FLAP_MOMENT] * math.cos(phase)


def advance_phase(phase: float, f_hz: float, dt: float) -> float:
    """The flapping phase (rad, in [0, 2 pi)) after ``dt`` s at ``f_hz``; the wrap is exact (it equals
    ``fmod`` for an advance of less than one cycle, which a physics step always is)."""
    x = phase + 2.0 * math.pi * f_hz * dt
    if x >= 2.0 * math.pi:
        return x - 2.0 * math.pi
    if x < 0.0:
        return x + 2.0 * math.pi
    return x


def paper_to_mj(x: float, y: float, z: float) -> tuple[float, float, float]:
    """A vector in the paper's axes (x fwd, y right, z down) in the MJCF body frame (x fwd, y left, z up)."""
    return x, -y, -z


mj_to_paper = paper_to_mj
"""The same map (it is its own inverse)."""
