"""A dangling dummy mass (Park, Kim & Suk's disturbance): a point mass on a light rod, ball-jointed to the arm.

Park, Kim & Suk hangs a 10 g mass beneath its 120 g vehicle (8.3 % of the vehicle's mass) so that
it swings freely and disturbs the attitude. Scaled by that mass ratio to the Aero 2's
1.07 kg moving body the default is ``0.010 / 0.120 * 1.07 = 0.089 kg``. The Aero 2's rotors
are weak (24 V gives about 0.013 N m of pitch torque), so the default hangs the mass
close to the pitch axis, 1 cm below the pivot, on a 0.12 m rod: its static torque at 15
deg of pitch is then about 0.0023 N m (~18 % of the authority) and its swing (about
1.4 Hz) drives the pitch axis through the offset.

Composed into the ``MjSpec`` in code (:func:`dummy_mass_modifier`): a body
``dummy_mass`` under ``arm`` at ``attach`` (arm frame, m) with a ball joint
``dummy_mass_swing`` (damping, N m s/rad), the mass at ``length`` below the joint
(a small solid sphere's inertia, radius 1.5 cm), a visual rod and sphere (group 2, no
contacts) and a site ``dummy_mass`` at the mass. The initial swing tilts the rod by
``initial_swing_deg`` towards the azimuth ``azimuth_deg`` (0 = in the pitch plane,
towards the front rotor), drawn uniformly from the scenario seed when ``random_azimuth``.
The run logs the mass position (world frame), the swing angle from the vertical and the
ball joint's orientation (its four ``qpos`` entries, w x y z, the rod's frame in the arm's)
on ``/aero2/dummy_mass``; the replay sets that orientation, so the mass swings in renders
and the viewer as it did in the run.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field, NonNegativeFloat, PositiveFloat

from twin.core.strict import StrictModel
from twin.plant.uncertainty import STREAM_DUMMY_MASS, stream

__all__ = ["DummyMassConfig", "dummy_mass_modifier", "DummyMass", "DEFAULT_MASS", "JOINT", "QUAT_COLUMNS",
           "swing_angle"]

DEFAULT_MASS = 0.010 / 0.120 * 1.07
"""kg: Park, Kim & Suk's 10 g on 120 g, scaled to the Aero 2's 1.07 kg body (vendor)."""
SPHERE_RADIUS = 0.015  # m, visual and inertia of the "point" mass
JOINT = "dummy_mass_swing"
QUAT_COLUMNS = ("dummy.qw", "dummy.qx", "dummy.qy", "dummy.qz")
"""Recording columns of the ball joint's quaternion (its ``qpos`` entries, w x y z)."""


class DummyMassConfig(StrictModel):
    mass: PositiveFloat = DEFAULT_MASS
    length: PositiveFloat = 0.12
    attach: list[float] = Field(default=[0.0, 0.0, -0.01], min_length=3, max_length=3)
    damping: NonNegativeFloat = 1e-4
    initial_swing_deg: float = Field(default=5.0, ge=0.0, lt=90.0)
    azimuth_deg: float = 0.0
    random_azimuth: bool = True


def dummy_mass_modifier(cfg: DummyMassConfig):
    """An MjSpec modifier (for ``build_spec(modifiers=...)``) that hangs the mass from the arm."""

    def modify(spec: mujoco.MjSpec) -> None:
        import mujoco  # here: checking a scenario needs no MuJoCo

        arm = spec.body("arm")
        body = arm.add_body(name="dummy_mass", pos=list(cfg.attach))
        body.mass = cfg.mass
        body.ipos = [0.0, 0.0, -cfg.length]
        body.inertia = [0.4 * cfg.mass * SPHERE_RADIUS ** 2] * 3
        body.explicitinertial = True
        joint = body.add_joint(name=JOINT, type=mujoco.mjtJoint.mjJNT_BALL)
        joint.damping[0] = cfg.damping
        for geom_kwargs in (
            dict(name="dummy_mass_rod", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                 fromto=[0.0, 0.0, 0.0, 0.0, 0.0, -cfg.length], size=[0.002, 0.0, 0.0]),
            dict(name="dummy_mass_ball", type=mujoco.mjtGeom.mjGEOM_SPHERE, pos=[0.0, 0.0, -cfg.length],
                 size=[SPHERE_RADIUS, 0.0, 0.0]),
        ):
            g = body.add_geom(**geom_kwargs)
            g.contype = 0
            g.conaffinity = 0
            g.group = 2
            g.density = 0.0
            g.mass = 0.0
            g.rgba = [0.8, 0.6, 0.1, 1.0]
        body.add_site(name="dummy_mass", pos=[0.0, 0.0, -cfg.length])

    return modify


def swing_angle(px: float, py: float, pz: float, ox: float, oy: float, oz: float) -> float:
    """Angle (rad) from the downward vertical of the rod from the joint (ox, oy, oz) to the mass (px, py, pz)."""
    dx, dy, dz = px - ox, py - oy, pz - oz
    return math.acos(max(-1.0, min(1.0, -dz / math.sqrt(dx * dx + dy * dy + dz * dz))))


class DummyMass:
    """Runtime handle: sets the initial swing, reads position, swing angle and joint orientation."""

    columns = ("dummy.x", "dummy.y", "dummy.z", "dummy.swing") + QUAT_COLUMNS

    def __init__(self, cfg: DummyMassConfig, model: mujoco.MjModel, seed: int) -> None:
        self.cfg = cfg
        j = model.joint(JOINT)
        self.qpos_adr = int(j.qposadr[0])
        self.site = model.site("dummy_mass").id
        self.body = model.body("dummy_mass").id
        az = stream(seed, STREAM_DUMMY_MASS).uniform(0.0, 2 * math.pi) if cfg.random_azimuth \
            else math.radians(cfg.azimuth_deg)
        self.azimuth = float(az)
        a = math.radians(cfg.initial_swing_deg)
        # tilt by a about the horizontal axis n = (sin az, -cos az, 0): the mass (at -z) moves
        # towards (cos az, sin az, 0), i.e. towards the front rotor (+x) for az = 0
        self.quat0 = np.array([math.cos(a / 2), math.sin(a / 2) * math.sin(az),
                               -math.sin(a / 2) * math.cos(az), 0.0])

    def reset(self, data: mujoco.MjData) -> None:
        data.qpos[self.qpos_adr:self.qpos_adr + 4] = self.quat0

    def sample(self, data: mujoco.MjData) -> tuple[float, ...]:
        """The row of :attr:`columns`: (x, y, z) of the mass in the world (m), its swing from
        the vertical (rad) and the ball joint's quaternion (w, x, y, z; needs ``mj_kinematics``
        of this ``qpos`` for the first four)."""
        p = data.site_xpos[self.site].tolist()
        o = data.xpos[self.body].tolist()
        a = self.qpos_adr
        return (p[0], p[1], p[2], swing_angle(*p, *o), *data.qpos[a:a + 4].tolist())
