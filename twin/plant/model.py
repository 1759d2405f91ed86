"""Build the Aero 2 ``mjModel`` from the MJCF plus a parameter set (MjSpec).

The XML in ``models/`` fixes the structure (bodies, joints, sites, actuators); this
module writes every physical number from a :class:`~twin.plant.params.PlantParams`, so that a
scenario overrides any parameter without editing XML. The mapping (also in
``models/README.md``):

========================  =====================================================
Table 1 / parameter       MJCF
========================  =====================================================
Jp                        arm inertia about its CoM along y, plus m l^2 (parallel axis)
Jy                        arm inertia about z (CoM on the yaw axis) plus the yaw body's
Dp, Dy                    ``pitch`` / ``yaw`` joint damping
Ksp (``gravity`` mode)    arm CoM at l = Ksp / (m g) below the pitch axis
Ksp (``spring`` mode)     ``pitch`` joint stiffness, CoM on the axis
Kpp, Kyp                  ``front_motor`` gear = [0 0 Kpp 0 0 Dt Kyp]
Kyy, Kpy                  ``back_motor``  gear = [0 0 Kyy 0 0 Dt Kpy]
Dt                        rotor site positions at x = +-Dt
tau_m                     actuator ``dynprm[0]`` (``filterexact`` first-order lag)
v_max                     actuator ``ctrlrange`` = [-v_max, v_max]
========================  =====================================================
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from enum import Enum
from pathlib import Path

import mujoco
import numpy as np

from twin.sim.callback import control_callback
from twin.plant.params import GRAVITY, PlantParams

__all__ = ["MODELS_DIR", "SCENE_XML", "ROBOT_XML", "StiffnessMode", "Integrator", "build_spec", "check_params",
           "build_model", "YAW_BODY_MASS", "YAW_BODY_INERTIA"]

def _models_dir() -> Path:
    """models/ of the source tree, or its copy twin/models inside an installed wheel."""
    package = Path(__file__).resolve().parent.parent  # twin/
    installed = package / "models"
    return installed if (installed / "aero2.xml").exists() else package.parent / "models"


MODELS_DIR = _models_dir()
SCENE_XML = MODELS_DIR / "scene.xml"
ROBOT_XML = MODELS_DIR / "aero2.xml"

YAW_BODY_MASS = 0.01
"""Mass of the yaw body (yoke), kg: small but non-zero (MuJoCo rejects massless moving bodies)."""
YAW_BODY_INERTIA = 1e-6
"""Principal inertias of the yaw body, kg m^2; its z part is taken off the arm's so the total is Jy."""


class StiffnessMode(str, Enum):
    """Where the pitch stiffness Ksp comes from."""

    GRAVITY = "gravity"  # centre of mass below the pivot, m g l = Ksp (the physical cause)
    SPRING = "spring"    # a joint spring, centre of mass on the axis


class Integrator(str, Enum):
    """MuJoCo integrators a scenario may choose."""

    EULER = "Euler"
    IMPLICITFAST = "implicitfast"
    IMPLICIT = "implicit"
    RK4 = "RK4"


SpecModifier = Callable[[mujoco.MjSpec], None]


def check_params(params: PlantParams, stiffness_mode: StiffnessMode | str = StiffnessMode.GRAVITY) -> None:
    """Raise ``ValueError`` if ``params`` cannot make a model (checked before any run)."""
    mode = StiffnessMode(stiffness_mode)
    _arm_inertia(params, params.com_offset() if mode is StiffnessMode.GRAVITY else 0.0)


def _arm_inertia(params: PlantParams, com_offset: float) -> np.ndarray:
    """Principal inertias of the arm about its centre of mass, kg m^2.

    y (pitch): Jp - m l^2 (parallel-axis term of the CoM offset l). z (yaw): Jy minus the
    yaw body's z inertia (the CoM lies on the yaw axis). x (roll about the arm, not a
    degree of freedom, not in Table 1): chosen so the triangle inequality holds for any
    perturbed set, 0.2 min(Jp, Jy) + |Jy - Jp|.
    """
    iyy = params.Jp - params.mass * com_offset**2
    izz = params.Jy - YAW_BODY_INERTIA
    ixx = 0.2 * min(params.Jp, params.Jy) + abs(izz - iyy)
    if iyy <= 0 or izz <= 0:
        raise ValueError("Jp/Jy too small for the body mass and centre-of-mass offset")
    return np.array([ixx, iyy, izz])


def build_spec(
    params: PlantParams,
    *,
    stiffness_mode: StiffnessMode | str = StiffnessMode.GRAVITY,
    timestep: float = 0.001,
    integrator: Integrator | str = Integrator.EULER,
    nuserdata: int = 0,
    scene: bool = True,
    modifiers: Sequence[SpecModifier] = (),
) -> mujoco.MjSpec:
    """An ``MjSpec`` of the Aero 2 with every number taken from ``params``.

    Args:
        params: the plant parameter set.
        stiffness_mode: ``gravity`` (default) or ``spring``, see :class:`StiffnessMode`.
        timestep: physics step, s.
        integrator: MuJoCo integrator name.
        nuserdata: size of ``mjData.userdata`` (state of compiled controllers).
        scene: load ``scene.xml`` (floor, lights, cameras) rather than the robot alone.
        modifiers: callables applied to the spec last (e.g. attaching a dummy mass).
    """
    mode = StiffnessMode(stiffness_mode)
    spec = mujoco.MjSpec.from_file(str(SCENE_XML if scene else ROBOT_XML))
    spec.option.timestep = timestep
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{Integrator(integrator).name}")
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.nuserdata = nuserdata

    com_offset = params.com_offset() if mode is StiffnessMode.GRAVITY else 0.0
    arm = spec.body("arm")
    arm.mass = params.mass
    arm.ipos = [0.0, 0.0, -com_offset]
    arm.inertia = _arm_inertia(params, com_offset)

    yaw_body = spec.body("yaw_body")
    yaw_body.mass = YAW_BODY_MASS
    yaw_body.inertia = [YAW_BODY_INERTIA] * 3

    pitch = spec.joint("pitch")
    pitch.damping[0] = params.Dp
    pitch.stiffness[0] = params.Ksp if mode is StiffnessMode.SPRING else 0.0
    spec.joint("yaw").damping[0] = params.Dy

    spec.body("front_rotor").pos = [params.Dt, 0.0, 0.0]
    spec.body("back_rotor").pos = [-params.Dt, 0.0, 0.0]
    _set_motor(spec.actuator("front_motor"), params, thrust=params.Kpp, cross=params.Kyp)
    _set_motor(spec.actuator("back_motor"), params, thrust=params.Kyy, cross=params.Kpy)

    for modify in modifiers:
        modify(spec)
    return spec


def _set_motor(actuator, params: PlantParams, *, thrust: float, cross: float) -> None:
    actuator.gear = [0.0, 0.0, thrust, 0.0, 0.0, params.Dt * cross]
    actuator.ctrlrange = [-params.v_max, params.v_max]
    if params.tau_m > 0:
        actuator.dyntype = mujoco.mjtDyn.mjDYN_FILTEREXACT
        actuator.dynprm[0] = params.tau_m
    else:  # no lag: the voltage acts at once
        actuator.dyntype = mujoco.mjtDyn.mjDYN_NONE


def build_model(params: PlantParams, **kwargs) -> mujoco.MjModel:
    """Compile :func:`build_spec` (same arguments) into an ``mjModel``.

    Compiling calls ``mjcb_control`` (MuJoCo runs a forward pass), so any installed
    callback is set aside while the model compiles.
    """
    spec = build_spec(params, **kwargs)
    with control_callback(None):
        return spec.compile()
