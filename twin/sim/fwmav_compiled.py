"""The compiled physics step of the four-wing MAV: actuators and aerodynamics in one C callback.

:func:`callback_pointer` is a numba ``cfunc`` for ``mujoco.set_mjcb_control`` that does, in
every ``mj_step``, what the Python path (:mod:`twin.sim.fwmav_run` with
:class:`twin.plant.fwmav.physics.AeroForces`) does around and inside it:

1. the servo (delta_e) and the two motors (mean and differential flapping frequency, each a
   lag behind a delay) advance one physics step on the commands the host wrote into
   userdata, and write ``ctrl`` (clipped to [-1, 1] where the Python path clips);
2. the cycle-averaged wrench (eqs. 4-16) plus the flapping wrench at the current phase goes to
   ``qfrc_applied`` of the free joint;
3. the phase advances by ``2 pi f dt`` (kept for the wrench of any later call at the same time).

The arithmetic is the plain functions of :mod:`twin.plant.fwmav.aero` and
:mod:`twin.plant.fwmav.actuators`, compiled as they are (one source for both paths). The
callback reads its state from ``mjData.userdata`` (layout: the constants below; the host
writes the addresses of the body's rows of ``xmat``, ``qvel`` and ``qfrc_applied`` and of
``ctrl``), so each run has its own state and the cfunc is cached on disk once for all
(``cache=True``). Steps happen on the first call at each new ``time`` after :func:`arm`; a
``mj_forward`` at an already stepped time (or before arming) only re-applies the wrench.
"""

from __future__ import annotations

import hashlib
import math
import sys
import types
from pathlib import Path

import mujoco
from numba import cfunc, njit
from numba.core import types as nbtypes

from twin.core.mjdata_layout import checked_offsets
from twin.core.pointers import f64_at, i64_at
from twin.plant.fwmav import actuators as _actuators
from twin.plant.fwmav import aero as _aero
from twin.plant.fwmav.actuators import Motor, Servo
from twin.plant.fwmav.model import BODY, ROOT_JOINT

__all__ = ["userdata_size", "callback_pointer", "pack", "arm", "set_commands", "phase"]

(PTR_XMAT, PTR_QVEL, PTR_CTRL, PTR_QFRC, MAGIC, ARMED, FLAPPING, DT, PHASE, PHASE_USED, LAST_TIME,
 CMD_F, CMD_E, CMD_DF, CMD_YAW, SERVO_A, SERVO_X, MOTOR_ALPHA, MOTOR_F_Y, MOTOR_DF_Y, N_DELAY, HEAD_F, HEAD_DF,
 COEF) = (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 21, 23, 24, 25, 26, 27, 28, 29)
"""Offsets in userdata: SERVO_A holds (a, b, c, d, b0, b1), SERVO_X (position, rate); the
coefficients of :func:`twin.plant.fwmav.aero.coefficients` from COEF, then the two delay rings."""
RING = COEF + _aero.N_COEFFICIENTS
MAGIC_VALUE = 20250613.0
MODULES = ("twin.plant.fwmav.aero", "twin.plant.fwmav.actuators")
"""The modules whose plain functions the callback compiles (their files make the cache digest)."""
_JITTED: dict = {}


def userdata_size(n_delay: int) -> int:
    """userdata doubles for motors of ``n_delay`` steps of delay."""
    return RING + 2 * n_delay


def _jitted(fn: types.FunctionType):
    """A numba dispatcher (inlined into its callers) of the plain function ``fn``, the plain
    functions of :data:`MODULES` it calls compiled the same way."""
    if fn not in _JITTED:
        glob = dict(fn.__globals__)
        for name in fn.__code__.co_names:
            obj = glob.get(name)
            if isinstance(obj, types.FunctionType) and obj.__module__ in MODULES:
                glob[name] = _jitted(obj)
        clone = types.FunctionType(fn.__code__, glob, fn.__name__, fn.__defaults__, fn.__closure__)
        clone.__qualname__, clone.__module__ = fn.__qualname__, fn.__module__
        _JITTED[fn] = njit(inline="always", error_model="numpy", nogil=True)(clone)
    return _JITTED[fn]


wrench, flap_wrench, advance_phase = (_jitted(f) for f in (_aero.wrench, _aero.flap_wrench, _aero.advance_phase))
servo_step, lag_step, delay_step = (_jitted(f) for f in (_actuators.servo_step, _actuators.lag_step,
                                                         _actuators.delay_step))


def _digest() -> str:
    h = hashlib.sha256()
    for name in MODULES + (__name__,):
        h.update(Path(sys.modules[name].__file__).read_bytes())
    return h.hexdigest()


def _make_callback(digest: str, o_time: int, o_ud: int, o_nud: int):
    """``void mjcb_control(const mjModel* m, mjData* d)`` over the byte offsets of mjData.time,
    mjData.userdata and mjModel.nuserdata (a closure over them and ``digest``: numba's cache key)."""

    def mjcb_control(m, d):  # pragma: no cover - runs as C
        _ = digest
        if i64_at(m + o_nud) < RING:
            return
        udp = i64_at(d + o_ud)
        ud = f64_at(udp, RING)
        if ud[MAGIC] != MAGIC_VALUE:
            return
        nd = int(ud[N_DELAY])
        ud = f64_at(udp, RING + 2 * nd)
        ctrl = f64_at(int(ud[PTR_CTRL]), 4)
        now = f64_at(d + o_time, 1)[0]
        if ud[ARMED] != 0.0 and now != ud[LAST_TIME]:
            ud[LAST_TIME] = now
            u_f, u_df = ud[CMD_F], ud[CMD_DF]
            if nd:
                u_f, head = delay_step(ud[RING:RING + nd], int(ud[HEAD_F]), u_f)
                ud[HEAD_F] = head
                u_df, head = delay_step(ud[RING + nd:RING + 2 * nd], int(ud[HEAD_DF]), u_df)
                ud[HEAD_DF] = head
            ud[MOTOR_F_Y] = lag_step(ud[MOTOR_ALPHA], ud[MOTOR_F_Y], u_f)
            ud[MOTOR_DF_Y] = lag_step(ud[MOTOR_ALPHA], ud[MOTOR_DF_Y], u_df)
            a = SERVO_A
            x0, x1 = servo_step(ud[a], ud[a + 1], ud[a + 2], ud[a + 3], ud[a + 4], ud[a + 5],
                                ud[SERVO_X], ud[SERVO_X + 1], ud[CMD_E])
            ud[SERVO_X], ud[SERVO_X + 1] = x0, x1
            ctrl[0] = ud[MOTOR_F_Y]
            ctrl[1] = max(-1.0, min(1.0, x0))
            ctrl[2] = max(-1.0, min(1.0, ud[MOTOR_DF_Y]))
            ctrl[3] = ud[CMD_YAW]
            ud[PHASE_USED] = ud[PHASE]
            ud[PHASE] = advance_phase(ud[PHASE], ctrl[0], ud[DT])
        R = f64_at(int(ud[PTR_XMAT]), 9)
        vel = f64_at(int(ud[PTR_QVEL]), 6)
        vx, vy, vz, wx, wy, wz = vel[0], vel[1], vel[2], vel[3], vel[4], vel[5]
        bx = R[0] * vx + R[3] * vy + R[6] * vz
        by = R[1] * vx + R[4] * vy + R[7] * vz
        bz = R[2] * vx + R[5] * vy + R[8] * vz
        c = ud[COEF:RING]
        fx, fy, fz, mx, my, mz = wrench(c, bx, -by, -bz, -wy, -wz, ctrl[0], ctrl[1], ctrl[2], ctrl[3])
        if ud[FLAPPING] != 0.0:
            ff, mf = flap_wrench(c, ud[PHASE_USED])
            fz += ff
            my += mf
        fy, fz, my, mz = -fy, -fz, -my, -mz
        q = f64_at(int(ud[PTR_QFRC]), 6)
        q[0] = R[0] * fx + R[1] * fy + R[2] * fz
        q[1] = R[3] * fx + R[4] * fy + R[5] * fz
        q[2] = R[6] * fx + R[7] * fy + R[8] * fz
        q[3], q[4], q[5] = mx, my, mz

    return mjcb_control


_CALLBACK = None


def callback_pointer():
    """The C callback (a ctypes function pointer for :func:`twin.core.callback.control_callback`),
    compiled or loaded from numba's disk cache once per process."""
    global _CALLBACK
    if _CALLBACK is None:
        off = checked_offsets()
        _CALLBACK = cfunc(nbtypes.void(nbtypes.intp, nbtypes.intp), cache=True, error_model="numpy", nogil=True)(
            _make_callback(_digest(), off.time, off.userdata, off.model_nuserdata))
    return _CALLBACK.ctypes


def pack(model: mujoco.MjModel, data: mujoco.MjData, coefficients, *, flapping: bool, servo: Servo, motor_f: Motor,
         motor_df: Motor) -> None:
    """Write the run's state into ``data.userdata`` (the model needs :func:`userdata_size` of it): the
    addresses, the coefficients, the actuators' discretisation and state, phase 0, not armed."""
    nd = motor_f.n_delay
    if motor_df.n_delay != nd or motor_df.alpha != motor_f.alpha:
        raise ValueError("compiled flight: both motors need the same lag and delay")
    ud = data.userdata
    if ud.size < userdata_size(nd):
        raise ValueError(f"compiled flight: the model has {ud.size} userdata, needs {userdata_size(nd)}")
    body, dof = model.body(BODY).id, int(model.joint(ROOT_JOINT).dofadr[0])
    ud[:] = 0.0
    ud[PTR_XMAT] = data.xmat.ctypes.data + 9 * 8 * body
    ud[PTR_QVEL] = data.qvel.ctypes.data + 8 * dof
    ud[PTR_CTRL] = data.ctrl.ctypes.data
    ud[PTR_QFRC] = data.qfrc_applied.ctypes.data + 8 * dof
    ud[FLAPPING] = 1.0 if flapping else 0.0
    ud[DT] = model.opt.timestep
    ud[LAST_TIME] = math.nan
    (a, b), (c, d) = servo.ad
    ud[SERVO_A:SERVO_A + 6] = (a, b, c, d, servo.bd[0], servo.bd[1])
    ud[SERVO_X:SERVO_X + 2] = servo.x
    ud[MOTOR_ALPHA] = motor_f.alpha
    ud[MOTOR_F_Y], ud[MOTOR_DF_Y] = motor_f.y, motor_df.y
    ud[N_DELAY], ud[HEAD_F], ud[HEAD_DF] = nd, motor_f.head, motor_df.head
    ud[COEF:RING] = coefficients
    ud[RING:RING + nd] = motor_f.ring
    ud[RING + nd:RING + 2 * nd] = motor_df.ring
    ud[CMD_F], ud[CMD_E], ud[CMD_DF], ud[CMD_YAW] = data.ctrl[0], servo.y, motor_df.y, data.ctrl[3]
    ud[MAGIC] = MAGIC_VALUE


def arm(data: mujoco.MjData) -> None:
    """From now on, the first callback at each new time steps the actuators and the phase."""
    data.userdata[ARMED] = 1.0


def set_commands(data: mujoco.MjData, f_hz: float, delta_e: float, delta_f: float, yaw: float) -> None:
    """The actuators' commands for the next steps: mean flapping frequency (Hz), delta_e, delta_f, yaw."""
    ud = data.userdata
    ud[CMD_F], ud[CMD_E], ud[CMD_DF], ud[CMD_YAW] = f_hz, delta_e, delta_f, yaw


def phase(data: mujoco.MjData) -> float:
    """The flapping phase after the last step, rad."""
    return float(data.userdata[PHASE])

