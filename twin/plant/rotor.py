"""Rig physics of the rotors (``plant.rotor: rig``): DC motors, w|w| thrust and drag.

Each rotor (motor rotor + propeller) is a body on its own hinge (``front_spin``,
``back_spin``) whose speed w (rad/s) is a MuJoCo state, so its inertia ``Jr`` gives the
spin-up reaction torque on the arm and the gyroscopic torques from the engine. Per rotor:

==================  ===============================================================
actuator            force
==================  ===============================================================
``front_motor``     DC motor on the spin hinge (:func:`motor_torque`): the current
                    i = (V - Km w) / Rm clipped to the amplifier's +-I_max, torque Km i;
                    joint damping ``Dr`` and ``frictionloss`` ``Cr`` (the breakaway
                    friction: the rotor sticks below Cr Rm/Km volts), and the Stribeck
                    relief (Cr - Cr_slide)(1 - exp(-(w/w_s)^2)) sign(w) that lowers the
                    sliding friction to Cr_slide at speed
``front_thrust``    thrust kT w|w| along the rotor axis (site transmission on the rotor)
``front_drag``      drag torque kQ w|w| about the spin axis, opposing the spin: an
                    external torque on the rotor, so in steady state the whole body
                    feels it (the cross coupling Kyp / Kpy of Table 1)
==================  ===============================================================

The motor, thrust and drag actuators have ``biastype="user"`` (gain 0): MuJoCo asks
:func:`aero_bias` for their force at every evaluation of the dynamics (each RK4 stage,
every ``mj_forward``, inside ``mujoco.rollout`` too), from the rotor speed of that
stage. This is why the w|w| law lives in the model rather than in the control callback:
it is physics, a pure function of the state, right under every integrator and every
caller that steps the model, with no state of its own. ``biasprm`` carries the law's
numbers: ``[k_fwd, k_rev, spin dof address, 0]`` for thrust and drag, ``[Km, Rm, spin dof
address, 1, I_max, Cr - Cr_slide, w_s, v_max]`` for a motor (which also reads its own
``ctrl``, the volts, clipped to +-v_max). :func:`rotor_load` and :func:`motor_torque` are
the laws themselves, plain functions of numbers that a compiled kernel can call as they are.

The callback is process-global (``mujoco.set_mjcb_act_bias``); :func:`install` puts it in
place when a rig model is built and refuses to replace another one (MuJoCo's compiler
cannot call a Python act-bias callback: models compile with it set aside). What it
installs is :func:`compiled_bias`, a numba ``cfunc`` of the same law (GIL-free, 4x faster
than the Python :func:`aero_bias`, which stays as the reference the tests compare it
with): it reads ``mjModel.actuator_biasprm`` and ``mjData.qvel`` through their pointers,
at the offsets of :mod:`twin.core.mjdata_layout` (no memory scan). It is stateless and
GIL-free, so several rig models in one process share it safely, and it runs inside
``mujoco.batch`` and ``mujoco.rollout`` threads: the compiled backend runs rig mode too
(the rotor speeds are logged by the kernel, :func:`twin.sim.kernels.tick.begin`).

Spin directions (positive volts give positive w): the front rotor spins about +z of the
arm, the back rotor about +y of the arm (the opposite of its thrust axis, the pitch axis
-y), so that, as on the real rig, + front volts raise pitch and turn yaw negative, + back
volts raise pitch and turn yaw positive.
"""

from __future__ import annotations

import ctypes
import math
from collections.abc import Iterator
from contextlib import contextmanager

import mujoco
import numpy as np

__all__ = ["rotor_load", "motor_torque", "actuator_bias", "MOTOR_LAW", "aero_bias", "compiled_bias", "install",
           "set_aside", "rotor_dofs", "rotor_columns", "rotor_constants", "speed_history", "ROTORS", "SPIN_JOINTS", "SPEED_SENSORS", "SPEED_COLUMNS"]

ROTORS = ("front", "back")
SPIN_JOINTS = {"front": "front_spin", "back": "back_spin"}
"""Hinge of each rotor (its qvel is the rotor speed w, rad/s)."""
SPEED_SENSORS = {"front": "front_rotor_speed", "back": "back_rotor_speed"}
"""jointvel sensors of the rotor speeds (rad/s)."""
SPEED_COLUMNS = ("rotor.front_speed", "rotor.back_speed")
"""Recording columns of the rotor speeds (rad/s), logged on ``/aero2/rotor``."""


def rotor_load(omega: float, k_fwd: float, k_rev: float) -> float:
    """k w|w| with k = k_fwd for w >= 0 and k_rev for w < 0 (thrust N, or drag N m).

    Args:
        omega: rotor speed w, rad/s.
        k_fwd: coefficient for forward spin (N s^2/rad^2 or N m s^2/rad^2).
        k_rev: coefficient for reverse spin.
    """
    return (k_fwd if omega >= 0.0 else k_rev) * omega * abs(omega)


MOTOR_LAW = 1.0
"""``biasprm[3]`` of a motor actuator (0: a thrust or drag actuator)."""


def motor_torque(volts: float, omega: float, Km: float, Rm: float, i_max: float, relief: float,
                 w_s: float, v_max: float) -> float:
    """Torque of a DC motor on its rotor, N m, with the Stribeck relief of its friction.

    Args:
        volts: commanded voltage, V (clipped to +-``v_max``).
        omega: rotor speed w, rad/s.
        Km: torque constant = back-EMF constant, N m/A.
        Rm: armature resistance, Ohm.
        i_max: amplifier current limit, A (0: none).
        relief: Cr - Cr_slide, N m: how much the friction falls from breakaway to sliding.
        w_s: Stribeck speed, rad/s.
        v_max: amplifier voltage limit, V.

    Returns:
        Km clip((V - Km w) / Rm, +-i_max) + relief (1 - exp(-(w/w_s)^2)) sign(w).
    """
    v = min(max(volts, -v_max), v_max)
    current = (v - Km * omega) / Rm
    if i_max > 0.0:
        current = min(max(current, -i_max), i_max)
    stribeck = relief * (1.0 - math.exp(-(omega / w_s) ** 2))
    return Km * current + (stribeck if omega >= 0.0 else -stribeck)


def actuator_bias(p0: float, p1: float, p3: float, p4: float, p5: float, p6: float, p7: float,
                  omega: float, ctrl: float) -> float:
    """The force of one rig actuator from its ``biasprm`` (p0, p1, p3 .. p7), rotor speed and ctrl."""
    if p3 == MOTOR_LAW:
        return motor_torque(ctrl, omega, p0, p1, p4, p5, p6, p7)
    return rotor_load(omega, p0, p1)


def aero_bias(m: mujoco.MjModel, d: mujoco.MjData, i: int) -> float:
    """``mjcb_act_bias``: the force of user-bias actuator ``i`` (see the module docstring)."""
    p = m.actuator_biasprm[i]
    return actuator_bias(p[0], p[1], p[3], p[4], p[5], p[6], p[7], d.qvel[int(p[2])], d.ctrl[i])


_COMPILED = None


def compiled_bias():
    """The numba ``cfunc`` of :func:`aero_bias` (built once per process; its ``.ctypes``
    is what :func:`install` gives MuJoCo). It reads ``mjModel.actuator_biasprm`` and
    ``mjData.qvel`` through their pointers, at the struct offsets of
    :func:`twin.core.mjdata_layout.checked_offsets` (declared layout, checked once), with the
    pointer helpers of :mod:`twin.core.pointers`."""
    global _COMPILED
    if _COMPILED is None:
        from numba import cfunc, njit, types

        from twin.core.pointers import f64_at, i64_at
        from twin.core.mjdata_layout import checked_offsets

        off = checked_offsets()
        off_prm, off_qvel, off_ctrl = off.model_actuator_biasprm, off.qvel, off.ctrl
        load, motor = njit(rotor_load), njit(motor_torque)
        row = 8 * mujoco.mjNBIAS  # bytes per actuator in actuator_biasprm

        @cfunc(types.float64(types.intp, types.intp, types.int32), error_model="numpy")
        def bias(m, d, i):  # pragma: no cover - runs as C
            prm = f64_at(i64_at(m + off_prm) + row * i, 8)
            omega = f64_at(i64_at(d + off_qvel) + 8 * int(prm[2]), 1)[0]
            ctrl = f64_at(i64_at(d + off_ctrl) + 8 * i, 1)[0]
            if prm[3] == MOTOR_LAW:  # the dispatch of actuator_bias
                return motor(ctrl, omega, prm[0], prm[1], prm[4], prm[5], prm[6], prm[7])
            return load(omega, prm[0], prm[1])

        _COMPILED = bias
    return _COMPILED


def install() -> None:
    """Make :func:`compiled_bias` MuJoCo's act-bias callback (once per process).

    Raises:
        RuntimeError: another act-bias callback is installed (it would compute the rotor
            forces of rig models wrongly).
    """
    ours = compiled_bias().ctypes
    current = mujoco.get_mjcb_act_bias()
    if current is None:
        mujoco.set_mjcb_act_bias(ours)
    elif not (isinstance(current, ctypes._CFuncPtr) and ctypes.cast(current, ctypes.c_void_p).value
              == ctypes.cast(ours, ctypes.c_void_p).value):
        raise RuntimeError("rig mode needs mjcb_act_bias, but another callback is installed there")


@contextmanager
def set_aside() -> Iterator[None]:
    """No act-bias callback inside the block (compiling a spec); the previous one after."""
    previous = mujoco.get_mjcb_act_bias()
    mujoco.set_mjcb_act_bias(None)
    try:
        yield
    finally:
        mujoco.set_mjcb_act_bias(previous)


def rotor_dofs(model: mujoco.MjModel) -> tuple[int, int] | tuple[()]:
    """qvel addresses of the front and back spin hinges; () for a Table-1 model."""
    names = {model.joint(j).name for j in range(model.njnt)}
    if SPIN_JOINTS["front"] not in names:
        return ()
    return tuple(int(model.joint(SPIN_JOINTS[r]).dofadr[0]) for r in ROTORS)


def rotor_columns(model: mujoco.MjModel) -> tuple[str, ...]:
    """:data:`SPEED_COLUMNS` for a rig model, () for a Table-1 model."""
    return SPEED_COLUMNS if rotor_dofs(model) else ()


def rotor_constants(params, which: str) -> tuple[float, ...]:
    """The numbers :func:`speed_history` needs for rotor ``which`` of a :class:`PlantParams`:
    ``(Km, Rm, I_max, Cr, Cr_slide, w_stribeck, v_max, Dr, kQ_fwd, kQ_rev, Jr)`` (the back
    rotor's drag scaled by ``back_kQ_ratio``)."""
    drag = params.back_kQ_ratio if which == "back" else 1.0
    return (params.Km, params.Rm, params.I_max, params.Cr, params.Cr_slide, params.w_stribeck, params.v_max,
            params.Dr, drag * params.kQ_fwd, drag * params.kQ_rev, params.Jr)


def _speed_loop(load, motor):
    """The loop of :func:`speed_history` over the laws ``load`` and ``motor`` (plain or compiled)."""

    def loop(volts, dt, w0, Km, Rm, i_max, Cr, Cr_slide, w_s, v_max, Dr, kq_fwd, kq_rev, Jr):
        out = np.empty(len(volts))
        w = w0
        relief = Cr - Cr_slide
        for k in range(len(volts)):
            out[k] = w
            drive = motor(volts[k], w, Km, Rm, i_max, relief, w_s, v_max) - Dr * w - load(w, kq_fwd, kq_rev)
            if w == 0.0:
                if abs(drive) <= Cr:
                    continue  # stuck: the breakaway friction holds it
                friction = Cr if drive > 0.0 else -Cr
            else:
                friction = Cr if w > 0.0 else -Cr
            w_next = w + dt * (drive - friction) / Jr
            w = 0.0 if w_next * w < 0.0 else w_next  # friction stops it; it does not reverse it
        return out

    return loop


_SPEED_HISTORY = None


def speed_history(volts: np.ndarray, dt: float, constants: tuple[float, ...], w0: float = 0.0) -> np.ndarray:
    """Rotor speed at every step of a voltage history, rad/s: the rotor alone (its motor,
    friction and drag as in the model), semi-explicit Euler at ``dt``; the arm's motion
    (gyroscopic terms) is left out. It estimates the unmeasured rotor speeds at the start of
    a prediction window from the voltages played before it (compiled with numba once per
    process).

    Args:
        volts: volts at each step (n,), V.
        dt: step, s.
        constants: :func:`rotor_constants`.
        w0: speed at step 0, rad/s.

    Returns:
        (n,) speeds, entry k at the start of step k.
    """
    global _SPEED_HISTORY
    if _SPEED_HISTORY is None:
        from numba import njit

        _SPEED_HISTORY = njit(_speed_loop(njit(rotor_load), njit(motor_torque)))
    return _SPEED_HISTORY(np.ascontiguousarray(volts, dtype=np.float64), float(dt), float(w0), *constants)
