"""Compiled control callback: the 3-STA + Luenberger observer as a numba ``cfunc`` in mjcb_control.

MuJoCo accepts a C function pointer as ``mjcb_control``. This module compiles one
(``void cb(const mjModel* m, mjData* d)``) that does, inside the physics step, exactly
what :class:`twin.sim.runtime.Simulation` does in Python on every control tick: encoders
(quantization, streamed noise), references, disturbances, the law, saturation, and one
recording row. It holds *no* state of its own: everything a run remembers or is
configured with lives in that run's ``mjData.userdata`` (size set by the model builder,
``nuserdata``), so one callback serves any number of simulations, e.g. all the rows of
a :class:`mujoco.batch.Batch` on its thread pool.

Laws with a compiled form: ``sta3`` only (observer + third-order super-twisting,
:mod:`controllers.sta3`). References: ``constant``, ``step``, ``square``, ``sine``,
``smoothed_square`` (not ``waypoints``). Disturbances: ``sinusoid`` and ``step`` on
either channel (at most :data:`MAX_DISTURBANCES`). Plant: any parameter set, overrides,
motor lag, stiffness mode, encoders (quantization and noise), ``plant.uncertainty``;
not the actuator stage nor the dummy mass. Anything else is a one-line
:class:`~twin.config.errors.ScenarioError` on ``controller.backend``.

``mjData.userdata`` layout (float64 slots; integers stored exactly as floats)::

    [0, HEADER)          header: magic, status, clock (calls, tick), sizes, indices
    [GAINS, ...)         k1 k2 k3 per axis, observer Ad Bd Ld, voltage map inv(B_l), A_l
    [STATE, ...)         xhat, P, phi, v, the estimate used this tick
    [REF, ...)           per axis: kind + 7 parameters
    [DIST, ...)          MAX_DISTURBANCES x (kind, slot, 6 parameters)
    [NOISE, +2K)         encoder noise of the current chunk (written by Python per chunk)
    [NOISE+2K, +K*ncol)  ring of the last K recording rows (columns of twin.sim.recording)

The host steps ``K`` control ticks at a time (K: a whole number of log periods, about
:data:`CHUNK_S`) and copies the ring into the :class:`~twin.sim.recording.Recording` between chunks,
so the result is the same :class:`~twin.sim.runtime.RunResult` as the Python path.

Field offsets of ``mjData`` (time, qpos, qvel, act, ctrl, qfrc_applied, userdata) and of
``mjModel.nuserdata`` are located once per process: the raw struct is scanned for the
``qvel`` address the bindings report, the other fields follow from the field order of
``mujoco.introspect`` (one 8-byte word each from ``time`` to ``userdata``, checked), and
every offset is then checked against the pointers and sizes of a second, differently
sized model; any mismatch raises before a callback is built. The heavy kernel is an
``@njit(cache=True)`` function taking the offsets as arguments (cached on disk in
``__pycache__``); the thin ``cfunc`` around it is built per process with the offsets of
the running MuJoCo build baked in. :func:`compile_info` reports both times.

Numerics mirror the Python path operation by operation (same formulas, same order), so
the two paths agree to rounding (bit-identical on the machine of the tests, which allow
1e-9). A failure is flagged in userdata (non-finite state or command, callback out of
sequence) and raised by the host after the chunk; if MuJoCo resets a diverging
simulation (which zeroes userdata) the lost configuration is detected the same way. The
recording then holds the rows up to the failure, or up to the last whole chunk.
"""

from __future__ import annotations

import ctypes
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numba import cfunc, njit, types
from numba.extending import intrinsic

from twin.plant import references
from twin.sim.callback import control_callback
from twin.config.errors import CallbackSequenceError, NonFiniteStateError, ScenarioError
from twin.plant.model import SpecModifier, build_model
from twin.plant.naming import joint_indices
from twin.sim.mj_warnings import WarningCapture
from twin.sim.recording import PLANT_COLUMNS, Recording
from twin.sim.runtime import RunResult
from twin.config.scenario import Scenario

__all__ = ["COMPILED_LAWS", "MAX_DISTURBANCES", "CompiledSimulation", "RunPlan", "callback_pointer",
           "check_compilable", "compile_info", "locate_offsets", "MjDataOffsets", "ring_ticks"]

COMPILED_LAWS = ("sta3",)
"""Controller types with a compiled form."""
COMPILED_REFERENCES = {"constant": 0, "step": 1, "square": 2, "sine": 3, "smoothed_square": 4}
MAX_DISTURBANCES = 8
D2R = math.pi / 180.0

# ---- userdata layout (fixed part; changing it changes this file, so the cache follows) --
MAGIC = 20241103.0
H_MAGIC, H_STATUS, H_FAIL_T, H_CALLS, H_TICK, H_NTICKS, H_CPS, H_SPT = 0, 1, 2, 3, 4, 5, 6, 7
H_DT, H_T, H_VMAX, H_HAS_ACT = 8, 9, 10, 11
H_IP, H_IY, H_VP, H_VY, H_FC, H_BC, H_FA, H_BA = 12, 13, 14, 15, 16, 17, 18, 19
H_RING_K, H_QP, H_QY, H_NOISE, H_HAS_TORQUE, H_NDIST, H_LAW, H_SIZE = 20, 21, 22, 23, 24, 25, 26, 27
GAINS = 32   # k1p k2p k3p k1y k2y k3y
AD = 40      # 16, row-major
BD = 56      # 8
LD = 64      # 8
INV = 72     # 4
AL = 76      # 8
STATE = 88   # x 0-3, P 4-5, phi 6-7, v 8-9, x_used 10-13
REF = 104    # 2 x 8
DIST = 120   # MAX_DISTURBANCES x 8
NOISE = DIST + 8 * MAX_DISTURBANCES
NCOLS = len(PLANT_COLUMNS) + 10

STATUS_OK, STATUS_NONFINITE_STATE, STATUS_NONFINITE_OUTPUT, STATUS_SEQUENCE = 0, 1, 2, 3


CHUNK_S = 0.5
"""Simulated seconds per host round trip (rounded to whole log periods). The same for a
lone run and a Batch, so that a failing run records the same rows under every backend;
long enough that the serial host work between Batch calls stays small."""


def ring_ticks(scenario: Scenario, chunk_s: float = CHUNK_S) -> int:
    """Ticks per chunk K: a whole number of log periods, about ``chunk_s`` of simulation."""
    every = scenario.ticks_per_log
    per_log = every * scenario.control_period
    return every * max(1, int(round(chunk_s / per_log)))


def userdata_size(k: int) -> int:
    return NOISE + 2 * k + k * NCOLS


# ---- mjData / mjModel field offsets --------------------------------------------------

@dataclass(frozen=True)
class MjDataOffsets:
    """Byte offsets in ``mjData`` (and of ``mjModel.nuserdata``) for this MuJoCo build."""

    time: int
    qpos: int
    qvel: int
    act: int
    ctrl: int
    qfrc_applied: int
    userdata: int
    model_nuserdata: int


_OFFSETS: MjDataOffsets | None = None
_PROBE_XML = """<mujoco><size nuserdata="{nu}"/><worldbody><body><joint name="a"/><geom size=".1" mass="1"/>
<body><joint name="b"/><geom size=".1" mass="1"/></body></body></worldbody>
<actuator><general joint="a" dyntype="filter" dynprm="0.1"/><general joint="b" dyntype="filter" dynprm="0.1"/>
</actuator></mujoco>"""


def _scan_int64(address: int, value: int, limit: int, step: int = 4096) -> int:
    """Byte offset of the first 8-byte word equal to ``value`` (read chunk by chunk)."""
    for start in range(0, limit, step * 8):
        words = np.ctypeslib.as_array((ctypes.c_int64 * step).from_address(address + start))
        hits = np.nonzero(words == value)[0]
        if hits.size:
            return start + 8 * int(hits[0])
    raise RuntimeError("field not found in the struct")


def _find_offsets(nu: int) -> MjDataOffsets:
    from mujoco.introspect import structs

    m = mujoco.MjModel.from_xml_string(_PROBE_XML.format(nu=nu))
    d = mujoco.MjData(m)
    # qvel's address is unique (qpos shares its address with `buffer`)
    qvel = _scan_int64(d._address, d.qvel.ctypes.data, 4 << 20)
    order = [f.name for f in structs.STRUCTS["mjData"].fields]
    base = order.index("qvel")

    def at(name: str) -> int:
        return qvel + 8 * (order.index(name) - base)

    # every field from `time` to `userdata` is one 8-byte word (mjtNum or pointer), but energy[2]
    for name in order[order.index("time") + 1:order.index("userdata") + 1]:
        kind = str(next(f.type for f in structs.STRUCTS["mjData"].fields if f.name == name))
        if "*" not in kind and name != "energy":
            raise RuntimeError(f"unexpected mjData field {name} ({kind}) between time and userdata")
    time_off = at("buffer") - 8 * 3  # time, then energy[2], then buffer
    mfields = [f.name for f in structs.STRUCTS["mjModel"].fields]
    nud = 8 * mfields.index("nuserdata")  # sizes are consecutive 8-byte mjtSize words
    return MjDataOffsets(time=time_off, qpos=at("qpos"), qvel=qvel, act=at("act"), ctrl=at("ctrl"),
                         qfrc_applied=at("qfrc_applied"), userdata=at("userdata"), model_nuserdata=nud)


def _check_offsets(off: MjDataOffsets, nu: int) -> None:
    m = mujoco.MjModel.from_xml_string(_PROBE_XML.format(nu=nu))
    d = mujoco.MjData(m)
    d.time = 1234.5678125

    def word(addr: int, offset: int) -> int:
        return ctypes.c_int64.from_address(addr + offset).value

    for name in ("qpos", "qvel", "act", "ctrl", "qfrc_applied", "userdata"):
        if word(d._address, getattr(off, name)) != getattr(d, name).ctypes.data:
            raise RuntimeError(f"mjData.{name}: offset {getattr(off, name)} does not hold its pointer")
    if ctypes.c_double.from_address(d._address + off.time).value != d.time:
        raise RuntimeError("mjData.time: offset check failed")
    if word(m._address, off.model_nuserdata) != nu:
        raise RuntimeError("mjModel.nuserdata: offset check failed")


def locate_offsets() -> MjDataOffsets:
    """The field offsets of this MuJoCo build, located once per process and checked."""
    global _OFFSETS
    if _OFFSETS is None:
        off = _find_offsets(37)
        _check_offsets(off, 91)  # a second model with other sizes
        if any(v % 8 for v in vars(off).values()):
            raise RuntimeError("unaligned mjData offsets")
        _OFFSETS = off
    return _OFFSETS


# ---- the kernel ----------------------------------------------------------------------

@intrinsic
def _f64_ptr(typingctx, addr):
    sig = types.CPointer(types.float64)(addr)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.float64)))

    return sig, codegen


@intrinsic
def _i64_ptr(typingctx, addr):
    sig = types.CPointer(types.int64)(addr)

    def codegen(context, builder, signature, args):
        return builder.inttoptr(args[0], context.get_value_type(types.CPointer(types.int64)))

    return sig, codegen


# The rate- and acceleration-limited edge of twin.plant.references, compiled from the same source.
_transition = njit(cache=True, error_model="numpy")(references._transition)


@njit(cache=True, error_model="numpy")
def _reference(ud, base, t):
    """(r, r', r'') of the profile at ud[base:base+8] (mirrors twin.plant.references)."""
    kind = ud[base]
    p0, p1, p2, p3, p4 = ud[base + 1], ud[base + 2], ud[base + 3], ud[base + 4], ud[base + 5]
    if kind == 0.0:  # constant(value)
        return p0, 0.0, 0.0
    if kind == 1.0:  # step(initial, final, time)
        return (p1 if t >= p2 else p0), 0.0, 0.0
    if kind == 2.0:  # square(amplitude, period, offset)
        high = (t % p1) < 0.5 * p1
        return p2 + (p0 if high else -p0), 0.0, 0.0
    if kind == 3.0:  # sine(amplitude, frequency, phase, offset)
        w = 2 * math.pi * p1
        a = w * t + p2
        return (p3 + p0 * math.sin(a), p0 * w * math.cos(a), -p0 * w * w * math.sin(a))
    # smoothed_square(amplitude, period, max_rate, max_accel, offset)
    half = 0.5 * p1
    n = int(t // half)
    tau = t - n * half
    if n == 0:
        start = p4
        delta = p0
    else:
        sgn = 1.0 if n % 2 == 0 else -1.0
        start = p4 - sgn * p0
        delta = 2 * sgn * p0
    r, rd, rdd = _transition(delta, tau, p2, p3)
    return start + r, rd, rdd


@njit(cache=True, error_model="numpy")
def _round_half_even(x):
    r = math.floor(x)
    diff = x - r
    if diff > 0.5 or (diff == 0.5 and r % 2.0 != 0.0):
        r += 1.0
    return r


@njit(cache=True, error_model="numpy")
def _sign(x):
    return float((x > 0.0) - (x < 0.0))


@njit(cache=True, error_model="numpy")
def _sta3_tick(ud, qpos, qvel, act, ctrl, qfrc, k):
    """One control tick of the observer + 3-STA (mirrors twin.sim.runtime and controllers.sta3)."""
    T = ud[H_T]
    t = k * T
    ip, iy, vp, vy = int(ud[H_IP]), int(ud[H_IY]), int(ud[H_VP]), int(ud[H_VY])
    th, ps, thd, psd = qpos[ip], qpos[iy], qvel[vp], qvel[vy]
    if not math.isfinite(th + ps + thd + psd):
        ud[H_STATUS] = STATUS_NONFINITE_STATE
        ud[H_FAIL_T] = t
        return
    rp0, rp1, rp2 = _reference(ud, REF, t)
    ry0, ry1, ry2 = _reference(ud, REF + 8, t)
    # encoders
    K = int(ud[H_RING_K])
    slot = k % K
    y0, y1 = th, ps
    qp, qy = ud[H_QP], ud[H_QY]
    if qp != 0.0:
        y0 = _round_half_even(y0 / qp) * qp
    if qy != 0.0:
        y1 = _round_half_even(y1 / qy) * qy
    if ud[H_NOISE] != 0.0:
        y0 = y0 + ud[NOISE + 2 * slot]
        y1 = y1 + ud[NOISE + 2 * slot + 1]
    # 3-STA on the estimate (controllers/sta3.py)
    x0, x1, x2, x3 = ud[STATE], ud[STATE + 1], ud[STATE + 2], ud[STATE + 3]
    vm = ud[H_VMAX]
    z1 = x0 - rp0
    z2 = x2 - rp1
    phi0 = z2 + ud[GAINS + 1] * math.copysign(abs(z1) ** (2.0 / 3.0), z1)
    v0 = -ud[GAINS] * math.copysign(math.sqrt(abs(phi0)), phi0) + ud[STATE + 4]
    z1 = x1 - ry0
    z2 = x3 - ry1
    phi1 = z2 + ud[GAINS + 4] * math.copysign(abs(z1) ** (2.0 / 3.0), z1)
    v1 = -ud[GAINS + 3] * math.copysign(math.sqrt(abs(phi1)), phi1) + ud[STATE + 5]
    # voltage map u = B_l^-1 (a - A_l x)
    a0 = v0 + rp2
    a1 = v1 + ry2
    r0 = a0 - (ud[AL] * x0 + ud[AL + 1] * x1 + ud[AL + 2] * x2 + ud[AL + 3] * x3)
    r1 = a1 - (ud[AL + 4] * x0 + ud[AL + 5] * x1 + ud[AL + 6] * x2 + ud[AL + 7] * x3)
    u0 = ud[INV] * r0 + ud[INV + 1] * r1
    u1 = ud[INV + 2] * r0 + ud[INV + 3] * r1
    P0, P1 = ud[STATE + 4], ud[STATE + 5]
    if -vm <= u0 <= vm and -vm <= u1 <= vm:  # anti-windup
        P0 -= ud[GAINS + 2] * _sign(phi0) * T
        P1 -= ud[GAINS + 5] * _sign(phi1) * T
    ud[STATE + 4], ud[STATE + 5] = P0, P1
    uc0 = min(max(u0, -vm), vm)
    uc1 = min(max(u1, -vm), vm)
    for i in range(4):  # observer: x <- Ad x + Bd u + Ld y
        ud[STATE + i] = (ud[AD + 4 * i] * x0 + ud[AD + 4 * i + 1] * x1 + ud[AD + 4 * i + 2] * x2
                         + ud[AD + 4 * i + 3] * x3 + ud[BD + 2 * i] * uc0 + ud[BD + 2 * i + 1] * uc1
                         + ud[LD + 2 * i] * y0 + ud[LD + 2 * i + 1] * y1)
    if not math.isfinite(u0 + u1):
        ud[H_STATUS] = STATUS_NONFINITE_OUTPUT
        ud[H_FAIL_T] = t
        return
    # disturbances (twin/plant/disturbances.py), summed per slot
    ds0, ds1, ds2, ds3 = 0.0, 0.0, 0.0, 0.0
    for j in range(int(ud[H_NDIST])):
        b = DIST + 8 * j
        kind = ud[b]
        if kind == 1.0:
            val = ud[b + 2] * math.sin(ud[b + 3] * t + ud[b + 4]) + ud[b + 5]
        else:
            val = ud[b + 3] if t >= ud[b + 2] else 0.0
        s = ud[b + 1]
        if s == 0.0:
            ds0 += val
        elif s == 1.0:
            ds1 += val
        elif s == 2.0:
            ds2 += val
        else:
            ds3 += val
    w0 = u0 + ds0
    w1 = u1 + ds1
    vmax = vm
    w0 = vmax if w0 > vmax else (-vmax if w0 < -vmax else w0)
    w1 = vmax if w1 > vmax else (-vmax if w1 < -vmax else w1)
    ctrl[int(ud[H_FC])] = w0
    ctrl[int(ud[H_BC])] = w1
    if ud[H_HAS_TORQUE] != 0.0:
        qfrc[vp] = ds2
        qfrc[vy] = ds3
    if ud[H_HAS_ACT] != 0.0:
        s0, s1 = act[int(ud[H_FA])], act[int(ud[H_BA])]
    else:
        s0, s1 = w0, w1
    row = NOISE + 2 * K + NCOLS * slot
    vals = (t, th, ps, thd, psd, y0, y1, rp0, ry0, rp1, ry1, rp2, ry2, u0, u1, w0, w1, s0, s1,
            ds0, ds1, ds2, ds3, x0, x1, x2, x3, phi0, phi1, P0, P1, v0, v1)
    for i in range(NCOLS):
        ud[row + i] = vals[i]


@njit(cache=True, error_model="numpy")
def _control(m, d, o_time, o_qpos, o_qvel, o_act, o_ctrl, o_qfrc, o_ud, o_nud):
    """The body of mjcb_control: clock (RK4-aware call counting, as twin.sim.runtime) + tick."""
    if _i64_ptr(m)[o_nud // 8] < NOISE:
        return  # not a twin model (no room for the layout)
    dp = _i64_ptr(d)
    ud = _f64_ptr(dp[o_ud // 8])
    if ud[H_MAGIC] != MAGIC or ud[H_SIZE] != _i64_ptr(m)[o_nud // 8]:
        return  # not (or no longer: mj_resetData) configured by this module
    c = int(ud[H_CALLS])
    ud[H_CALLS] = c + 1
    cps = int(ud[H_CPS])
    if c % cps:
        return  # a later RK4 stage of the same step
    step = c // cps
    if step % int(ud[H_SPT]):
        return  # between ticks: zero-order hold
    if ud[H_STATUS] != STATUS_OK:
        return
    dt = ud[H_DT]
    now = _f64_ptr(d)[o_time // 8]
    if abs(now - step * dt) > 0.25 * dt:
        ud[H_STATUS] = STATUS_SEQUENCE
        ud[H_FAIL_T] = now
        return
    k = int(ud[H_TICK])
    if k >= int(ud[H_NTICKS]):
        return
    _sta3_tick(ud, _f64_ptr(dp[o_qpos // 8]), _f64_ptr(dp[o_qvel // 8]), _f64_ptr(dp[o_act // 8]),
               _f64_ptr(dp[o_ctrl // 8]), _f64_ptr(dp[o_qfrc // 8]), k)
    ud[H_TICK] = k + 1


_CALLBACK: Any = None
_COMPILE_INFO: dict = {}


def callback_pointer():
    """The ctypes function pointer to install with ``mujoco.set_mjcb_control`` (built once)."""
    global _CALLBACK
    if _CALLBACK is None:
        off = locate_offsets()
        t0 = time.perf_counter()
        _control.compile((types.intp,) * 2 + (types.int64,) * 8)
        t1 = time.perf_counter()
        o = (off.time, off.qpos, off.qvel, off.act, off.ctrl, off.qfrc_applied, off.userdata,
             off.model_nuserdata)
        o_time, o_qpos, o_qvel, o_act, o_ctrl, o_qfrc, o_ud, o_nud = o

        @cfunc(types.void(types.intp, types.intp), error_model="numpy")
        def mjcb_control(m, d):  # pragma: no cover - runs as C
            _control(m, d, o_time, o_qpos, o_qvel, o_act, o_ctrl, o_qfrc, o_ud, o_nud)

        t2 = time.perf_counter()
        cached = bool(_control.stats.cache_hits)
        _COMPILE_INFO.update(kernel_s=t1 - t0, kernel_from_cache=cached, wrapper_s=t2 - t1, total_s=t2 - t0,
                             cache_dir=str(_control._cache._cache_path) if hasattr(_control, "_cache") else None)
        _CALLBACK = mjcb_control
    return _CALLBACK.ctypes


def compile_info() -> dict:
    """How long the kernel took to compile or load from the on-disk cache, and the wrapper."""
    callback_pointer()
    return dict(_COMPILE_INFO)


# ---- host side: packing userdata, chunked stepping -----------------------------------

def check_compilable(scenario: Scenario, source: str = "<scenario>") -> None:
    """Raise a one-line ScenarioError unless the scenario has a compiled form."""
    law = scenario.controller.type
    if law not in COMPILED_LAWS:
        raise ScenarioError(source, "controller.backend",
                            f"the compiled backend supports {', '.join(COMPILED_LAWS)} only, got type {law!r} "
                            "(use backend: python)")
    for axis in ("pitch", "yaw"):
        kind = getattr(scenario.reference, axis).type
        if kind not in COMPILED_REFERENCES:
            raise ScenarioError(source, f"reference.{axis}.type", (
                f"the compiled backend supports {', '.join(COMPILED_REFERENCES)} references, got {kind!r} "
                "(use controller.backend: python)"))
    if len(scenario.disturbances) > MAX_DISTURBANCES:
        raise ScenarioError(source, "disturbances", f"the compiled backend takes at most {MAX_DISTURBANCES}")
    plant = scenario.plant
    actuator = getattr(plant, "actuator", None)
    if actuator is not None and getattr(actuator, "active", False):
        raise ScenarioError(source, "plant.actuator", "the compiled backend has no actuator stage "
                            "(use controller.backend: python)")
    if getattr(plant, "dummy_mass", None) is not None:
        raise ScenarioError(source, "plant.dummy_mass", "the compiled backend has no dummy mass "
                            "(use controller.backend: python)")


def plant_params(scenario: Scenario):
    """(nominal, simulated) parameters: ``plant.uncertainty`` perturbs the simulated set
    exactly as twin.sim.runtime does; the controller keeps the nominal one."""
    nominal = scenario.plant.resolved_params()
    unc = getattr(scenario.plant, "uncertainty", None)
    if not unc:
        return nominal, nominal
    from twin.plant.uncertainty import draw_factors, perturb

    return nominal, perturb(nominal, draw_factors(unc, scenario.seed))


def _pack_reference(ud: np.ndarray, base: int, profile) -> None:
    from twin.plant import references as refs

    if isinstance(profile, refs.Constant):
        vals = (0, profile.value)
    elif isinstance(profile, refs.Step):
        vals = (1, profile.initial, profile.final, profile.time)
    elif isinstance(profile, refs.Square):
        vals = (2, profile.amplitude, profile.period, profile.offset)
    elif isinstance(profile, refs.Sine):
        vals = (3, profile.amplitude, profile.frequency, profile.phase, profile.offset)
    elif isinstance(profile, refs.SmoothedSquare):
        vals = (4, profile.amplitude, profile.period, profile.max_rate, profile.max_accel, profile.offset)
    else:  # pragma: no cover - check_compilable rejects it first
        raise TypeError(profile)
    ud[base:base + len(vals)] = vals


class RunPlan:
    """One run prepared for the compiled callback: model, initial userdata, recording.

    Used by :class:`CompiledSimulation` (one MjData) and :mod:`twin.sim.batch` (a row of a
    Batch): ``load`` writes the initial state and userdata of the run into arrays of its
    MjData or Batch row; ``before_chunk``/``after_chunk`` stream noise in and rows out.
    """

    def __init__(self, scenario: Scenario, *, modifiers: Sequence[SpecModifier] = (),
                 source: str = "<scenario>", model_cache: dict | None = None, chunk_s: float = CHUNK_S) -> None:
        check_compilable(scenario, source)
        self.scenario = scenario
        self.params, self.plant_params = plant_params(scenario)
        self.K = ring_ticks(scenario, chunk_s)
        self.nuserdata = userdata_size(self.K)
        key = (self.plant_params, scenario.plant.stiffness, scenario.physics.timestep,
               scenario.physics.integrator, self.nuserdata)
        if model_cache is not None and not modifiers and key in model_cache:
            self.model = model_cache[key]  # runs that differ only in the controller share the plant
        else:
            self.model = build_model(self.plant_params, stiffness_mode=scenario.plant.stiffness,
                                     timestep=scenario.physics.timestep, integrator=scenario.physics.integrator,
                                     nuserdata=self.nuserdata, modifiers=modifiers)
            if model_cache is not None and not modifiers:
                model_cache[key] = self.model
        self.idx = joint_indices(self.model)
        # The Python law gives the numbers (observer matrices, map) and the signal names;
        # it is only read here, so runs with the same law and nominal plant share one.
        ckey = ("controller", self.params, scenario.controller.model_dump_json(), scenario.control_period)
        if model_cache is not None and ckey in model_cache:
            self.controller = model_cache[ckey]
        else:
            self.controller = scenario.controller.build(self.params.linear_model(), scenario.control_period,
                                                        self.params.v_max)
            if model_cache is not None:
                model_cache[ckey] = self.controller
        self.n_ticks = scenario.n_ticks
        spec = scenario.plant.sensors.spec()
        rng = np.random.default_rng(scenario.seed)  # as twin.plant.sensors.Encoders
        self.noise = (rng.standard_normal((self.n_ticks, 2)) * spec.noise_std) if spec.noise_std > 0 else None
        self.columns = PLANT_COLUMNS + tuple(f"ctrl.{c}" for c in self.controller.signal_names)
        self.recording: Recording | None = None  # allocated by load(), or handed in there
        self.userdata0 = self._pack(spec)
        self.done = 0  # ticks collected

    @property
    def structure(self) -> tuple:
        """What a Batch needs to be equal across its simulations."""
        m = self.model
        return (m.nq, m.nv, m.na, m.nu, m.nuserdata, int(m.opt.integrator), float(m.opt.timestep),
                self.scenario.steps_per_tick, self.n_ticks, self.K)

    def _pack(self, spec) -> np.ndarray:
        sc, idx, c, m = self.scenario, self.idx, self.controller, self.model
        ud = np.zeros(self.nuserdata)
        ud[H_MAGIC] = MAGIC
        ud[H_NTICKS] = self.n_ticks
        ud[H_CPS] = 4 if sc.physics.integrator == "RK4" else 1
        ud[H_SPT] = sc.steps_per_tick
        ud[H_DT] = m.opt.timestep
        ud[H_T] = sc.control_period
        ud[H_VMAX] = self.params.v_max
        ud[H_HAS_ACT] = 1.0 if m.na > 0 else 0.0
        ud[H_IP:H_BA + 1] = (idx.pitch_qpos, idx.yaw_qpos, idx.pitch_dof, idx.yaw_dof, idx.front_ctrl,
                             idx.back_ctrl, idx.front_act, idx.back_act)
        ud[H_RING_K] = self.K
        ud[H_QP] = 2 * math.pi / spec.pitch_counts_per_rev if spec.pitch_counts_per_rev else 0.0
        ud[H_QY] = 2 * math.pi / spec.yaw_counts_per_rev if spec.yaw_counts_per_rev else 0.0
        ud[H_NOISE] = 1.0 if self.noise is not None else 0.0
        ud[H_LAW] = 1.0
        ud[H_SIZE] = self.nuserdata
        gp, gy = c.gains
        ud[GAINS:GAINS + 6] = (gp.k1, gp.k2, gp.k3, gy.k1, gy.k2, gy.k3)
        obs = c.observer
        ud[AD:AD + 16] = [v for row in obs._ad for v in row]
        ud[BD:BD + 8] = [v for row in obs._bd for v in row]
        ud[LD:LD + 8] = [v for row in obs._ld for v in row]
        ud[INV:INV + 4] = [v for row in c.voltage_map._inv for v in row]
        ud[AL:AL + 8] = [v for row in c.voltage_map._al for v in row]
        ud[STATE:STATE + 4] = obs._x0
        _pack_reference(ud, REF, sc.reference.pitch.profile())
        _pack_reference(ud, REF + 8, sc.reference.yaw.profile())
        slots = {("voltage", "pitch"): 0, ("voltage", "yaw"): 1, ("torque", "pitch"): 2, ("torque", "yaw"): 3}
        for j, cfg in enumerate(sc.disturbances):
            dist, b = cfg.build(), DIST + 8 * j
            slot = slots[(dist.channel, dist.axis)]
            if cfg.type == "sinusoid":
                ud[b:b + 6] = (1, slot, dist.amplitude, dist.frequency, dist.phase, dist.offset)
            else:
                ud[b:b + 4] = (2, slot, dist.time, dist.value_after)
            if dist.channel == "torque":
                ud[H_HAS_TORQUE] = 1.0
        ud[H_NDIST] = len(sc.disturbances)
        return ud

    def load(self, qpos: np.ndarray, qvel: np.ndarray, userdata: np.ndarray,
             buffer: np.ndarray | None = None) -> None:
        """Initial state of the scenario (after a reset) and the run's userdata.

        ``buffer``: an (n_ticks, ncols) float array to record into (reused between runs
        by twin.sim.batch); by default the recording gets its own on the first load.
        """
        if buffer is not None:
            self.recording = Recording.from_arrays(self.columns, buffer)
        elif self.recording is None:
            # rows past recording.n are never read: no need to fill them (np.full costs a pass)
            self.recording = Recording.from_arrays(self.columns, np.empty((self.n_ticks, NCOLS)))
        ini, idx = self.scenario.plant.initial, self.idx
        qpos[idx.pitch_qpos] = ini.pitch_deg * D2R
        qpos[idx.yaw_qpos] = ini.yaw_deg * D2R
        qvel[idx.pitch_dof] = ini.pitch_rate_deg_s * D2R
        qvel[idx.yaw_dof] = ini.yaw_rate_deg_s * D2R
        userdata[:] = self.userdata0
        self.recording.n = 0
        self.done = 0

    def next_chunk(self, userdata: np.ndarray) -> int:
        """Ticks of the next chunk (0 when done); writes its encoder noise into userdata."""
        n = min(self.K, self.n_ticks - self.done)
        if n > 0 and self.noise is not None:
            userdata[NOISE:NOISE + 2 * n] = self.noise[self.done:self.done + n].ravel()
        return n

    def after_chunk(self, userdata: np.ndarray, n: int) -> None:
        """Copy the chunk's rows into the recording; raise on a failure the callback flagged."""
        if userdata[H_MAGIC] != MAGIC:
            t0 = self.done * self.scenario.control_period
            raise NonFiniteStateError(
                f"MuJoCo reset the simulation between t = {t0:.4f} s and "
                f"{t0 + n * self.scenario.control_period:.4f} s (bad acceleration: non-finite state)")
        got = int(userdata[H_TICK]) - self.done
        if got > 0:
            ring = userdata[NOISE + 2 * self.K:].reshape(self.K, NCOLS)
            self.recording.buffer[self.done:self.done + got] = ring[:got]
            self.done += got
            self.recording.n = self.done
        status = int(userdata[H_STATUS])
        if status == STATUS_NONFINITE_STATE:
            raise NonFiniteStateError(f"non-finite state at t = {userdata[H_FAIL_T]:.4f} s")
        if status == STATUS_NONFINITE_OUTPUT:
            raise NonFiniteStateError(f"non-finite controller output at t = {userdata[H_FAIL_T]:.4f} s")
        if status == STATUS_SEQUENCE:
            raise CallbackSequenceError(
                f"control callback out of sequence: mjData.time {userdata[H_FAIL_T]:.6f} s "
                "(was mj_forward called on this data during the run?)")
        if got != n:
            raise CallbackSequenceError(f"the compiled callback ran {got} ticks of a {n}-tick chunk "
                                        "(was another control callback installed?)")

    def result(self, status: str, error: str | None, wall_s: float) -> RunResult:
        c = self.controller
        return RunResult(self.scenario, self.recording, status, error, wall_s, tuple(c.signal_names),
                         tuple(c.sliding_names), self.model)


class CompiledSimulation:
    """The twin for one scenario with the compiled callback: same API and result as
    :class:`twin.sim.runtime.Simulation` (``driver`` must be ``callback``)."""

    def __init__(self, scenario: Scenario, *, modifiers: Sequence[SpecModifier] = (),
                 source: str = "<scenario>", model_cache: dict | None = None) -> None:
        self.plan = RunPlan(scenario, modifiers=modifiers, source=source, model_cache=model_cache)
        self.scenario = scenario
        self.model = self.plan.model
        self.data = mujoco.MjData(self.model)
        self.pointer = callback_pointer()
        self.reset()
        self.recording = self.plan.recording

    def reset(self) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.plan.load(self.data.qpos, self.data.qvel, self.data.userdata)

    def run(self, *, driver: str = "callback", progress: Callable[[float], None] | None = None) -> RunResult:
        if driver != "callback":
            raise ScenarioError("<run>", "driver", "the compiled backend runs in the control callback only")
        self.reset()
        m, d, plan = self.model, self.data, self.plan
        spt, ud = self.scenario.steps_per_tick, d.userdata
        status, error = "ok", None
        per_second = max(1, int(round(1.0 / (plan.K * self.scenario.control_period))))
        t0 = time.perf_counter()
        warns = WarningCapture().install()
        try:
            with control_callback(self.pointer):
                chunk = 0
                while (n := plan.next_chunk(ud)) > 0:
                    mujoco.mj_step(m, d, nstep=n * spt)
                    plan.after_chunk(ud, n)
                    self._check_warnings()
                    chunk += 1
                    if progress and (chunk % per_second == 0 or plan.done == plan.n_ticks):
                        progress(plan.done / plan.n_ticks)
        except (NonFiniteStateError, CallbackSequenceError) as err:
            status, error = "failed", str(err)
        except KeyboardInterrupt:
            status, error = "interrupted", "interrupted by the user"
        finally:
            warns.uninstall()
        return warns.settle(plan.result(status, error, time.perf_counter() - t0))

    def _check_warnings(self) -> None:
        for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
                  mujoco.mjtWarning.mjWARN_BADQVEL):
            if self.data.warning[w].number:
                raise NonFiniteStateError(
                    f"MuJoCo warning {w.name} at t = {self.data.time:.4f} s (non-finite state)")
