"""The one declaration of a run's ``mjData.userdata`` and of its recording row, as named slices.

The host packs userdata by these names (:mod:`twin.sim.kernels.pack`), the kernel
(:mod:`twin.sim.kernels.tick`) reads and writes the same slots through the module-level
integer offsets (numba freezes them as constants), and :class:`~twin.sim.recording.Recording`
names its columns from :data:`ROW`. Every slot is a float64; integers (indices, counts,
addresses below 2^53) are stored exactly.

Userdata, in order: the header (clock, sizes, indices, flags, the addresses of the
arrays the kernel reads and writes), the per-tick IO block of the laws
(:mod:`controllers.kernels`), the tick's plant values, the voltage map, the law's
parameters and state, the two packed references, the disturbances, the actuator
stage's parameters and states, the rate differentiator, then a variable tail (waypoint tables, delay lines)
whose positions the header holds.

The recording and noise buffers hold one block of consecutive ticks (all of them, or a
fixed number that the host hands on and refills, :mod:`twin.sim.recording`): tick ``k`` is
row ``k - block_start``.

Recording row: the plant columns of :data:`ROW` (fixed), then the law's signals
(``ctrl.*``), then the optional groups (measured rates, actuator outputs, dummy mass, rotor speeds)
at the columns the header holds.
"""

from __future__ import annotations

from collections.abc import Sequence

from controllers import kernels as laws
from controllers.layout import Layout
from twin.plant.actuator import ACT_PAR_SIZE, ACT_STATE_SIZE
from twin.plant.dummy_mass import QUAT_COLUMNS
from twin.plant.references import REF_SIZE
from twin.plant.rotor import SPEED_COLUMNS
from twin.plant.sensors import RATE_DIFF_SIZE

__all__ = ["UD", "ROW", "PLANT_COLUMNS", "MAGIC_VALUE", "row_columns",
           "STATUS_OK", "STATUS_NONFINITE_STATE", "STATUS_NONFINITE_OUTPUT", "STATUS_SEQUENCE", "STATUS_BLOCK_FULL",
           "LAW_HOST", "LAW_STA3", "LAW_AXIS_FRAME", "LAW_OPEN_LOOP", "DUMMY_COLUMNS", "HALF_BEGIN", "HALF_END"]


MAGIC_VALUE = 20261214.0
"""Marks a packed userdata (MuJoCo zeroes userdata when it resets a diverging simulation)."""
STATUS_OK, STATUS_NONFINITE_STATE, STATUS_NONFINITE_OUTPUT, STATUS_SEQUENCE, STATUS_BLOCK_FULL = 0, 1, 2, 3, 4
LAW_HOST, LAW_STA3, LAW_AXIS_FRAME, LAW_OPEN_LOOP = 0.0, 1.0, 2.0, 3.0
"""Law slot: a Python controller of the host, the 3-STA, the per-axis frame (pd, sta, ...),
open-loop voltage programs (controllers/open_loop.py)."""
HALF_BEGIN, HALF_END = 0, 1
"""The halves of a tick a host runs on many userdata rows at once (``rows_at`` of
twin.sim.kernels.jit): the measurements and references, or the commands."""

# ---- userdata ---------------------------------------------------------------------------
UD = Layout()
MAGIC = UD.add("magic")
SIZE = UD.add("size")                  # slots in use (nuserdata may be larger)
STATUS = UD.add("status")
FAIL_T = UD.add("fail_t")              # s: time of the failure
CALLS = UD.add("calls")                # callback calls so far
TICK = UD.add("tick")                  # ticks done (= rows recorded)
N_TICKS = UD.add("n_ticks")
CALLS_PER_STEP = UD.add("calls_per_step")   # 4 under RK4
STEPS_PER_TICK = UD.add("steps_per_tick")
TIMESTEP = UD.add("timestep")          # s
PERIOD = UD.add("period")              # s, control period T
V_MAX = UD.add("v_max")                # V
SIZES = UD.add("sizes", 6)             # nq nv na nu nbody nsite (lengths of the arrays below)
JOINTS = UD.add("joints", 4)           # qpos pitch, yaw; dof pitch, yaw
MOTORS = UD.add("motors", 4)           # ctrl front, back; act front, back (-1: no act)
QUANTA = UD.add("quanta", 2)           # encoder steps pitch, yaw (rad; 0: none)
HAS_NOISE = UD.add("has_noise")
RATE_INPUT = UD.add("rate_input")      # the law takes measured rates
HAS_RATE_NOISE = UD.add("has_rate_noise")
HAS_RATE_DIFF = UD.add("has_rate_diff")  # the rates are differentiated from the encoders
LAW = UD.add("law")
HOST_DIST = UD.add("host_dist")        # disturbances written by the host each tick
N_DIST = UD.add("n_dist")
DIST_AT = UD.add("dist_at")             # the packed disturbances (in the tail)
HAS_TORQUE = UD.add("has_torque")
HAS_STAGE = UD.add("has_stage")
DUMMY = UD.add("dummy", 4)             # on, qpos address, site id, body id
ROTOR = UD.add("rotor", 3)             # rig mode (twin/plant/rotor.py): on, qvel front spin, back spin
LAW_AT = UD.add("law_at")              # the law's tables (open-loop programs) in the tail
N_COLUMNS = UD.add("n_columns")
N_SIGNALS = UD.add("n_signals")
COL_CTRL = UD.add("col_ctrl")
COL_RATE = UD.add("col_rate")
COL_ACTUATOR = UD.add("col_actuator")
COL_DUMMY = UD.add("col_dummy")
COL_ROTOR = UD.add("col_rotor")
BLOCK_START = UD.add("block_start")    # tick of the first row of the buffers below
BLOCK_ROWS = UD.add("block_rows")      # rows of the buffers below (n_ticks: the whole run in one block)
PTR_REC = UD.add("ptr_recording")      # (block_rows, n_columns) rows, ticks block_start, block_start + 1, ...
PTR_NOISE = UD.add("ptr_noise")        # (block_rows, 2) encoder noise of the same ticks, rad
PTR_RATE_NOISE = UD.add("ptr_rate_noise")  # (block_rows, 2) rate noise of the same ticks, rad/s
PTR_DATA = UD.add("ptr_data", 7)       # qpos qvel act ctrl qfrc_applied xpos site_xpos (Python backend)
HEADER_SIZE = UD.size
IO = UD.add("io", laws.IO_SIZE)        # y, r, u, signals (controllers.kernels)
TICK_IO = UD.add("tick_io", 5)         # t, then the true state of the tick
ROTOR_IO = UD.add("rotor_io", 2)       # rad/s: the rotor speeds of the tick (rig mode)
HOST_DIST_IO = UD.add("host_dist_io", 4)
VMAP = UD.add("voltage_map", laws.VMAP_SIZE)
LAW_PAR = UD.add("law_params", max(laws.S3_PAR_SIZE, laws.AX_PAR_SIZE))
LAW_STATE = UD.add("law_state", max(laws.S3_STATE_SIZE, laws.AX_STATE_SIZE))
REF_PITCH = UD.add("ref_pitch", REF_SIZE)
REF_YAW = UD.add("ref_yaw", REF_SIZE)
ACT_PAR = UD.add("actuator_params", ACT_PAR_SIZE)
ACT_STATE = UD.add("actuator_state", 2 * ACT_STATE_SIZE)
RATE_DIFF = UD.add("rate_diff", RATE_DIFF_SIZE)   # twin.plant.sensors.differentiate
TAIL = UD.size                         # disturbances, waypoint tables, delay lines, the law's tables

# ---- recording row ----------------------------------------------------------------------
ROW = Layout()
R_T = ROW.add("t")
R_STATE = ROW.add("state", 4)
R_MEAS = ROW.add("meas", 2)
R_REF = ROW.add("ref", 6)
R_U_CMD = ROW.add("u_cmd", 2)
R_U_APPLIED = ROW.add("u_applied", 2)
R_ACT = ROW.add("act", 2)
R_DIST = ROW.add("dist", 4)

_NAMES = {
    "t": ("",), "state": ("pitch", "yaw", "pitch_rate", "yaw_rate"), "meas": ("pitch", "yaw"),
    "ref": ("pitch", "yaw", "pitch_rate", "yaw_rate", "pitch_accel", "yaw_accel"),
    "u_cmd": ("front", "back"), "u_applied": ("front", "back"), "act": ("front", "back"),
    "dist": ("voltage_pitch", "voltage_yaw", "torque_pitch", "torque_yaw"),
}
PLANT_COLUMNS = tuple(g if n == "" else f"{g}.{n}" for g in ROW.slices for n in _NAMES[g])
"""Names of the fixed columns (see :mod:`twin.sim.recording` for units)."""
RATE_COLUMNS = ("meas.pitch_rate", "meas.yaw_rate")
ACTUATOR_COLUMNS = ("u_actuator.front", "u_actuator.back")
DUMMY_COLUMNS = ("dummy.x", "dummy.y", "dummy.z", "dummy.swing") + QUAT_COLUMNS


def row_columns(signals: Sequence[str], *, rate_input: bool, actuator: bool,
                dummy: bool, rotor: bool = False) -> tuple[tuple[str, ...], dict[str, int]]:
    """The run's column names and the first column of each variable group (-1: absent)."""
    cols = list(PLANT_COLUMNS)
    at = {"ctrl": len(cols)}
    cols += [f"ctrl.{s}" for s in signals]
    for name, on, group in (("rate", rate_input, RATE_COLUMNS), ("actuator", actuator, ACTUATOR_COLUMNS),
                            ("dummy", dummy, DUMMY_COLUMNS), ("rotor", rotor, SPEED_COLUMNS)):
        at[name] = len(cols) if on else -1
        if on:
            cols += group
    return tuple(cols), at
