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

``rotor="rig"`` (twin/plant/rotor.py) replaces the two site actuators by spinning rotor
bodies on hinges driven by DC motors, with w|w| thrust and drag actuators; Kpp .. Kyy
and tau_m are then unused (the couplings come from kT, kQ, Jr, Km, Rm), and:

========================  =====================================================
rig parameter             MJCF
========================  =====================================================
Cp, Cy                    ``pitch`` / ``yaw`` joint ``frictionloss``
pitch_limit               ``pitch`` joint ``range`` = +-pitch_limit (0: none)
Jr, rotor_mass            rotor bodies: mass, inertia (Jr/2, Jr/2, Jr) about the hub;
                          subtracted from the arm so the totals stay Jp and Jy
Km, Rm, I_max, Cr_slide   ``*_motor``: user bias (twin/plant/rotor.py, motor_torque)
Dr, Cr                    ``*_spin`` joint ``damping`` / ``frictionloss``
kT_*, kQ_*, back_k*_ratio ``*_thrust`` / ``*_drag`` ``biasprm`` (user bias)
J_roll                    arm inertia about x (0: the estimate of :func:`roll_inertia`)
========================  =====================================================

The arm's roll inertia (about its long axis, not a degree of freedom) drives two nonlinear
effects at a pitch theta away from 0: the yaw inertia falls from Jy towards the roll
inertia, Iyaw(theta) = Izz cos^2 theta + Ixx sin^2 theta (+ the rotor and yoke terms),
and yaw motion makes a centrifugal pitch torque (Izz - Ixx) psi'^2 sin theta cos theta
that lifts the arm away from level (Izz > Ixx).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from enum import Enum
from functools import lru_cache
from pathlib import Path

import mujoco
import numpy as np

from twin.core.callback import control_callback
from twin.plant import rotor as rotor_physics
from twin.plant.params import GRAVITY, PlantParams

__all__ = ["MODELS_DIR", "SCENE_XML", "ROBOT_XML", "StiffnessMode", "Integrator", "RotorMode", "build_spec",
           "check_params", "build_model", "roll_inertia", "YAW_BODY_MASS", "YAW_BODY_INERTIA"]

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


class RotorMode(str, Enum):
    """How the rotors make forces (see twin/plant/rotor.py)."""

    TABLE1 = "table1"  # voltage -> first-order lag -> linear thrust and torque (eqs. 1-4)
    RIG = "rig"        # spinning rotors, DC motors, w|w| thrust and drag, Coulomb friction


class Integrator(str, Enum):
    """MuJoCo integrators a scenario may choose."""

    EULER = "Euler"
    IMPLICITFAST = "implicitfast"
    IMPLICIT = "implicit"
    RK4 = "RK4"


SpecModifier = Callable[[mujoco.MjSpec], None]


def check_params(params: PlantParams, stiffness_mode: StiffnessMode | str = StiffnessMode.GRAVITY,
                 rotor: RotorMode | str = RotorMode.TABLE1) -> None:
    """Raise ``ValueError`` if ``params`` cannot make a model (checked before any run)."""
    mode = StiffnessMode(stiffness_mode)
    rig = RotorMode(rotor) is RotorMode.RIG
    _arm_inertia(params, _com_offset(params, mode, rig), rig)


def _com_offset(params: PlantParams, mode: StiffnessMode, rig: bool) -> float:
    """Arm CoM below the pitch axis, m: m_arm g l = Ksp (gravity mode), 0 (spring mode)."""
    if mode is not StiffnessMode.GRAVITY:
        return 0.0
    if not rig:
        return params.com_offset()
    return params.Ksp / ((params.mass - 2 * params.rotor_mass) * GRAVITY)


# The arm as simple solids for the roll-inertia estimate (m): a tube from -Dt to +Dt
# (Dt = 0.1674 m, Table 1) of radius 12 mm, a 30 mm hub sphere and, at each rotor, a motor
# can (20 mm radius, 60 mm long), a guard disc (0.1 m radius, 40 mm deep, 35 mm up the
# rotor axis) and a propeller plate (0.18 m x 24 mm x 4 mm, 50 mm up), all of one density.
_G = mujoco.mjtGeom
_PROXY_DT = 0.1674
_PROXY_ARM = ((_G.mjGEOM_CAPSULE, (0.012, 0.0, 0.0), (-_PROXY_DT, 0.0, 0.0, _PROXY_DT, 0.0, 0.0)),
              (_G.mjGEOM_SPHERE, (0.03, 0.0, 0.0), None))
_PROXY_ROTOR = ((_G.mjGEOM_CYLINDER, (0.02, 0.03, 0.0), (0.0, 0.0, 0.0)),
                (_G.mjGEOM_CYLINDER, (0.1, 0.02, 0.0), (0.0, 0.0, 0.035)),
                (_G.mjGEOM_BOX, (0.09, 0.012, 0.002), (0.0, 0.0, 0.05)))
_PROXY_ROTOR_FRAMES = (((_PROXY_DT, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)),
                       ((-_PROXY_DT, 0.0, 0.0), (0.70710678, 0.70710678, 0.0, 0.0)))


@lru_cache(maxsize=1)
def _geometry_roll_ratio() -> float:
    """Ixx / ((Iyy + Izz) / 2) of the arm's simple solids (``_PROXY_*``) at uniform density."""
    spec = mujoco.MjSpec()
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_TRUE
    arm = spec.worldbody.add_body(name="arm")
    arm.add_joint(type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0.0, -1.0, 0.0])
    for gtype, size, fromto in _PROXY_ARM:
        geom = arm.add_geom(type=gtype, size=size, density=1000.0)
        if fromto is not None:
            geom.fromto = fromto
    for frame_pos, frame_quat in _PROXY_ROTOR_FRAMES:
        quat = np.asarray(frame_quat)
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, quat)
        for gtype, size, pos in _PROXY_ROTOR:
            geom = arm.add_geom(type=gtype, size=size, density=1000.0)
            geom.pos = np.asarray(frame_pos) + rot.reshape(3, 3) @ np.asarray(pos)
            geom.quat = quat
    with control_callback(None):
        m = spec.compile()
    body = m.body("arm")
    full = np.zeros(9)
    mujoco.mju_quat2Mat(full, body.iquat)
    r = full.reshape(3, 3)
    inertia = r @ np.diag(body.inertia) @ r.T  # in the arm frame
    return float(inertia[0, 0] / (0.5 * (inertia[1, 1] + inertia[2, 2])))


def roll_inertia(params: PlantParams) -> float:
    """Roll inertia of the moving body about the arm's long axis, kg m^2.

    ``params.J_roll`` when given; otherwise an estimate from the arm as simple solids (a
    tube, a hub, motor cans, guard discs and propeller plates at uniform density; MuJoCo
    computes their inertia): the ratio of the roll inertia to the mean of the pitch and yaw
    inertias, 0.0972, scaled by (Jp + Jy) / 2 of the set. A guard or a propeller is a disc
    of radius 0.1 m and 0.09 m: their mass off the arm's axis is what makes the roll inertia
    (see models/README.md).
    """
    if params.J_roll > 0:
        return params.J_roll
    return _geometry_roll_ratio() * 0.5 * (params.Jp + params.Jy)


def _arm_inertia(params: PlantParams, com_offset: float, rig: bool = False) -> np.ndarray:
    """Principal inertias of the arm about its centre of mass, kg m^2.

    y (pitch): Jp - m l^2 (parallel-axis term of the CoM offset l). z (yaw): Jy minus the
    yaw body's z inertia (the CoM lies on the yaw axis). x (roll about the arm, not a
    degree of freedom, not in Table 1): in Table 1 mode the legacy rule 0.2 min(Jp, Jy) +
    |Jy - Jp| (kept so the paper scenarios stay bit-identical); in rig mode
    :func:`roll_inertia`. In rig mode the two rotors' share (each m_r Dt^2 + Jr/2 or Jr,
    by axis) is taken off the arm's, so the totals stay Jp and Jy.
    """
    if rig:
        m_arm = params.mass - 2 * params.rotor_mass
        rotors = 2 * params.rotor_mass * params.Dt**2 + 1.5 * params.Jr
        iyy = params.Jp - m_arm * com_offset**2 - rotors
        izz = params.Jy - YAW_BODY_INERTIA - rotors
        ixx = roll_inertia(params) - params.Jr
        if m_arm <= 0:
            raise ValueError("rotor_mass: expected less than half the body mass")
        if ixx <= 0 or ixx > iyy + izz or iyy > ixx + izz or izz > ixx + iyy:
            raise ValueError("J_roll: the arm's inertias (roll, Jp, Jy less the rotors) break the "
                             "triangle inequality")
    else:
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
    rotor: RotorMode | str = RotorMode.TABLE1,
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
        rotor: ``table1`` (default) or ``rig``, see :class:`RotorMode`.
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

    rig = RotorMode(rotor) is RotorMode.RIG
    com_offset = _com_offset(params, mode, rig)
    arm = spec.body("arm")
    arm.mass = params.mass - (2 * params.rotor_mass if rig else 0.0)
    arm.ipos = [0.0, 0.0, -com_offset]
    arm.inertia = _arm_inertia(params, com_offset, rig)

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
    if rig:
        _add_rig_physics(spec, params)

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


# Spin axis of each rotor in its body frame (the body's z is the thrust axis): the back
# rotor spins against its thrust axis (see twin/plant/rotor.py, spin directions).
_SPIN_SIGN = {"front": 1.0, "back": -1.0}


def _add_rig_physics(spec: mujoco.MjSpec, params: PlantParams) -> None:
    """Rotor hinges, DC motors, thrust and drag actuators, friction and pitch range."""
    pitch, yaw = spec.joint("pitch"), spec.joint("yaw")
    pitch.frictionloss = params.Cp
    yaw.frictionloss = params.Cy
    if params.pitch_limit > 0:
        pitch.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        pitch.range = [-params.pitch_limit, params.pitch_limit]
    for name in rotor_physics.ROTORS:
        body = spec.body(f"{name}_rotor")
        body.explicitinertial = True
        body.mass = params.rotor_mass
        body.ipos = [0.0, 0.0, 0.0]
        body.inertia = [params.Jr / 2, params.Jr / 2, params.Jr]
        spin = body.add_joint()
        spin.name, spin.type = rotor_physics.SPIN_JOINTS[name], mujoco.mjtJoint.mjJNT_HINGE
        spin.axis = [0.0, 0.0, _SPIN_SIGN[name]]
        spin.damping[0] = params.Dr
        spin.frictionloss = params.Cr
        motor = spec.actuator(f"{name}_motor")
        motor.trntype, motor.target = mujoco.mjtTrn.mjTRN_JOINT, spin.name
        motor.gear = [1.0, 0, 0, 0, 0, 0]
        motor.dyntype = mujoco.mjtDyn.mjDYN_NONE
        motor.gainprm[0] = 0.0
        motor.biastype = mujoco.mjtBias.mjBIAS_USER
        motor.biasprm[:8] = [params.Km, params.Rm, 0.0, rotor_physics.MOTOR_LAW, params.I_max,
                             params.Cr - params.Cr_slide, params.w_stribeck, params.v_max]
        thrust, drag = (params.back_kT_ratio, params.back_kQ_ratio) if name == "back" else (1.0, 1.0)
        for kind, gear, k_fwd, k_rev in (
                ("thrust", [0, 0, 1.0, 0, 0, 0], thrust * params.kT_fwd, thrust * params.kT_rev),
                ("drag", [0, 0, 0, 0, 0, -_SPIN_SIGN[name]], drag * params.kQ_fwd, drag * params.kQ_rev)):
            act = spec.add_actuator()
            act.name, act.trntype, act.target = f"{name}_{kind}", mujoco.mjtTrn.mjTRN_SITE, f"{name}_rotor"
            act.gear = gear
            act.gainprm[0] = 0.0
            act.biastype = mujoco.mjtBias.mjBIAS_USER
            act.biasprm[:3] = [k_fwd, k_rev, 0.0]  # [2]: the spin dof, set after compiling
        sensor = spec.add_sensor()
        sensor.name, sensor.type = rotor_physics.SPEED_SENSORS[name], mujoco.mjtSensor.mjSENS_JOINTVEL
        sensor.objtype, sensor.objname = mujoco.mjtObj.mjOBJ_JOINT, spin.name
    for key in list(spec.keys):  # the robot file's keyframe has the Table-1 qpos size
        spec.delete(key)


def _finish_rig(model: mujoco.MjModel) -> None:
    """Write each aero actuator's spin dof into ``biasprm[2]`` (known once compiled)."""
    for name in rotor_physics.ROTORS:
        dof = float(model.joint(rotor_physics.SPIN_JOINTS[name]).dofadr[0])
        for kind in ("motor", "thrust", "drag"):
            model.actuator(f"{name}_{kind}").biasprm[2] = dof


def _skip_collisions_if_none_can_touch(model: mujoco.MjModel) -> None:
    """Disable collision detection when no geom pair can touch (every geom of the Aero 2 is
    visual): the same trajectory, a faster step (runs, replays and identification roll the
    model out at every evaluation)."""
    ct, ca = model.geom_contype, model.geom_conaffinity
    if model.npair == 0 and not ((ct[:, None] & ca[None, :]) | (ca[:, None] & ct[None, :])).any():
        model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT


def build_model(params: PlantParams, **kwargs) -> mujoco.MjModel:
    """Compile :func:`build_spec` (same arguments) into an ``mjModel``.

    Compiling calls ``mjcb_control`` (MuJoCo runs a forward pass), so any installed
    callback is set aside while the model compiles. A rig model installs the rotor
    callback (twin/plant/rotor.py).
    """
    spec = build_spec(params, **kwargs)
    if RotorMode(kwargs.get("rotor", RotorMode.TABLE1)) is RotorMode.RIG:
        with control_callback(None), rotor_physics.set_aside():
            model = spec.compile()
        _finish_rig(model)
        rotor_physics.install()
    else:
        with control_callback(None):
            model = spec.compile()
    _skip_collisions_if_none_can_touch(model)
    return model
