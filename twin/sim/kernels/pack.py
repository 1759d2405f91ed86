"""Host side of the kernel: a run's initial userdata, packed by the names of :mod:`twin.sim.kernels.layout`.

The law's numbers come from the validated controller config: the law object it builds
(:mod:`controllers`) keeps them in the kernels' layout (``kernel_params``,
``kernel_state``, ``voltage_map.packed``). The plant's numbers come from the
:class:`~twin.sim.instance.PlantInstance`. Addresses (recording, noise, and for the
Python backend the arrays of mjData) are written by :func:`write_addresses` once a run's
buffers exist; the tick of the buffers' first row (``BLOCK_START``) by the host as it moves a
block recording on (:class:`twin.sim.recording.RowFeed`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from controllers import kernels as lk
from controllers.axis_law import AxisLawController
from controllers.base import Controller
from controllers.linear_model import LinearModel
from controllers.open_loop import OpenLoopController, program_table
from controllers.sta3 import Sta3Controller
from twin.plant.actuator import ACT_PAR_SIZE, ACT_STATE_SIZE, actuator_params
from twin.plant.disturbances import DisturbanceSet
from twin.plant.references import REF_HOST, REF_SIZE, Profile
from twin.plant.rotor import rotor_dofs
from twin.plant.sensors import rate_diff_params
from twin.sim.kernels import layout as L

__all__ = ["LawPack", "law_pack", "host_law_pack", "PackedRun", "pack_run", "tail_size", "law_tail_size",
           "write_addresses"]


@dataclass(frozen=True)
class LawPack:
    """A law as the kernel runs it: kind (layout.LAW_*), parameters, initial state, names."""

    kind: float
    params: tuple[float, ...]
    state: tuple[float, ...]
    signal_names: tuple[str, ...]
    sliding_names: tuple[str, ...]
    rate_input: bool
    voltage_map: tuple[float, ...] = ()
    """The law's voltage map (controllers.kernels VMAP block: inverse, then cancelled rows); () for a host law."""
    tables: tuple[float, ...] = ()
    """Slots the law reads in the tail (the open-loop programs; ``params`` hold offsets into them)."""


def law_pack(config, model: LinearModel, period: float, v_max: float) -> LawPack:
    """The kernel form of the built-in law of a ``controller`` config (twin.config.controller_configs):
    the parameters and initial state the law's class keeps in the kernels' layout."""
    ctrl = config.build(model, period, v_max)
    if isinstance(ctrl, OpenLoopController):
        return LawPack(L.LAW_OPEN_LOOP, ctrl.kernel_params(), ctrl.kernel_state(), (), (), False, (),
                       ctrl.kernel_tables())
    kinds = ((Sta3Controller, L.LAW_STA3), (AxisLawController, L.LAW_AXIS_FRAME))
    kind = next((kind for cls, kind in kinds if isinstance(ctrl, cls)), None)
    if kind is None:
        raise TypeError(f"no kernel for the controller {type(ctrl).__name__}")
    return LawPack(kind, ctrl.kernel_params(), ctrl.kernel_state(), tuple(ctrl.signal_names),
                   tuple(ctrl.sliding_names), bool(getattr(ctrl, "rate_input", False)),
                   tuple(ctrl.voltage_map.packed.tolist()))


def law_tail_size(config) -> int:
    """Tail slots of the law of a ``controller`` config (its open-loop programs)."""
    return len(program_table(*config.programs())[0]) if config.type == "open_loop" else 0


def host_law_pack(controller: Controller) -> LawPack:
    """A Python controller of the host's (``update`` between the kernel's begin and end)."""
    names = tuple(controller.signal_names)
    if len(names) > lk.MAX_SIGNALS:
        raise ValueError(f"a controller logs at most {lk.MAX_SIGNALS} signals, got {len(names)}")
    return LawPack(L.LAW_HOST, (), (), names, tuple(controller.sliding_names),
                   bool(getattr(controller, "rate_input", False)))


def tail_size(reference_pitch: Profile, reference_yaw: Profile, disturbances: DisturbanceSet, n_delay: int) -> int:
    """Slots after the fixed layout: the disturbances, the waypoint tables and the two delay lines."""
    return len(disturbances.pack()) + len(reference_pitch.table()) + len(reference_yaw.table()) + 2 * n_delay


@dataclass
class PackedRun:
    """A run's initial userdata (addresses not yet written) and its recording columns."""

    userdata: np.ndarray
    columns: tuple[str, ...]


def pack_run(instance, law: LawPack, *, host_reference: tuple[bool, bool] = (False, False),
             host_disturbances: bool = False) -> PackedRun:
    """Pack the scenario of ``instance`` (a twin.sim.instance.PlantInstance) with ``law``.

    ``host_reference`` (pitch, yaw) / ``host_disturbances``: the host writes these each
    tick (the live viewer's references and slider disturbances).
    """
    sc, idx, m = instance.scenario, instance.idx, instance.model
    ud = np.zeros(instance.nuserdata)
    ud[L.MAGIC] = L.MAGIC_VALUE
    ud[L.N_TICKS] = sc.n_ticks
    ud[L.CALLS_PER_STEP] = 4 if sc.physics.integrator == "RK4" else 1
    ud[L.STEPS_PER_TICK] = sc.steps_per_tick
    ud[L.TIMESTEP] = m.opt.timestep
    ud[L.PERIOD] = sc.control_period
    ud[L.V_MAX] = instance.nominal.v_max
    ud[L.UD["sizes"]] = (m.nq, m.nv, m.na, m.nu, m.nbody, m.nsite)
    ud[L.UD["joints"]] = (idx.pitch_qpos, idx.yaw_qpos, idx.pitch_dof, idx.yaw_dof)
    ud[L.UD["motors"]] = (idx.front_ctrl, idx.back_ctrl, *((idx.front_act, idx.back_act) if m.na > 0 else (-1, -1)))
    spec = sc.plant.sensors.spec()
    ud[L.UD["quanta"]] = [2 * math.pi / c if c else 0.0 for c in (spec.pitch_counts_per_rev, spec.yaw_counts_per_rev)]
    ud[L.HAS_NOISE] = instance.encoder_noise is not None
    ud[L.RATE_INPUT] = law.rate_input
    differentiated = law.rate_input and sc.plant.sensors.rate == "differentiated"
    ud[L.HAS_RATE_DIFF] = differentiated
    ud[L.HAS_RATE_NOISE] = law.rate_input and not differentiated and instance.rate_noise is not None
    if differentiated:
        ud[L.UD["rate_diff"]] = rate_diff_params(sc.control_period, sc.plant.sensors.rate_filter_hz)
    ud[L.LAW] = law.kind
    # the law
    ud[L.VMAP:L.VMAP + len(law.voltage_map)] = law.voltage_map
    ud[L.LAW_PAR:L.LAW_PAR + len(law.params)] = law.params
    ud[L.LAW_STATE:L.LAW_STATE + len(law.state)] = law.state
    # references and the tail
    tail = L.TAIL
    for base, profile, host in ((L.REF_PITCH, instance.reference_pitch, host_reference[0]),
                                (L.REF_YAW, instance.reference_yaw, host_reference[1])):
        if host:
            ud[base] = REF_HOST
            continue
        ud[base:base + REF_SIZE] = profile.pack(tail)
        table = profile.table()
        ud[tail:tail + len(table)] = table
        tail += len(table)
    # disturbances
    dist = instance.disturbances
    packed = dist.pack()
    ud[tail:tail + len(packed)] = packed
    ud[L.DIST_AT] = tail
    tail += len(packed)
    ud[L.N_DIST] = len(dist.items)
    ud[L.HAS_TORQUE] = dist.has_torque
    ud[L.HOST_DIST] = host_disturbances
    # the law's tables
    ud[L.LAW_AT] = tail
    ud[tail:tail + len(law.tables)] = law.tables
    tail += len(law.tables)
    # rig mode: the rotor speeds
    spin = rotor_dofs(m)
    if spin:
        ud[L.UD["rotor"]] = (1.0, *spin)
    # actuator stage
    act = sc.plant.actuator
    if act.active:
        ud[L.HAS_STAGE] = 1.0
        params = actuator_params(act, sc.control_period)
        ud[L.ACT_PAR:L.ACT_PAR + ACT_PAR_SIZE] = params
        n = int(params[0])
        for ch in (0, 1):
            ud[L.ACT_STATE + ch * ACT_STATE_SIZE + 7] = tail
            tail += n
    # dummy mass
    dummy = instance.dummy_mass
    if dummy is not None:
        ud[L.UD["dummy"]] = (1.0, dummy.qpos_adr, dummy.site, dummy.body)
    columns, at = L.row_columns(law.signal_names, rate_input=law.rate_input, actuator=act.active,
                                dummy=dummy is not None, rotor=bool(spin))
    ud[L.N_COLUMNS] = len(columns)
    ud[L.N_SIGNALS] = len(law.signal_names)
    ud[L.COL_CTRL], ud[L.COL_RATE], ud[L.COL_ACTUATOR], ud[L.COL_DUMMY] = at["ctrl"], at["rate"], at["actuator"], \
        at["dummy"]
    ud[L.COL_ROTOR] = at["rotor"]
    ud[L.SIZE] = tail
    if tail > instance.nuserdata:  # pragma: no cover - sized by tail_size
        raise ValueError("userdata too small for the run")
    return PackedRun(ud, columns)


def _address(a: np.ndarray | None) -> float:
    if a is None:
        return 0.0
    if not (a.flags.c_contiguous and a.dtype == np.float64):
        raise ValueError("kernel buffers must be C-contiguous float64 arrays")
    addr = a.ctypes.data
    if addr >= 2 ** 53:  # pragma: no cover - x86-64 and arm64 user addresses are below 2^48
        raise ValueError("address beyond 2^53: cannot be stored exactly in a float64 slot")
    return float(addr)


def write_addresses(ud: np.ndarray, *, recording: np.ndarray, noise: np.ndarray | None,
                    rate_noise: np.ndarray | None, data=None) -> None:
    """Write the addresses (numpy's ``.ctypes.data``) of a run's buffers into its userdata, and their
    rows (``BLOCK_ROWS``: the recording's; the noise buffers hold the same ticks); with ``data`` (an
    MjData) also those of its qpos, qvel, act, ctrl, qfrc_applied, xpos and site_xpos."""
    rows = recording.shape[0]
    for a in (noise, rate_noise):
        if a is not None and a.shape != (rows, 2):
            raise ValueError(f"noise buffers must be ({rows}, 2) like the recording's rows, got {a.shape}")
    ud[L.BLOCK_ROWS] = rows
    ud[L.PTR_REC] = _address(recording)
    ud[L.PTR_NOISE] = _address(noise)
    ud[L.PTR_RATE_NOISE] = _address(rate_noise)
    if data is not None:
        arrays = (data.qpos, data.qvel, data.act, data.ctrl, data.qfrc_applied, data.xpos, data.site_xpos)
        ud[L.PTR_DATA:L.PTR_DATA + 7] = [_address(a) if a.size else 0.0 for a in arrays]
