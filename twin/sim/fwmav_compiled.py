"""The compiled flight of the four-wing MAV: the whole physics step and controller tick in one C callback.

:func:`callback_pointer` is a numba ``cfunc`` for ``mujoco.set_mjcb_control`` that does, in
every ``mj_step``, what the Python path (:class:`twin.sim.fwmav_run.Flight` with
:class:`twin.plant.fwmav.physics.AeroForces`) does around and inside it, in its order:

1. every ``ctrl_every`` steps, the controller tick: the onboard estimate (the body's attitude
   and gyro of the previous step's ``mj_forward``, the noise drawn by the host beforehand from
   the run's generator, the latency ring), the target filter and the outer loop (every
   ``outer_every`` ticks), the two attitude axes (observer, law), the clip and the notch,
   and the recording row;
2. the servo (delta_e) and the two motors (a lag behind a delay) advance one step on the
   tick's commands and write ``ctrl``;
3. the cycle-averaged wrench (eqs. 4-16) plus the flapping wrench at the current phase goes
   to ``qfrc_applied`` of the free joint, and the phase advances by ``2 pi f dt``.

The arithmetic is the plain functions of :mod:`twin.plant.fwmav.aero`,
:mod:`twin.plant.fwmav.actuators`, :mod:`twin.plant.fwmav.control`,
:mod:`twin.plant.fwmav.trim`, :mod:`controllers.pi_observer_mimo` and the laws of
:mod:`controllers.kernels`, compiled as they are (one source for both paths: the flights
are equal bit for bit). The callback's state is ``mjData.userdata`` (layout below; the host
writes the addresses of the arrays it reads), so each run has its own and the cfunc is
compiled once and cached on disk (``cache=True``, keyed by a digest of those sources).
Steps happen on the first call at each new ``time`` after :func:`arm`; a ``mj_forward`` at
an already stepped time (or before arming) only re-applies the wrench.
"""

from __future__ import annotations

import hashlib
import math
import sys
import types
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
from numba import cfunc, njit
from numba.core import types as nbtypes

from twin.core.mjdata_layout import checked_offsets
from twin.core.pointers import f64_at, i64_at
from controllers.layout import Layout
from twin.plant.fwmav import actuators as _actuators
from twin.plant.fwmav import aero as _aero
from twin.plant.fwmav import control as _control
from twin.plant.fwmav import trim as _trim
from twin.plant.fwmav.actuators import Motor, Servo
from twin.plant.fwmav.aero import N_COEFFICIENTS
from twin.plant.fwmav.control import AXIS_SIZE, OUTER_SIZE
from twin.plant.fwmav.model import BODY, ROOT_JOINT

__all__ = ["userdata_size", "callback_pointer", "TickSetup", "pack", "arm", "ticks_done", "intact"]

_UD = Layout()
(PTR_XMAT, PTR_QVEL, PTR_QPOS, PTR_GYRO, PTR_CTRL, PTR_QFRC, PTR_REC, PTR_NOISE) = (
    _UD.add(n) for n in ("xmat", "qvel", "qpos", "gyro", "ctrl", "qfrc", "rec", "noise"))
MAGIC, ARMED, FLAPPING, DT, PHASE, PHASE_USED, LAST_TIME, STEP = (
    _UD.add(n) for n in ("magic", "armed", "flapping", "dt", "phase", "phase_used", "last_time", "step"))
CMD_F, CMD_E, CMD_DF, CMD_YAW = (_UD.add(n) for n in ("cmd_f", "cmd_e", "cmd_df", "cmd_yaw"))
SERVO_A, SERVO_X = _UD.add("servo_a", 6), _UD.add("servo_x", 2)
MOTOR_ALPHA, MOTOR_F_Y, MOTOR_DF_Y, N_DELAY, HEAD_F, HEAD_DF = (
    _UD.add(n) for n in ("motor_alpha", "motor_f", "motor_df", "n_delay", "head_f", "head_df"))
COEF = _UD.add("coefficients", _aero.N_COEFFICIENTS)
CTRL_EVERY, OUTER_EVERY, TICK, N_ROWS, N_COLS, PERIOD, TARGET_ALPHA, TRIM_DE, NOTCH_ON = (
    _UD.add(n) for n in ("ctrl_every", "outer_every", "tick", "n_rows", "n_cols", "period", "target_alpha",
                         "trim_de", "notch_on"))
HAS_NOISE, NOISE_SIGMA, LATENCY, N_WAYPOINTS = (
    _UD.add("has_noise"), _UD.add("noise_sigma", 6), _UD.add("latency"), _UD.add("n_waypoints"))
TARGET, COMMANDS, SENSED = _UD.add("target", 3), _UD.add("commands", 4), _UD.add("sensed", 12)
LAW, OUTER = _UD.add("law", 2 * AXIS_SIZE), _UD.add("outer", OUTER_SIZE)
NOTCH_E, NOTCH_F = _UD.add("notch_e", 9), _UD.add("notch_f", 9)
RING = _UD.add("variable", 0)
"""The run's userdata (the fixed part; :func:`userdata_size` adds the variable one after RING:
the two motor delay rings (n_delay each), the estimate's latency ring (6 (latency + 1)) and
the waypoints (t, x, y, z, heading rad: 5 each)). SENSED holds the body's xmat row and the
gyro of the previous callback (what the Python path reads after ``mj_step``)."""
MAGIC_VALUE = 20250613.0
MODULES = ("twin.plant.fwmav.aero", "twin.plant.fwmav.actuators", "twin.plant.fwmav.control", "twin.plant.fwmav.trim",
           "controllers.kernels", "controllers.pi_observer_mimo")
"""The modules whose plain functions the callback compiles (their files make the cache digest)."""
_JITTED: dict = {}
GYRO = "body_rate"


def userdata_size(n_delay: int, latency: int, n_waypoints: int) -> int:
    """userdata doubles for motors of ``n_delay`` steps of delay, an estimate ``latency`` ticks
    late and ``n_waypoints`` waypoints."""
    return RING + 2 * n_delay + 6 * (latency + 1) + 5 * n_waypoints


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
servo_step, lag_step, delay_step, notch_step = (_jitted(f) for f in (
    _actuators.servo_step, _actuators.lag_step, _actuators.delay_step, _actuators.notch_step))
axis_update, axis_signals, outer_update = (_jitted(f) for f in (_control.axis_update, _control.axis_signals,
                                                                _control.outer_update))
euler_angles = _jitted(_trim.euler_angles)


def _digest() -> str:
    """sha256 of the sources the callback compiles (numba's cache key holds it)."""
    h = hashlib.sha256()
    for name in MODULES + ("twin.core.pointers", __name__):
        h.update(Path(sys.modules[name].__file__).read_bytes())
    return h.hexdigest()


@njit(inline="always", error_model="numpy", nogil=True)
def controller_tick(ud, qpos, qvel, ctrl, rec, noise, est, wp):  # pragma: no cover - compiled
    """One controller tick (:meth:`twin.sim.fwmav_run.Flight.tick`'s arithmetic, in its order)."""
    k = int(ud[TICK])
    t = k * ud[PERIOD]
    sn = SENSED
    phi, theta, psi = euler_angles(ud[sn], ud[sn + 3], ud[sn + 6], ud[sn + 7], ud[sn + 8])
    truth = (phi, theta, psi, ud[sn + 9], -ud[sn + 10], -ud[sn + 11])
    lat = int(ud[LATENCY])
    slot = 6 * (k % (lat + 1))
    for i in range(6):
        x = truth[i]
        if ud[HAS_NOISE] != 0.0:
            x = x + ud[NOISE_SIGMA + i] * noise[6 * k + i]
        est[slot + i] = x
    slot = 6 * ((k - lat if k > lat else 0) % (lat + 1))
    e_phi, e_theta, e_psi, e_p, e_q, e_r = (est[slot], est[slot + 1], est[slot + 2], est[slot + 3], est[slot + 4],
                                            est[slot + 5])
    tg = TARGET
    if k % int(ud[OUTER_EVERY]) == 0:
        j = 0
        for i in range(int(ud[N_WAYPOINTS])):
            if wp[5 * i] <= t:
                j = i
        al = ud[TARGET_ALPHA]
        for i in range(3):
            ud[tg + i] = ud[tg + i] + al * (wp[5 * j + 1 + i] - ud[tg + i])
        cm = outer_update(ud, OUTER, qpos[0], qpos[1], qpos[2], qvel[0], qvel[1], qvel[2], ud[tg], ud[tg + 1],
                          ud[tg + 2], e_psi, e_r, wp[5 * j + 4])
        ud[COMMANDS], ud[COMMANDS + 1], ud[COMMANDS + 2], ud[COMMANDS + 3] = cm
    theta_d, phi_d = ud[COMMANDS], ud[COMMANDS + 1]
    nu_e = axis_update(ud, LAW, e_q, e_theta, theta_d, 0.0, 0.0)
    nu_f = axis_update(ud, LAW + AXIS_SIZE, e_p, e_phi, phi_d, 0.0, 0.0)
    cmd_e = max(-1.0, min(1.0, ud[TRIM_DE] + nu_e))
    cmd_f = max(-1.0, min(1.0, nu_f))
    if ud[NOTCH_ON] != 0.0:
        cmd_e = notch_step(ud, NOTCH_E, NOTCH_E + 5, cmd_e)
        cmd_f = notch_step(ud, NOTCH_F, NOTCH_F + 5, cmd_f)
    if k < int(ud[N_ROWS]):
        r = k * int(ud[N_COLS])
        row = (t, qpos[0], qpos[1], qpos[2], qvel[0], qvel[1], qvel[2])
        for i in range(7):
            rec[r + i] = row[i]
        for i in range(6):
            rec[r + 7 + i] = truth[i]
        row2 = (e_phi, e_theta, e_p, e_q, phi_d, theta_d, ud[tg], ud[tg + 1], ud[tg + 2], nu_e, nu_f, cmd_e, cmd_f,
                ctrl[0], ctrl[1], ctrl[2], ctrl[3], ud[PHASE])
        for i in range(18):
            rec[r + 13 + i] = row2[i]
        s0 = axis_signals(ud, LAW)
        s1 = axis_signals(ud, LAW + AXIS_SIZE)
        for i in range(3):
            rec[r + 31 + i] = s0[i]
            rec[r + 34 + i] = s1[i]
    ud[CMD_F], ud[CMD_E], ud[CMD_DF], ud[CMD_YAW] = ud[COMMANDS + 2], cmd_e, cmd_f, ud[COMMANDS + 3]
    ud[TICK] = k + 1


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
        nd, lat, nw = int(ud[N_DELAY]), int(ud[LATENCY]), int(ud[N_WAYPOINTS])
        ud = f64_at(udp, RING + 2 * nd + 6 * (lat + 1) + 5 * nw)
        ctrl = f64_at(int(ud[PTR_CTRL]), 4)
        now = f64_at(d + o_time, 1)[0]
        if ud[ARMED] != 0.0 and now != ud[LAST_TIME]:
            ud[LAST_TIME] = now
            if int(ud[STEP]) % int(ud[CTRL_EVERY]) == 0:
                n_rows = int(ud[N_ROWS])
                controller_tick(ud, f64_at(int(ud[PTR_QPOS]), 3), f64_at(int(ud[PTR_QVEL]), 3), ctrl,
                                f64_at(int(ud[PTR_REC]), n_rows * int(ud[N_COLS])),
                                f64_at(int(ud[PTR_NOISE]), 6 * n_rows if ud[HAS_NOISE] != 0.0 else 0),
                                ud[RING + 2 * nd:RING + 2 * nd + 6 * (lat + 1)],
                                ud[RING + 2 * nd + 6 * (lat + 1):RING + 2 * nd + 6 * (lat + 1) + 5 * nw])
            ud[STEP] += 1.0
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
        c = ud[COEF:COEF + N_COEFFICIENTS]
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
        gyro = f64_at(int(ud[PTR_GYRO]), 3)
        for i in range(9):
            ud[SENSED + i] = R[i]
        for i in range(3):
            ud[SENSED + 9 + i] = gyro[i]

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


@dataclass(frozen=True)
class TickSetup:
    """What the compiled tick needs beside the actuators: the controller's and outer loop's
    arrays, the notches, the trim deflection, the rates, the waypoints (t s, x y z m, heading
    rad), the target filter, the estimate's noise (n_rows x 6 draws or None, sigmas) and
    latency, and the recording buffer (rows x columns, C-contiguous float64)."""

    law: np.ndarray
    outer: np.ndarray
    notch_e: Sequence[float]
    notch_f: Sequence[float]
    notch_on: bool
    trim_delta_e: float
    ctrl_every: int
    outer_every: int
    period: float
    waypoints: np.ndarray
    start: Sequence[float]
    target_alpha: float
    noise: np.ndarray | None
    noise_sigma: Sequence[float]
    latency: int
    rec: np.ndarray


def pack(model: mujoco.MjModel, data: mujoco.MjData, coefficients, *, flapping: bool, servo: Servo, motor_f: Motor,
         motor_df: Motor, tick: TickSetup) -> None:
    """Write the run's state into ``data.userdata`` (the model needs :func:`userdata_size` of it):
    the addresses, the coefficients, the actuators' discretisation and state, the tick's
    arrays, phase 0, not armed. The arrays of ``tick`` must outlive the run (the callback
    writes ``tick.rec`` and reads ``tick.noise`` at their addresses)."""
    nd, lat, nw = motor_f.n_delay, tick.latency, len(tick.waypoints)
    if motor_df.n_delay != nd or motor_df.alpha != motor_f.alpha:
        raise ValueError("compiled flight: both motors need the same lag and delay")
    ud = data.userdata
    if ud.size < userdata_size(nd, lat, nw):
        raise ValueError(f"compiled flight: the model has {ud.size} userdata, needs {userdata_size(nd, lat, nw)}")
    if tick.rec.dtype != np.float64 or not tick.rec.flags.c_contiguous:
        raise ValueError("compiled flight: the recording buffer must be C-contiguous float64")
    body, dof = model.body(BODY).id, int(model.joint(ROOT_JOINT).dofadr[0])
    adr = int(model.joint(ROOT_JOINT).qposadr[0])
    ud[:] = 0.0
    ud[PTR_XMAT] = data.xmat.ctypes.data + 9 * 8 * body
    ud[PTR_QVEL] = data.qvel.ctypes.data + 8 * dof
    ud[PTR_QPOS] = data.qpos.ctypes.data + 8 * adr
    ud[PTR_GYRO] = data.sensordata.ctypes.data + 8 * int(model.sensor(GYRO).adr[0])
    ud[PTR_CTRL] = data.ctrl.ctypes.data
    ud[PTR_QFRC] = data.qfrc_applied.ctypes.data + 8 * dof
    ud[PTR_REC] = tick.rec.ctypes.data
    ud[FLAPPING] = 1.0 if flapping else 0.0
    ud[DT] = model.opt.timestep
    ud[LAST_TIME] = math.nan
    (a, b), (c, d) = servo.ad
    ud[SERVO_A:SERVO_A + 6] = (a, b, c, d, servo.bd[0], servo.bd[1])
    ud[SERVO_X:SERVO_X + 2] = servo.x
    ud[MOTOR_ALPHA] = motor_f.alpha
    ud[MOTOR_F_Y], ud[MOTOR_DF_Y] = motor_f.y, motor_df.y
    ud[N_DELAY], ud[HEAD_F], ud[HEAD_DF] = nd, motor_f.head, motor_df.head
    ud[COEF:COEF + N_COEFFICIENTS] = coefficients
    ud[CTRL_EVERY], ud[OUTER_EVERY], ud[PERIOD] = tick.ctrl_every, tick.outer_every, tick.period
    ud[N_ROWS], ud[N_COLS] = tick.rec.shape
    ud[TARGET_ALPHA], ud[TRIM_DE], ud[NOTCH_ON] = tick.target_alpha, tick.trim_delta_e, 1.0 if tick.notch_on else 0.0
    if tick.noise is not None:
        if tick.noise.shape != (tick.rec.shape[0], 6) or not tick.noise.flags.c_contiguous:
            raise ValueError("compiled flight: the noise draws must be C-contiguous, one row of 6 per tick")
        ud[HAS_NOISE], ud[PTR_NOISE] = 1.0, tick.noise.ctypes.data
    ud[NOISE_SIGMA:NOISE_SIGMA + 6] = tick.noise_sigma
    ud[LATENCY], ud[N_WAYPOINTS] = lat, nw
    ud[TARGET:TARGET + 3] = tick.start
    ud[LAW:LAW + 2 * AXIS_SIZE] = tick.law
    ud[OUTER:OUTER + OUTER_SIZE] = tick.outer
    ud[NOTCH_E:NOTCH_E + 9] = tick.notch_e
    ud[NOTCH_F:NOTCH_F + 9] = tick.notch_f
    v = RING
    ud[v:v + nd] = motor_f.ring
    ud[v + nd:v + 2 * nd] = motor_df.ring
    v += 2 * nd + 6 * (lat + 1)
    ud[v:v + 5 * nw] = np.ravel(tick.waypoints)
    ud[MAGIC] = MAGIC_VALUE


def arm(data: mujoco.MjData) -> None:
    """From now on, the first callback at each new time steps the actuators and the phase (and the tick when due)."""
    data.userdata[ARMED] = 1.0


def ticks_done(data: mujoco.MjData) -> int:
    """Controller ticks the callback has run (0 after a MuJoCo reset, which zeroes userdata)."""
    return int(data.userdata[TICK]) if data.userdata[MAGIC] == MAGIC_VALUE else 0


def intact(data: mujoco.MjData) -> bool:
    """Whether userdata still holds the run (MuJoCo zeroes it when it resets a diverged simulation)."""
    return bool(data.userdata[MAGIC] == MAGIC_VALUE)
