"""Named indices into the Aero 2 model (no magic numbers elsewhere).

State and input tables of the twin:

=====  ==============  =========  =================
index  state x         unit       MJCF
=====  ==============  =========  =================
0      pitch theta     rad        joint ``pitch``
1      yaw psi         rad        joint ``yaw``
2      pitch rate      rad/s      joint ``pitch``
3      yaw rate        rad/s      joint ``yaw``
=====  ==============  =========  =================

=====  =====================  ====  =====================
index  input u                unit  MJCF
=====  =====================  ====  =====================
0      Vp (front/pitch motor) V     actuator ``front_motor``
1      Vy (back/yaw motor)    V     actuator ``back_motor``
=====  =====================  ====  =====================
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco

__all__ = ["JointIndices", "joint_indices"]


@dataclass(frozen=True)
class JointIndices:
    """Addresses of the two hinges and two motors in qpos / qvel / ctrl / act."""

    pitch_qpos: int
    yaw_qpos: int
    pitch_dof: int
    yaw_dof: int
    front_ctrl: int
    back_ctrl: int
    front_act: int
    back_act: int


def joint_indices(model: mujoco.MjModel) -> JointIndices:
    pitch, yaw = model.joint("pitch"), model.joint("yaw")
    front, back = model.actuator("front_motor"), model.actuator("back_motor")
    return JointIndices(
        pitch_qpos=int(pitch.qposadr[0]), yaw_qpos=int(yaw.qposadr[0]),
        pitch_dof=int(pitch.dofadr[0]), yaw_dof=int(yaw.dofadr[0]),
        front_ctrl=front.id, back_ctrl=back.id,
        front_act=int(model.actuator_actadr[front.id]), back_act=int(model.actuator_actadr[back.id]),
    )
