"""The MJCF of the four-wing MAV, its numbers set from :class:`FwmavParams`, and its visual wings.

:func:`build_fwmav_model` loads ``models/fwmav_scene.xml`` (or ``models/fwmav.xml``) as an
``MjSpec``, writes the parameter set's mass, inertias and the CoP / thrust-point sites
(``cop`` at l1 above the CoM, ``thrust_{front,rear}_{left,right}`` at (+-r0, +-r_y, l1)), and
optionally hangs the dummy mass beneath the body (:class:`DummyMassSpec`: a 10 g point
mass on a light rod, ball-jointed to the bottom of the fuselage, as in the paper's Fig. 2b).

:class:`WingPose` turns the four visual wings about the body z axis through their roots at
the flapping phase (stroke angle ``mean +- amplitude sin(phase)``, the front and the rear
wing of a side in antiphase: clap and fling) by rewriting their ``geom_pos`` and
``geom_quat``; the wings have no mass, so this changes the picture only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from twin.plant.fwmav.params import FwmavParams, NOMINAL
from twin.plant.model import MODELS_DIR

__all__ = ["FWMAV_XML", "FWMAV_SCENE_XML", "BODY", "ROOT_JOINT", "INPUTS", "WINGS", "DummyMassSpec",
           "build_fwmav_model", "WingPose"]

FWMAV_XML = MODELS_DIR / "fwmav.xml"
FWMAV_SCENE_XML = MODELS_DIR / "fwmav_scene.xml"
BODY = "fwmav"
ROOT_JOINT = "root"
INPUTS = ("flap_frequency", "wing_root_deflection", "differential_frequency", "yaw_command")
"""The actuators, in ctrl order: mean flapping frequency (Hz), delta_e, delta_f, yaw command (normalised)."""
WINGS = ("wing_front_left", "wing_rear_left", "wing_front_right", "wing_rear_right")
DUMMY_RADIUS = 0.01     # m, visual and inertia of the dummy mass


@dataclass(frozen=True)
class DummyMassSpec:
    """The dangling dummy mass: ``mass`` (kg, printed 10 g) at ``length`` (m, estimated) below a
    ball joint at the bottom of the fuselage (``attach_z`` m in the body frame), joint damping N m s/rad."""

    mass: float = 0.010
    length: float = 0.10
    attach_z: float = -0.12
    damping: float = 2.0e-5


def _sites(p: FwmavParams) -> dict[str, tuple[float, float, float]]:
    s = {"cop": (0.0, 0.0, p.l1)}
    for fore, x in (("front", p.r0), ("rear", -p.r0)):
        for side, y in (("left", p.r_y), ("right", -p.r_y)):
            s[f"thrust_{fore}_{side}"] = (x, y, p.l1)
    return s


def build_fwmav_model(params: FwmavParams = NOMINAL, *, scene: bool = True, dummy_mass: DummyMassSpec | None = None,
                      timestep: float | None = None, xml: Path | None = None) -> mujoco.MjModel:
    """Compile the vehicle (in its scene) with ``params`` written in (module docstring)."""
    spec = mujoco.MjSpec.from_file(str(xml or (FWMAV_SCENE_XML if scene else FWMAV_XML)))
    body = spec.body(BODY)
    body.mass = params.mass
    body.inertia = [params.Ix, params.Iy, params.Iz]
    body.ipos = [0.0, 0.0, 0.0]
    body.explicitinertial = True
    for name, pos in _sites(params).items():
        spec.site(name).pos = list(pos)
    if timestep is not None:
        spec.option.timestep = timestep
    if dummy_mass is not None:
        _add_dummy_mass(body, dummy_mass)
    return spec.compile()


def _add_dummy_mass(parent: mujoco.MjsBody, dm: DummyMassSpec) -> None:
    body = parent.add_body(name="dummy_mass", pos=[0.0, 0.0, dm.attach_z])
    body.mass = dm.mass
    body.ipos = [0.0, 0.0, -dm.length]
    body.inertia = [0.4 * dm.mass * DUMMY_RADIUS ** 2] * 3
    body.explicitinertial = True
    joint = body.add_joint(name="dummy_mass_swing", type=mujoco.mjtJoint.mjJNT_BALL)
    joint.damping[0] = dm.damping
    for kw in (dict(name="dummy_mass_rod", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                    fromto=[0.0, 0.0, 0.0, 0.0, 0.0, -dm.length], size=[0.0015, 0.0, 0.0]),
               dict(name="dummy_mass_ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=[0.0, 0.0, -dm.length],
                    size=[DUMMY_RADIUS, 0.0, 0.0])):
        g = body.add_geom(**kw)
        g.contype, g.conaffinity, g.group = 0, 0, 2
        g.density, g.mass = 0.0, 0.0
        g.rgba = [0.8, 0.6, 0.1, 1.0]
    body.add_site(name="dummy_mass", pos=[0.0, 0.0, -dm.length])


class WingPose:
    """Sets the four visual wings' stroke angle from the flapping phase (module docstring).

    Args:
        model: a model from :func:`build_fwmav_model` (written to: ``geom_pos``, ``geom_quat``).
        mean_rad, amplitude_rad: stroke angle = mean + amplitude sin(phase) (rad); 0 is the
            wings spread straight sideways, the front and rear wings of a side clapped together.
    """

    def __init__(self, model: mujoco.MjModel, *, mean_rad: float = math.radians(25.0),
                 amplitude_rad: float = math.radians(25.0)) -> None:
        self.model = model
        self.ids = [model.geom(name).id for name in WINGS]
        self.z = [float(model.geom_pos[i][2]) for i in self.ids]
        self.half = [float(model.geom_size[i][0]) for i in self.ids]          # half the wing's span, m
        self.root = [abs(float(model.geom_pos[i][1])) - h for i, h in zip(self.ids, self.half)]
        self.rest = [model.geom_quat[i].copy() for i in self.ids]   # the MJCF's xyaxes: span along y, chord along z
        self.mean, self.amplitude = float(mean_rad), float(amplitude_rad)
        self.side = (1.0, 1.0, -1.0, -1.0)       # left wings span +y, right wings -y
        self.yaw_sign = (-1.0, 1.0, 1.0, -1.0)   # a positive stroke sweeps front wings forward, rear wings back

    def stroke(self, phase: float) -> float:
        """The stroke angle (rad) at ``phase``."""
        return self.mean - self.amplitude * math.cos(phase)

    def set(self, phase: float) -> None:
        beta = self.stroke(phase)
        for i, gid in enumerate(self.ids):
            yaw = self.yaw_sign[i] * beta       # rotation about body z through the wing root
            c, s = math.cos(yaw), math.sin(yaw)
            half = self.side[i] * self.half[i]
            self.model.geom_pos[gid] = (-s * half, self.side[i] * self.root[i] + c * half, self.z[i])
            q_yaw = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
            q = np.zeros(4)
            mujoco.mju_mulQuat(q, q_yaw, self.rest[i])
            self.model.geom_quat[gid] = q

