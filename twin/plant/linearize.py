"""Linearise the MuJoCo twin at theta = psi = 0 and compare with eqs. (3)-(4).

Continuous-time A (4x4) and B (4x2) by central finite differences of ``qacc`` from
``mj_forward``. The motor lag is removed by differentiating with respect to the
actuator state (``act``, the lagged voltage) rather than the command: B is then the
input matrix of the steady actuator (act = ctrl), which is what eq. (3) describes.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from twin.plant.params import PlantParams
from twin.plant.model import StiffnessMode, build_model
from twin.plant.naming import joint_indices

__all__ = ["Linearization", "linearize", "max_relative_difference"]


@dataclass(frozen=True)
class Linearization:
    """MuJoCo and analytic matrices side by side, with their largest relative difference."""

    A_mujoco: np.ndarray
    B_mujoco: np.ndarray
    A_analytic: np.ndarray
    B_analytic: np.ndarray

    @property
    def max_rel_diff(self) -> float:
        return max(max_relative_difference(self.A_mujoco, self.A_analytic),
                   max_relative_difference(self.B_mujoco, self.B_analytic))

    def to_dict(self) -> dict:
        return {
            "mujoco": {"A": self.A_mujoco.tolist(), "B": self.B_mujoco.tolist()},
            "analytic": {"A": self.A_analytic.tolist(), "B": self.B_analytic.tolist()},
            "max_rel_diff": self.max_rel_diff,
        }


def max_relative_difference(a: np.ndarray, b: np.ndarray) -> float:
    """max |a - b| / max(|b|, floor) over entries; the floor (1e-3 of max |b|) keeps exact
    zeros of the analytic matrix from dividing by zero."""
    scale = np.maximum(np.abs(b), 1e-3 * np.max(np.abs(b)))
    return float(np.max(np.abs(a - b) / scale))


def linearize(
    params: PlantParams,
    *,
    stiffness_mode: StiffnessMode | str = StiffnessMode.GRAVITY,
    eps: float = 1e-6,
) -> Linearization:
    """Finite-difference A, B of the MuJoCo model about the level pose at rest."""
    model = build_model(params, stiffness_mode=stiffness_mode)
    data = mujoco.MjData(model)
    idx = joint_indices(model)
    qpos_adr = [idx.pitch_qpos, idx.yaw_qpos]
    dof_adr = [idx.pitch_dof, idx.yaw_dof]

    def accel(dx: np.ndarray, du: np.ndarray) -> np.ndarray:
        mujoco.mj_resetData(model, data)
        data.qpos[qpos_adr] += dx[:2]
        data.qvel[dof_adr] += dx[2:]
        if model.na:
            data.act[:] += du
            data.ctrl[:] = data.act  # steady actuator: the command equals the state
        else:
            data.ctrl[:] += du
        mujoco.mj_forward(model, data)
        return data.qacc[dof_adr].copy()

    A = np.zeros((4, 4))
    A[0, 2] = A[1, 3] = 1.0  # kinematics: d(angle)/dt = rate
    for j in range(4):
        dx = np.zeros(4)
        dx[j] = eps
        A[2:, j] = (accel(dx, np.zeros(2)) - accel(-dx, np.zeros(2))) / (2 * eps)
    B = np.zeros((4, 2))
    for j in range(2):
        du = np.zeros(2)
        du[j] = eps
        B[2:, j] = (accel(np.zeros(4), du) - accel(np.zeros(4), -du)) / (2 * eps)
    analytic = params.linear_model()
    return Linearization(A_mujoco=A, B_mujoco=B, A_analytic=analytic.A, B_analytic=analytic.B)
