"""Rig physics of the rotors (``plant.rotor: rig``): DC motors, w|w| thrust and drag.

Each rotor (motor rotor + propeller) is a body on its own hinge (``front_spin``,
``back_spin``) whose speed w (rad/s) is a MuJoCo state, so its inertia ``Jr`` gives the
spin-up reaction torque on the arm and the gyroscopic torques from the engine. Per rotor:

==================  ===============================================================
actuator            force
==================  ===============================================================
``front_motor``     DC motor on the spin hinge: tau = (Km/Rm) V - (Km^2/Rm) w, i.e.
                    MuJoCo's affine gain/bias (``gainprm[0] = Km/Rm``, ``biasprm[2] =
                    -Km^2/Rm``); joint damping ``Dr`` and ``frictionloss`` ``Cr`` (the
                    stiction that makes the dead zone below Cr Rm/Km volts)
``front_thrust``    thrust kT w|w| along the rotor axis (site transmission on the rotor)
``front_drag``      drag torque kQ w|w| about the spin axis, opposing the spin: an
                    external torque on the rotor, so in steady state the whole body
                    feels it (the cross coupling Kyp / Kpy of Table 1)
==================  ===============================================================

The thrust and drag actuators have ``biastype="user"``: MuJoCo asks
:func:`aero_bias` for their force at every evaluation of the dynamics (each RK4 stage,
every ``mj_forward``, inside ``mujoco.rollout`` too), from the rotor speed of that
stage. This is why the w|w| law lives in the model rather than in the control callback:
it is physics, a pure function of the state, right under every integrator and every
caller that steps the model, with no state of its own. ``biasprm`` carries the law's
numbers: ``[k_fwd, k_rev, spin dof address]``. :func:`rotor_load` is the law itself, a
plain function of numbers that a compiled kernel can call as it is.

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
from collections.abc import Iterator
from contextlib import contextmanager

import mujoco

__all__ = ["rotor_load", "aero_bias", "compiled_bias", "install", "set_aside", "rotor_dofs", "rotor_columns", "ROTORS",
           "SPIN_JOINTS", "SPEED_SENSORS", "SPEED_COLUMNS"]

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


def aero_bias(m: mujoco.MjModel, d: mujoco.MjData, i: int) -> float:
    """``mjcb_act_bias``: the force of user-bias actuator ``i`` (see the module docstring)."""
    p = m.actuator_biasprm[i]
    return rotor_load(d.qvel[int(p[2])], p[0], p[1])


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
        off_prm, off_qvel = off.model_actuator_biasprm, off.qvel
        load = njit(rotor_load)
        row = 8 * mujoco.mjNBIAS  # bytes per actuator in actuator_biasprm

        @cfunc(types.float64(types.intp, types.intp, types.int32), error_model="numpy")
        def bias(m, d, i):  # pragma: no cover - runs as C
            prm = f64_at(i64_at(m + off_prm) + row * i, 3)
            omega = f64_at(i64_at(d + off_qvel) + 8 * int(prm[2]), 1)[0]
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
