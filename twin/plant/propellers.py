"""Spinning propellers for the sinks: blade angles from the rotor speeds, a blur disc when fast.

Each rotor body of the model (``front_rotor``, ``back_rotor``) carries a propeller body
(``front_prop``, ``back_prop``) with two blade geoms and a ``*_blur`` disc. The propellers
are visual only (no mass, no contacts), so how they are posed never changes the physics.

:meth:`PropellerMotion.apply` poses them at a time ``t`` before ``mj_kinematics``, through
the model and data that every reader of MuJoCo poses sees (``mujoco.Renderer``, mjviser,
a log writer reading ``xpos``/``xquat`` or ``geom_xpos``/``geom_xmat``):

* angle: in rig mode the rotor hinge exists (``front_spin``, ``back_spin``), and its
  ``qpos`` is set to the integral of the rotor speed; in Table-1 mode the propeller body is
  welded to the rotor, and its ``body_quat`` turns about the rotor axis by that angle;
* blur: above :data:`BLUR_START_RAD_S` the blades fade and the disc appears (its
  ``geom_rgba`` alpha), fully at :data:`BLUR_FULL_RAD_S`, as the eye sees a fast propeller.

Rotor speed w, rad/s: the logged rotor speed in rig mode (``rotor.front_speed``,
``rotor.back_speed``); in Table-1 mode the motor-lag state (``act.front``, ``act.back``,
the lagged voltage, V) mapped through the steady speed-voltage curve measured on a real
Aero's open-loop logs (:data:`SPEED_CURVE_V`, :data:`SPEED_CURVE_RAD_S`; odd in the voltage,
extended linearly beyond 18 V).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

__all__ = ["PropellerMotion", "speed_of_voltage", "spin_angles", "blur_fraction", "SPEED_CURVE_V",
           "SPEED_CURVE_RAD_S", "BLUR_START_RAD_S", "BLUR_FULL_RAD_S", "ROTORS", "SPIN_SIGN", "blur_alphas"]

ROTORS = ("front", "back")
SPEED_CURVE_V = (0.0, 1.0, 2.0, 5.0, 10.0, 18.0)
"""Motor voltages of the measured steady rotor speeds, V."""
SPEED_CURVE_RAD_S = (0.0, 12.0, 40.0, 102.0, 183.0, 300.0)
"""Steady rotor speeds at :data:`SPEED_CURVE_V`, rad/s (a real Aero's open-loop logs;
the dead zone below about 1-2 V and the concave curve above it)."""
BLUR_START_RAD_S = 30.0
"""Rotor speed where the blades start to blur into a disc, rad/s (about 5 rev/s)."""
BLUR_FULL_RAD_S = 90.0
"""Rotor speed where only the disc and a shadow of the blades remain, rad/s."""
_BLADE_ALPHA_BLURRED = 0.2
_DISC_ALPHA = 0.45
SPIN_SIGN = {"front": 1.0, "back": -1.0}
"""Spin direction of each propeller about its rotor's z (thrust) axis: the back rotor spins
against its thrust axis, as in twin/plant/rotor.py (spin directions)."""


def speed_of_voltage(volts: np.ndarray) -> np.ndarray:
    """Steady rotor speed, rad/s, at the motor voltage ``volts`` (V): the measured curve,
    odd in the voltage, extended beyond its last point with its last slope."""
    v = np.abs(np.asarray(volts, dtype=float))
    w = np.interp(v, SPEED_CURVE_V, SPEED_CURVE_RAD_S)
    slope = (SPEED_CURVE_RAD_S[-1] - SPEED_CURVE_RAD_S[-2]) / (SPEED_CURVE_V[-1] - SPEED_CURVE_V[-2])
    w = np.where(v > SPEED_CURVE_V[-1], SPEED_CURVE_RAD_S[-1] + slope * (v - SPEED_CURVE_V[-1]), w)
    return np.sign(volts) * w


def spin_angles(t: np.ndarray, speed: np.ndarray) -> np.ndarray:
    """Rotor angle, rad, at the times ``t`` (s): the trapezoidal integral of ``speed`` (rad/s)
    from ``t[0]``, where the angle is 0."""
    t, speed = np.asarray(t, dtype=float), np.asarray(speed, dtype=float)
    steps = 0.5 * (speed[1:] + speed[:-1]) * np.diff(t)
    return np.concatenate(([0.0], np.cumsum(steps)))


def blur_fraction(speed: float | np.ndarray) -> float | np.ndarray:
    """0 below :data:`BLUR_START_RAD_S`, 1 above :data:`BLUR_FULL_RAD_S`, linear between
    (``speed`` in rad/s; a float for a number, an array for an array)."""
    a = np.clip((np.abs(speed) - BLUR_START_RAD_S) / (BLUR_FULL_RAD_S - BLUR_START_RAD_S), 0.0, 1.0)
    return float(a) if np.ndim(a) == 0 else a


def blur_alphas(blur: float, blade_alpha: np.ndarray) -> tuple[np.ndarray, float]:
    """Alpha of the blades (their alpha as built: ``blade_alpha``) and of the disc at the
    blur fraction ``blur`` (:func:`blur_fraction`)."""
    return blade_alpha + blur * (_BLADE_ALPHA_BLURRED - blade_alpha), blur * _DISC_ALPHA


@dataclass(frozen=True)
class _Propeller:
    body: int                 # the propeller body
    spin_qpos: int | None     # qpos address of the rotor hinge (rig mode), else None
    rest_quat: np.ndarray     # body_quat of the propeller body as built
    blades: tuple[int, ...]   # blade geoms
    disc: int                 # blur disc geom
    sign: float               # spin direction about the rotor's z axis


class PropellerMotion:
    """The propellers of one model driven by one run's rotor speeds.

    Args:
        model: the model (it must have the ``*_prop`` bodies and ``*_blur`` geoms).
        t: tick times, s, shape (n,).
        speeds: rotor speed of ``front`` and ``back``, rad/s, each shape (n,).
    """

    def __init__(self, model: mujoco.MjModel, t: np.ndarray, speeds: dict[str, np.ndarray]) -> None:
        self.t = np.asarray(t, dtype=float)
        self.speeds = {r: np.asarray(speeds[r], dtype=float) for r in ROTORS}
        self.angles = {r: spin_angles(self.t, self.speeds[r]) for r in ROTORS}
        self._props = {r: _find(model, r) for r in ROTORS}
        self._blade_alpha = {r: model.geom_rgba[list(p.blades), 3].copy() for r, p in self._props.items()}

    @classmethod
    def from_log(cls, model: mujoco.MjModel, t: np.ndarray,
                 column: Callable[[str], np.ndarray | None]) -> "PropellerMotion | None":
        """From a log's columns (``column(name)`` is None when the log lacks it): the rotor
        speeds of rig mode, else the motor-lag states of Table-1 mode; None when the model
        has no propellers or the log neither."""
        if not all(_has_body(model, f"{r}_prop") for r in ROTORS):
            return None
        rig = {r: column(f"rotor.{r}_speed") for r in ROTORS}
        if all(v is not None for v in rig.values()):
            return cls(model, t, rig)
        lag = {r: column(f"act.{r}") for r in ROTORS}
        if all(v is not None for v in lag.values()):
            return cls(model, t, {r: speed_of_voltage(v) for r, v in lag.items()})
        return None

    def speed_at(self, rotor: str, t: float) -> float:
        """Rotor speed at ``t`` (s), rad/s, linear between ticks."""
        return float(np.interp(t, self.t, self.speeds[rotor]))

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, t: float) -> None:
        """Pose the propellers at ``t`` (s) in ``model``/``data``; call ``mj_kinematics`` after."""
        for rotor, prop in self._props.items():
            angle = float(np.interp(t, self.t, self.angles[rotor]))
            if prop.spin_qpos is not None:
                data.qpos[prop.spin_qpos] = angle
            else:
                turn = np.array([np.cos(0.5 * angle), 0.0, 0.0, prop.sign * np.sin(0.5 * angle)])
                mujoco.mju_mulQuat(model.body_quat[prop.body], prop.rest_quat, turn)
            blades, disc = blur_alphas(blur_fraction(self.speed_at(rotor, t)), self._blade_alpha[rotor])
            model.geom_rgba[list(prop.blades), 3] = blades
            model.geom_rgba[prop.disc, 3] = disc


def _has_body(model: mujoco.MjModel, name: str) -> bool:
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, name) >= 0


def _find(model: mujoco.MjModel, rotor: str) -> _Propeller:
    body = model.body(f"{rotor}_prop").id
    disc = model.geom(f"{rotor}_blur").id
    blades = tuple(g for g in range(model.ngeom)
                   if model.geom_bodyid[g] == body and model.geom(g).name.startswith(f"{rotor}_blade"))
    hinge = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{rotor}_spin")
    spin_qpos = int(model.jnt_qposadr[hinge]) if hinge >= 0 else None
    return _Propeller(body, spin_qpos, model.body_quat[body].copy(), blades, disc, SPIN_SIGN[rotor])
