"""The cycle-averaged aerodynamics applied as forces in MuJoCo every physics step.

:class:`AeroForces` is the ``mjcb_control`` callback of a model from
:func:`twin.plant.fwmav.model.build_fwmav_model`: it reads the body's velocity
(``qvel`` of the free joint: linear in the world frame, angular in the body frame), the
commanded wing kinematics (``ctrl``: flapping frequency Hz, delta_e, delta_f, yaw
command) and the flapping phase, evaluates :func:`twin.plant.fwmav.aero.wrench` (eqs.
4-16) plus the periodic flapping wrench, and writes the result to ``qfrc_applied`` of the
free joint at the centre of mass (its anchor: translational forces world-frame, rotational
ones body-frame). MuJoCo calls it in every ``mj_forward`` after the velocity stage, so
``mujoco.mjd_transitionFD`` linearises it with the rigid body, against the state and the
inputs alike (a passive callback would miss the inputs: the derivative of a control
perturbation skips the velocity stage). Install it with
:func:`twin.core.callback.control_callback`, which restores the previous callback after.
"""

from __future__ import annotations

import math

import mujoco

from twin.plant.fwmav.aero import flap_wrench, wrench
from twin.plant.fwmav.model import BODY, ROOT_JOINT
from twin.plant.fwmav.params import FwmavParams

__all__ = ["AeroForces"]


class AeroForces:
    """Eqs. (4)-(16) and the flapping wrench as ``mjcb_control`` (module docstring).

    Attributes:
        params: the vehicle's parameters (the plant's: perturbed ones in a robustness run).
        flapping: add the periodic flapping wrench (off for the cycle-averaged linearisation).
        phase: the flapping phase, rad; :meth:`advance` integrates it from the frequency in ``ctrl``.
    """

    def __init__(self, model: mujoco.MjModel, params: FwmavParams, *, flapping: bool = True) -> None:
        self.params = params
        self.flapping = flapping
        self.phase = 0.0
        self.body = model.body(BODY).id
        self.dof = int(model.joint(ROOT_JOINT).dofadr[0])

    def __call__(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        p = self.params
        a = self.dof
        R = data.xmat[self.body].tolist()           # body -> world, row-major
        vx, vy, vz, wx, wy, wz = data.qvel[a:a + 6].tolist()
        bx = R[0] * vx + R[3] * vy + R[6] * vz      # R^T v: body-frame (MJCF axes) velocity
        by = R[1] * vx + R[4] * vy + R[7] * vz
        bz = R[2] * vx + R[5] * vy + R[8] * vz
        f_hz, de, df, dr = data.ctrl[0:4].tolist()
        fx, fy, fz, mx, my, mz = wrench(p, bx, -by, -bz, -wy, -wz, f_hz, de, df, dr)
        if self.flapping:
            ff, mf = flap_wrench(p, self.phase)
            fz += ff
            my += mf
        fy, fz, my, mz = -fy, -fz, -my, -mz         # paper axes -> MJCF body axes
        data.qfrc_applied[a:a + 6] = (R[0] * fx + R[1] * fy + R[2] * fz, R[3] * fx + R[4] * fy + R[5] * fz,
                                      R[6] * fx + R[7] * fy + R[8] * fz, mx, my, mz)

    def advance(self, data: mujoco.MjData, dt: float) -> None:
        """Integrate the flapping phase over one physics step of ``dt`` s at ``ctrl``'s frequency."""
        self.phase = math.fmod(self.phase + 2.0 * math.pi * float(data.ctrl[0]) * dt, 2.0 * math.pi)

