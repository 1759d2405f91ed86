"""The control tick's two halves for N environments, each on a userdata row of its own.

An environment step is a scenario run's control tick cut where the law runs, with the
policy's command in the law's place::

    end    (tick k):     u_applied = clip(u + d_voltage(t_k), -v_max, v_max) -> actuator stage
                         -> mjData.ctrl;  d_torque(t_k) -> mjData.qfrc_applied
    physics:             n_substeps mj_step (the caller's)
    begin  (tick k + 1): true state -> encoders (quantization + noise), references at t_{k+1}

``begin`` and ``end`` are the tick's own functions (:mod:`twin.sim.kernels.tick`): compiled,
all environments in one call (``rows_at`` of :mod:`twin.sim.kernels.jit`),
when numba's disk cache holds them, else the same functions as plain Python, one
environment at a time (:mod:`twin.sim.kernels.select`; bit-identical). Each environment's userdata row
is packed by :func:`twin.sim.kernels.pack.pack_run` as for a run whose law is the host's
(``controller.type: policy``), with one more tick than the episode has steps (the
observation after the last step); its recording rows and its encoder noise live here.

Memory: each environment keeps the recording rows of its episode, ``(n_steps + 1) x
n_columns`` float64 (1.1 MB for the 60 s ``track`` task at 100 Hz).
"""

from __future__ import annotations

from collections.abc import Callable
from types import SimpleNamespace

import mujoco
import mujoco.batch
import numpy as np

from twin.core.errors import NonFiniteStateError
from twin.sim.instance import PlantInstance
from twin.sim.kernels import layout as L
from twin.sim.kernels.layout import HALF_BEGIN, HALF_END
from twin.sim.kernels.pack import LawPack, pack_run, write_addresses

__all__ = ["TickRows", "HOST_LAW", "batch_rows"]

HOST_LAW = LawPack(L.LAW_HOST, (), (), (), (), False)
"""The law slot of an environment's userdata: the host's (the policy), no signals, no rate input."""


class TickRows:
    """Userdata rows, recording rows and noise of ``n`` environments of one plant, and their ticks.

    Args:
        instance: the plant (its scenario at the environment's control period).
        n: environments.
        n_ticks: ticks per episode (the episode's steps + 1).
        noise: the encoders add noise (the rows of :attr:`noise`, written per episode).
    """

    def __init__(self, instance: PlantInstance, n: int, n_ticks: int, *, noise: bool) -> None:
        packed = pack_run(instance, HOST_LAW)
        template = packed.userdata[:int(packed.userdata[L.SIZE])]
        template[L.N_TICKS] = n_ticks
        template[L.HAS_NOISE] = float(noise)
        template[L.DUMMY] = 0.0  # no dummy-mass columns: nothing computes its position between the physics steps
        self.columns = packed.columns
        self.ud = np.tile(template, (n, 1))
        """(n, size) userdata rows (:mod:`twin.sim.kernels.layout`)."""
        self.recording = np.zeros((n, n_ticks, len(packed.columns)))
        """(n, n_ticks, n_columns) rows the tick writes (:data:`columns`)."""
        self.noise = np.zeros((n, n_ticks, 2)) if noise else None
        """(n, n_ticks, 2) encoder noise of each environment's episode, rad."""
        self._rows = list(self.ud)
        self._packed = [template] * n
        self._all = np.arange(n, dtype=np.int64)
        self._compiled = _compiled_rows()
        self._plain: list[dict[str, Callable] | None] = [None] * n

    def bind(self, i: int, data) -> None:
        """Run environment ``i`` on ``data``'s arrays (an MjData, or any object with its qpos, qvel,
        act, ctrl, qfrc_applied, xpos and site_xpos as C-contiguous float64 arrays that stay put)."""
        ud = self._rows[i]
        ud[:] = self._packed[i]
        noise = self.noise[i] if self.noise is not None else None
        write_addresses(ud, recording=self.recording[i], noise=noise, rate_noise=None, data=data)
        self._packed[i] = ud.copy()
        if self._compiled is None:
            from twin.sim.kernels.plain import plain_entries

            self._plain[i] = plain_entries(ud, data, self.recording[i], noise, None)

    def restart(self, i: int) -> None:
        """Environment ``i`` back at tick 0 (its actuator stage emptied, its addresses kept)."""
        self._rows[i][:] = self._packed[i]

    def begin(self, ids: np.ndarray | None = None) -> None:
        """Measurements and references of the current tick of the environments ``ids`` (int64 indices;
        all: None) into their IO blocks."""
        self._run(HALF_BEGIN, "begin_at", ids, "state")

    def end(self, ids: np.ndarray | None = None) -> None:
        """Apply the commands in the IO blocks of the environments ``ids`` (int64 indices; all: None):
        ctrl, qfrc_applied; their ticks + 1."""
        self._run(HALF_END, "end_at", ids, "command")

    def _run(self, half: int, plain_name: str, ids: np.ndarray | None, what: str) -> None:
        ids = self._all if ids is None else ids
        if self._compiled is not None:
            failed = self._compiled(self.ud, ids, half)
        else:
            failed = next((1 for i in ids.tolist() if self._plain[i][plain_name](self._rows[i])), 0)
        if failed:
            ud = self.ud[ids[np.flatnonzero(self.ud[ids, L.STATUS])[0]]]
            raise NonFiniteStateError(f"non-finite {what} at step {int(ud[L.TICK])}")


def batch_rows(batch: mujoco.batch.Batch, model: mujoco.MjModel) -> list[SimpleNamespace]:
    """Each simulation of ``batch`` as the arrays :meth:`TickRows.bind` takes: its rows of the bound
    state fields (qpos, qvel, act, ctrl, qfrc_applied: views of the Batch's state rows) and zeros
    for the body and site positions (only a run's dummy-mass columns read them, which an environment
    does not record)."""
    fields = {name: batch.bind(name) for name in ("qpos", "qvel", "act", "ctrl", "qfrc_applied")}
    return [SimpleNamespace(**{name: rows[i] for name, rows in fields.items()}, xpos=np.zeros((model.nbody, 3)),
                            site_xpos=np.zeros((model.nsite, 3))) for i in range(batch.nsim)]


def _compiled_rows() -> Callable | None:
    """The compiled ``rows_at`` (:func:`twin.sim.kernels.select.compiled_entries`) as its compiled
    function (what a call of the numba dispatcher resolves to, without its per-call typing), or
    None for the plain tick."""
    from twin.sim.kernels.select import compiled_entries

    entries = compiled_entries()
    if entries is None:
        return None
    from twin.sim.kernels.jit import ENTRY_SIGNATURES

    return entries["rows_at"].compile(ENTRY_SIGNATURES["rows_at"])
