"""The control tick, composed once from the plant and law pieces, over one run's userdata.

Per control tick (period T = steps_per_tick x timestep), in this order::

    true state (qpos, qvel) -> encoders (quantization + streamed noise) [+ measured or differentiated rates]
    references (theta_d, psi_d and their rates and accelerations)
    the law: u_cmd (V)                       (controllers.kernels, or the host's Controller)
    u_applied = clip(u_cmd + d_voltage, -v_max, v_max) -> actuator stage -> mjData.ctrl (held)
    d_torque -> mjData.qfrc_applied (held until the next tick)
    one recording row (twin.sim.kernels.layout.ROW, in the host's block), tick count + 1

:func:`control` is what runs on every call of ``mjcb_control``: it counts the calls
(MuJoCo calls the callback once per ``mj_step``, 4 times under RK4) and acts on the
first call of every ``steps_per_tick``-th step, after checking that ``mjData.time`` is
that tick's time; in between, the zero-order hold. The tick itself is
:func:`begin` (measurements, references), :func:`law` and :func:`end` (limits,
actuator, outputs, row); a Python controller of the host runs between ``begin`` and
``end`` instead of :func:`law`.

Everything here is plain Python over float64 arrays (the userdata ``ud``, and views of
``mjData``'s arrays and of the host's recording and noise buffers), compiled by
:mod:`twin.sim.kernels.jit` for both backends. A failure (non-finite state or command,
callback out of sequence) is flagged in ``ud`` and returned; the host raises it.
"""

from __future__ import annotations

import math

from controllers.kernels import IO_R, IO_SIG, IO_U, IO_Y, axis_frame_update, sta3_update
from controllers.open_loop import open_loop_update
from twin.plant.actuator import actuator_step
from twin.plant.disturbances import disturbance_sum
from twin.plant.dummy_mass import swing_angle
from twin.plant.references import REF_HOST, sample
from twin.plant.sensors import differentiate, quantize
from twin.sim.kernels.layout import (ACT_PAR, ACT_STATE, BLOCK_ROWS, BLOCK_START, CALLS, CALLS_PER_STEP, COL_ACTUATOR, COL_CTRL, COL_DUMMY,
                                     COL_RATE, COL_ROTOR, DIST_AT, DUMMY, FAIL_T, HAS_NOISE, HAS_RATE_DIFF, HAS_RATE_NOISE,
                                     HAS_STAGE, HAS_TORQUE, HOST_DIST, HOST_DIST_IO, IO, JOINTS, LAW,
                                     LAW_AT, LAW_AXIS_FRAME, LAW_OPEN_LOOP, LAW_PAR, LAW_STA3, LAW_STATE, MAGIC, MAGIC_VALUE, MOTORS,
                                     N_COLUMNS, N_DIST, N_SIGNALS, N_TICKS, PERIOD, QUANTA, R_ACT, R_DIST, R_MEAS,
                                     R_REF, R_STATE, R_T, R_U_APPLIED, R_U_CMD, RATE_DIFF, RATE_INPUT, REF_PITCH,
                                     REF_YAW, ROTOR, ROTOR_IO, STATUS, STATUS_NONFINITE_OUTPUT, STATUS_NONFINITE_STATE, STATUS_OK,
                                     STATUS_BLOCK_FULL, STATUS_SEQUENCE, STEPS_PER_TICK, TICK, TICK_IO, TIMESTEP, V_MAX, VMAP)

__all__ = ["TICK_DUE", "control", "due", "begin", "law", "end", "tick"]

TICK_DUE = -1
"""What :func:`due` returns when a tick is to run now."""


def due(ud, time):
    """Count one callback call; :data:`TICK_DUE` if this call is a tick, 0 if not, or the failure status
    (returned once: after a failure, or without a packed userdata, the calls do nothing)."""
    if ud[MAGIC] != MAGIC_VALUE or ud[STATUS] != STATUS_OK:
        return 0
    c = int(ud[CALLS])
    ud[CALLS] = c + 1
    cps = int(ud[CALLS_PER_STEP])
    if c % cps:
        return 0  # a later RK4 stage of the same step
    step = c // cps
    if step % int(ud[STEPS_PER_TICK]):
        return 0  # between ticks: zero-order hold
    if ud[TICK] >= ud[N_TICKS]:
        return 0
    dt = ud[TIMESTEP]
    if abs(time - step * dt) > 0.25 * dt:
        ud[STATUS] = STATUS_SEQUENCE
        ud[FAIL_T] = time
        return STATUS_SEQUENCE
    if ud[TICK] - ud[BLOCK_START] >= ud[BLOCK_ROWS]:  # the host has not handed on the full block
        ud[STATUS] = STATUS_BLOCK_FULL
        ud[FAIL_T] = time
        return STATUS_BLOCK_FULL
    return TICK_DUE


def begin(ud, qpos, qvel, noise, rate_noise):
    """Measurements and references of the tick ``ud[TICK]`` into the IO block; 0 or the failure status."""
    k = int(ud[TICK])
    t = k * ud[PERIOD]
    j = k - int(ud[BLOCK_START])  # the tick's row in the noise blocks
    th, ps = qpos[int(ud[JOINTS])], qpos[int(ud[JOINTS + 1])]
    thd, psd = qvel[int(ud[JOINTS + 2])], qvel[int(ud[JOINTS + 3])]
    if not math.isfinite(th + ps + thd + psd):
        ud[STATUS] = STATUS_NONFINITE_STATE
        ud[FAIL_T] = t
        return STATUS_NONFINITE_STATE
    ud[TICK_IO], ud[TICK_IO + 1], ud[TICK_IO + 2], ud[TICK_IO + 3], ud[TICK_IO + 4] = t, th, ps, thd, psd
    if ud[ROTOR] != 0.0:  # rig mode: the rotor speeds (rad/s), logged by end
        ud[ROTOR_IO], ud[ROTOR_IO + 1] = qvel[int(ud[ROTOR + 1])], qvel[int(ud[ROTOR + 2])]
    y = IO + IO_Y
    y0 = quantize(th, ud[QUANTA])
    y1 = quantize(ps, ud[QUANTA + 1])
    if ud[HAS_NOISE] != 0.0:
        y0 = y0 + noise[2 * j]
        y1 = y1 + noise[2 * j + 1]
    ud[y], ud[y + 1] = y0, y1
    if ud[RATE_INPUT] != 0.0:  # rates, for laws without an observer
        if ud[HAS_RATE_DIFF] != 0.0:  # differentiated from the encoder angles (plant.sensors.rate)
            ud[y + 2], ud[y + 3] = differentiate(ud, RATE_DIFF, y0, y1)
        elif ud[HAS_RATE_NOISE] != 0.0:  # measured: the true rate plus seeded noise
            ud[y + 2], ud[y + 3] = thd + rate_noise[2 * j], psd + rate_noise[2 * j + 1]
        else:
            ud[y + 2], ud[y + 3] = thd, psd
    r = IO + IO_R
    if ud[REF_PITCH] != REF_HOST:
        ud[r], ud[r + 2], ud[r + 4] = sample(ud, REF_PITCH, t)
    if ud[REF_YAW] != REF_HOST:
        ud[r + 1], ud[r + 3], ud[r + 5] = sample(ud, REF_YAW, t)
    return STATUS_OK


def law(ud):
    """The built-in law of ``ud[LAW]`` on the IO block (controllers.kernels)."""
    kind = ud[LAW]
    if kind == LAW_STA3:
        sta3_update(ud, LAW_PAR, LAW_STATE, IO, VMAP, ud[PERIOD], ud[V_MAX])
    elif kind == LAW_AXIS_FRAME:
        axis_frame_update(ud, LAW_PAR, LAW_STATE, IO, VMAP, ud[PERIOD], ud[V_MAX])
    elif kind == LAW_OPEN_LOOP:  # the programs' offsets in LAW_PAR, relative to LAW_AT
        at = int(ud[LAW_AT])
        open_loop_update(ud, at + int(ud[LAW_PAR]), at + int(ud[LAW_PAR + 1]), IO, ud[TICK_IO])


def end(ud, qpos, act, ctrl, qfrc, xpos, site_xpos, rec):
    """Limits, actuator stage, ctrl and qfrc_applied, the recording row; 0 or the failure status."""
    k = int(ud[TICK])
    t = ud[TICK_IO]
    u0, u1 = ud[IO + IO_U], ud[IO + IO_U + 1]
    if not math.isfinite(u0 + u1):
        ud[STATUS] = STATUS_NONFINITE_OUTPUT
        ud[FAIL_T] = t
        return STATUS_NONFINITE_OUTPUT
    if ud[HOST_DIST] != 0.0:
        ds0, ds1, ds2, ds3 = ud[HOST_DIST_IO], ud[HOST_DIST_IO + 1], ud[HOST_DIST_IO + 2], ud[HOST_DIST_IO + 3]
    else:
        ds0, ds1, ds2, ds3 = disturbance_sum(ud, int(ud[DIST_AT]), int(ud[N_DIST]), t)
    vm = ud[V_MAX]
    a0 = u0 + ds0
    a1 = u1 + ds1
    a0 = vm if a0 > vm else (-vm if a0 < -vm else a0)
    a1 = vm if a1 > vm else (-vm if a1 < -vm else a1)
    c0, c1 = a0, a1
    if ud[HAS_STAGE] != 0.0:
        c0, c1 = actuator_step(ud, ACT_PAR, ACT_STATE, vm, a0, a1)
    ctrl[int(ud[MOTORS])] = c0
    ctrl[int(ud[MOTORS + 1])] = c1
    if ud[HAS_TORQUE] != 0.0:
        qfrc[int(ud[JOINTS + 2])] = ds2
        qfrc[int(ud[JOINTS + 3])] = ds3
    if ud[MOTORS + 2] >= 0.0:
        s0, s1 = act[int(ud[MOTORS + 2])], act[int(ud[MOTORS + 3])]
    else:
        s0, s1 = a0, a1
    j = k - int(ud[BLOCK_START])  # the tick's row in the recording block
    row = j * int(ud[N_COLUMNS])
    rec[row + R_T] = t
    for i in range(4):
        rec[row + R_STATE + i] = ud[TICK_IO + 1 + i]
    rec[row + R_MEAS], rec[row + R_MEAS + 1] = ud[IO + IO_Y], ud[IO + IO_Y + 1]
    for i in range(6):
        rec[row + R_REF + i] = ud[IO + IO_R + i]
    rec[row + R_U_CMD], rec[row + R_U_CMD + 1] = u0, u1
    rec[row + R_U_APPLIED], rec[row + R_U_APPLIED + 1] = a0, a1
    rec[row + R_ACT], rec[row + R_ACT + 1] = s0, s1
    rec[row + R_DIST], rec[row + R_DIST + 1], rec[row + R_DIST + 2], rec[row + R_DIST + 3] = ds0, ds1, ds2, ds3
    col = row + int(ud[COL_CTRL])
    for i in range(int(ud[N_SIGNALS])):
        rec[col + i] = ud[IO + IO_SIG + i]
    if ud[COL_RATE] >= 0.0:
        col = row + int(ud[COL_RATE])
        rec[col], rec[col + 1] = ud[IO + IO_Y + 2], ud[IO + IO_Y + 3]
    if ud[COL_ACTUATOR] >= 0.0:
        col = row + int(ud[COL_ACTUATOR])
        rec[col], rec[col + 1] = c0, c1
    if ud[DUMMY] != 0.0:  # the positions of this tick's qpos (mj_kinematics ran before the callback)
        col = row + int(ud[COL_DUMMY])
        site, body, q = 3 * int(ud[DUMMY + 2]), 3 * int(ud[DUMMY + 3]), int(ud[DUMMY + 1])
        px, py, pz = site_xpos[site], site_xpos[site + 1], site_xpos[site + 2]
        rec[col], rec[col + 1], rec[col + 2] = px, py, pz
        rec[col + 3] = swing_angle(px, py, pz, xpos[body], xpos[body + 1], xpos[body + 2])
        for i in range(4):
            rec[col + 4 + i] = qpos[q + i]
    if ud[COL_ROTOR] >= 0.0:
        col = row + int(ud[COL_ROTOR])
        rec[col], rec[col + 1] = ud[ROTOR_IO], ud[ROTOR_IO + 1]
    if k + 1 < ud[N_TICKS] and j + 1 < ud[BLOCK_ROWS]:
        rec[row + int(ud[N_COLUMNS]) + R_T] = math.nan  # the next row: not written yet (see runtime.ticks_done)
    ud[TICK] = k + 1
    return STATUS_OK


def tick(ud, qpos, qvel, act, ctrl, qfrc, xpos, site_xpos, rec, noise, rate_noise):
    """One whole tick with the built-in law: :func:`begin`, :func:`law`, :func:`end`."""
    status = begin(ud, qpos, qvel, noise, rate_noise)
    if status != STATUS_OK:
        return status
    law(ud)
    return end(ud, qpos, act, ctrl, qfrc, xpos, site_xpos, rec)


def control(ud, time, qpos, qvel, act, ctrl, qfrc, xpos, site_xpos, rec, noise, rate_noise):
    """One call of ``mjcb_control`` (module docstring); 0 or the failure status."""
    status = due(ud, time)
    if status != TICK_DUE:
        return status
    return tick(ud, qpos, qvel, act, ctrl, qfrc, xpos, site_xpos, rec, noise, rate_noise)
