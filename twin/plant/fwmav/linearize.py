"""Hover linearisation of the four-wing MAV: from the MJCF (``mujoco.mjd_transitionFD``) and by hand.

Both give the continuous-time Jacobians at the hover trim in MuJoCo's tangent coordinates
of the free body, ``X = [dp (world, m), drot (body, rad), v (world, m/s), w (body, rad/s)]``
and the inputs ``U = [f (Hz), delta_e, delta_f, delta_r]``: ``X' = A X + B U``.

:func:`mjcf_linearization` linearises the compiled model with its aerodynamics callback
installed and the flapping off (the cycle average). With MuJoCo's semi-implicit Euler
step ``v+ = v + h a(q, v, u)``, ``q+ = q (+) h v+``, the velocity rows of the discrete
Jacobians give the continuous ones exactly: ``a_q = (dv+/dq) / h``, ``a_v = (dv+/dv - I) / h``,
``a_u = (dv+/du) / h``.

:func:`hand_linearization` writes the same Jacobians from eqs. (1)-(16) by hand: the
rigid body ``m v' = m g + R F(R^T v, w, u)``, ``I w' = tau(R^T v, w, u) - w x I w`` with the
partial derivatives of the forces (4)-(16) at the trim (``F0`` the trim force in the body
frame)::

    dv'/drot = -(1/m) R0 [F0]x,   dv'/dv = (1/m) R0 dF/dv_b R0^T,   dv'/dw = (1/m) R0 dF/dw
    dw'/dv   = I^-1 dtau/dv_b R0^T,   dw'/dw = I^-1 dtau/dw

:func:`paper_model` restricts either to the paper's state ``x = [u, q, theta, v, p, phi]``
(eq. 17; body velocities and rates in its axes) and input ``nu = [delta_e, delta_f]``; the
couplings to w, r, yaw and position, which the paper's decomposition drops, are left out.
"""

from __future__ import annotations

import mujoco
import numpy as np

from twin.plant.fwmav.aero import moment_shape
from twin.plant.fwmav.model import ROOT_JOINT, build_fwmav_model
from twin.plant.fwmav.params import FwmavParams
from twin.plant.fwmav.physics import AeroForces
from twin.plant.fwmav.trim import HoverTrim, hover_trim, trim_quat
from twin.core.callback import control_callback

__all__ = ["Linearization", "mjcf_linearization", "hand_linearization", "paper_model", "PAPER_STATE",
           "PAPER_INPUT"]

PAPER_STATE = ("u", "q", "theta", "v", "p", "phi")
PAPER_INPUT = ("delta_e", "delta_f")
_S = np.diag([1.0, -1.0, -1.0])


class Linearization:
    """``A`` (12x12), ``B`` (12x4) of the free body at the trim (module docstring), with the
    trim rotation ``R0`` (body -> world, MJCF axes)."""

    def __init__(self, A: np.ndarray, B: np.ndarray, R0: np.ndarray) -> None:
        self.A, self.B, self.R0 = A, B, R0


def _trim_state(model: mujoco.MjModel, trim: HoverTrim) -> mujoco.MjData:
    data = mujoco.MjData(model)
    adr = int(model.joint(ROOT_JOINT).qposadr[0])
    data.qpos[adr:adr + 3] = (0.0, 0.0, 1.0)
    data.qpos[adr + 3:adr + 7] = trim_quat(trim.pitch_rad, trim.roll_rad)
    data.ctrl[:4] = (trim.flap_hz, trim.delta_e, 0.0, 0.0)
    return data


def mjcf_linearization(params: FwmavParams, *, eps: float = 1e-6, timestep: float = 1e-3) -> Linearization:
    """The compiled model's Jacobians at the hover trim (module docstring)."""
    model = build_fwmav_model(params, scene=False, timestep=timestep)
    trim = hover_trim(params)
    data = _trim_state(model, trim)
    nv, nu = model.nv, model.nu
    Ad = np.zeros((2 * nv + model.na, 2 * nv + model.na))
    Bd = np.zeros((2 * nv + model.na, nu))
    with control_callback(AeroForces(model, params, flapping=False)):
        mujoco.mj_forward(model, data)
        R0 = data.xmat[model.body("fwmav").id].reshape(3, 3).copy()
        mujoco.mjd_transitionFD(model, data, eps, True, Ad, Bd, None, None)
    h = model.opt.timestep
    A = np.zeros((2 * nv, 2 * nv))
    A[:nv, nv:] = np.eye(nv)
    A[nv:, :nv] = Ad[nv:2 * nv, :nv] / h
    A[nv:, nv:] = (Ad[nv:2 * nv, nv:2 * nv] - np.eye(nv)) / h
    B = np.zeros((2 * nv, nu))
    B[nv:, :] = Bd[nv:2 * nv, :] / h
    return Linearization(A, B, R0)


def _paper_partials(p: FwmavParams, trim: HoverTrim) -> tuple[np.ndarray, ...]:
    """Partials of (F, tau) in the paper's axes at the trim: d/d(u v w), d/d(p q r), d/d(f de df dr), and F0."""
    c = p.moment_freq_pos if trim.delta_e >= 0 else p.moment_freq_neg
    g = moment_shape(p, trim.delta_e)
    slope = 1.0 if abs(trim.delta_e) <= p.moment_knee else p.moment_beyond
    kT, dfm = p.thrust_slope, p.diff_freq_max_hz
    dF_dv = np.diag([-p.b_x0, -p.b_y0, -p.b_z0])
    dT_dv = np.array([[0.0, 0.0, 0.0], [p.l1 * p.b_x0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    dF_dw = np.array([[0.0, p.b_x0 * p.l1, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    dT_dw = np.array([[0.0, 0.0, 0.0], [0.0, -p.l1 * p.l1 * p.b_x0, 0.0], [0.0, 0.0, -p.yaw_damping]])
    dF_du = np.array([[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0],
                      [-2.0 * kT, -4.0 * p.thrust_deflection * trim.delta_e, 0.0, 0.0]])
    dT_du = np.array([[0.0, 0.0, 2.0 * p.r_y * kT * dfm, 0.0],
                      [2.0 * p.moment_slope * g * c,
                       2.0 * p.moment_slope * slope * (1.0 + c * (trim.flap_hz - p.hover_hz)), 0.0, 0.0],
                      [0.0, 0.0, 0.0, p.yaw_moment]])
    F0 = np.array([-p.b_x1, -p.b_y1, -trim.thrust_n])
    return dF_dv, dT_dv, dF_dw, dT_dw, dF_du, dT_du, F0


def _cross(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def hand_linearization(params: FwmavParams) -> Linearization:
    """Eqs. (1)-(16) linearised by hand at the hover trim (module docstring)."""
    p = params
    trim = hover_trim(p)
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, trim_quat(trim.pitch_rad, trim.roll_rad))
    R0 = R.reshape(3, 3)
    pv, tv, pw, tw, pu, tu, f0 = _paper_partials(p, trim)
    # to the MJCF axes: S on both sides of a derivative by a velocity or a rate, on the left
    # only of a derivative by an input (inputs are not axes), S on the trim force
    dF_dv, dT_dv, dF_dw, dT_dw = (_S @ M @ _S for M in (pv, tv, pw, tw))
    dF_du, dT_du, F0 = _S @ pu, _S @ tu, _S @ f0
    Iinv = np.diag([1.0 / p.Ix, 1.0 / p.Iy, 1.0 / p.Iz])
    m = p.mass
    A = np.zeros((12, 12))
    A[0:3, 6:9] = np.eye(3)
    A[3:6, 9:12] = np.eye(3)
    A[6:9, 3:6] = -(1.0 / m) * R0 @ _cross(F0)
    A[6:9, 6:9] = (1.0 / m) * R0 @ dF_dv @ R0.T
    A[6:9, 9:12] = (1.0 / m) * R0 @ dF_dw
    A[9:12, 6:9] = Iinv @ dT_dv @ R0.T
    A[9:12, 9:12] = Iinv @ dT_dw
    B = np.zeros((12, 4))
    B[6:9, :] = (1.0 / m) * R0 @ dF_du
    B[9:12, :] = Iinv @ dT_du
    return Linearization(A, B, R0)


def paper_model(lin: Linearization) -> tuple[np.ndarray, np.ndarray]:
    """(A (6x6), B (6x2)) on ``x = [u, q, theta, v, p, phi]``, ``nu = [delta_e, delta_f]`` (module docstring).

    ``u, v`` are the body velocities in the paper's axes (``S R0^T v``), ``p, q`` its rates
    (``S w``), ``theta = -drot_y``, ``phi = drot_x`` (the body-frame rotation at the trim).
    """
    T = np.zeros((6, 12))
    body_v = _S @ lin.R0.T               # world velocity -> paper body velocity
    T[0, 6:9] = body_v[0]                # u
    T[1, 10] = -1.0                      # q = -w_y
    T[2, 4] = -1.0                       # theta = -drot_y
    T[3, 6:9] = body_v[1]                # v
    T[4, 9] = 1.0                        # p = w_x
    T[5, 3] = 1.0                        # phi = drot_x
    Tinv = T.T                           # T has orthonormal rows
    return T @ lin.A @ Tinv, T @ lin.B[:, 1:3]
