"""The Python backend: one run of a scenario, the shared tick called from a thin Python callback.

Data flow per control tick (period T = steps_per_tick x timestep), written once in
:mod:`twin.sim.kernels.tick` for both backends::

    true state (qpos, qvel) -> encoders -> law -> u_cmd
    u_applied = clip(u_cmd + d_voltage, -v_max, v_max) -> actuator stage -> mjData.ctrl (held)
    d_torque -> mjData.qfrc_applied (held until the next tick)

The run's state and settings live in ``mjData.userdata`` (packed by
:mod:`twin.sim.kernels.pack`); the host writes the addresses of mjData's arrays and of
its recording and noise buffers there once per run, so each callback call is one call
of the jit-compiled entry point with that one array. While numba's disk cache holds no
compiled tick (a first run on a machine), the same tick runs as plain Python
(:mod:`twin.sim.kernels.plain`, the same recording to the last bit) and the cache is
built in the background (:mod:`twin.sim.kernels.select`): no run waits for a compile.
Two drivers give the same trajectory to the last bit:

* ``callback`` (default): the tick runs inside ``mjcb_control``. MuJoCo calls the
  callback once per ``mj_step`` (4 times under RK4, at the stage times); the kernel
  counts the calls and acts only on the first stage of every ``steps_per_tick``-th
  step, checking that ``mjData.time`` is that tick's time; physics is stepped in chunks
  by ``mj_step(..., nstep)``.
* ``loop``: no callback; Python runs the tick, then ``mj_step`` ``steps_per_tick`` times.

A Python :class:`~controllers.base.Controller` of the user's (``Simulation(sc,
controller=...)``) runs between the kernel's measurement and actuation halves; so do
references and disturbances the host replaces (``ref_pitch``, ``ref_yaw``,
``disturbances``, set before :meth:`Simulation.reset`: the live viewer's).

With ``block_s`` the recording holds one block of ticks that the host hands to ``run``'s
``on_rows`` after each simulated second and reuses when full (flat memory for long runs:
:class:`~twin.sim.recording.RowFeed`); the rows handed on are the whole-run recording to
the last bit.

If the state or a command becomes non-finite the run stops with
:class:`~twin.core.errors.NonFiniteStateError`; what was recorded up to then is kept in the
result (``status = "failed"``), as it is on Ctrl-C (``status = "interrupted"``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import mujoco
import numpy as np

from controllers import kernels as lk
from controllers.base import Controller
from twin.core.errors import CallbackSequenceError, ControllerError, NonFiniteStateError
from twin.core.mj_warnings import WarningCapture
from twin.config.scenario import Scenario
from twin.plant.model import SpecModifier
from twin.plant.rotor import rotor_dofs
from twin.core.callback import control_callback
from twin.config.capabilities import COMPILED_LAWS
from twin.sim.instance import PlantInstance
from twin.sim.interrupts import Interrupted
from twin.sim.kernels import layout as L
from twin.sim.kernels.pack import host_law_pack, law_pack, pack_run, write_addresses
from twin.sim.recording import Recording, RowFeed, RowSink

__all__ = ["Simulation", "RunResult", "Driver", "failure_of", "check_warnings", "ticks_done", "block_rows"]

Driver = Literal["callback", "loop"]


@dataclass
class RunResult:
    """What a run produced: the recording (complete or up to the failure) and its status."""

    scenario: Scenario
    recording: Recording
    status: Literal["ok", "failed", "interrupted"]
    error: str | None
    wall_s: float
    controller_signals: tuple[str, ...]
    sliding_names: tuple[str, ...]
    model: mujoco.MjModel = field(repr=False)
    warnings: str | None = None  # MuJoCo's warnings of the run, one line (twin/core/mj_warnings.py)


def failure_of(ud: np.ndarray) -> Exception | None:
    """The exception of the failure the kernel flagged in a run's userdata, or None."""
    status, t = int(ud[L.STATUS]), ud[L.FAIL_T]
    if status == L.STATUS_NONFINITE_STATE:
        return NonFiniteStateError(f"non-finite state at t = {t:.4f} s")
    if status == L.STATUS_NONFINITE_OUTPUT:
        return NonFiniteStateError(f"non-finite controller output at t = {t:.4f} s")
    if status == L.STATUS_SEQUENCE:
        return CallbackSequenceError(
            f"control callback out of sequence: mjData.time {t:.6f} s "
            "(was mj_forward called on this data during the run?)")
    if status == L.STATUS_BLOCK_FULL:
        return CallbackSequenceError(f"the recording block was full at mjData.time {t:.6f} s "
                                     "(the host stepped past the block's end)")
    return None


def ticks_done(ud: np.ndarray, recording: Recording) -> int:
    """Ticks the kernel has done: its tick count, or, if MuJoCo reset the simulation after a
    bad acceleration (which zeroes userdata), the ticks before the first row of the block
    whose time is NaN (the host marks the block's first row so when it packs a run or moves
    on to the next block, the kernel the next row after each row it writes; rows further on
    may hold anything)."""
    if ud[L.MAGIC] == L.MAGIC_VALUE:
        return int(ud[L.TICK])
    unset = np.flatnonzero(np.isnan(recording.buffer[:, L.R_T]))
    return recording.start + (int(unset[0]) if unset.size else recording.buffer.shape[0])


def block_rows(n_ticks: int, chunk_ticks: int, block_s: float | None, period: float) -> int:
    """Rows of a run's recording: all ``n_ticks`` (``block_s`` None), or the whole chunks of
    ``chunk_ticks`` ticks nearest to ``block_s`` simulated seconds (at least one), at most ``n_ticks``."""
    if block_s is None:
        return n_ticks
    chunks = max(1, int(round(block_s / (chunk_ticks * period))))
    return min(n_ticks, chunks * chunk_ticks)


def check_warnings(data: mujoco.MjData) -> None:
    """MuJoCo resets the state on a bad acceleration; report that as a failure."""
    for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
              mujoco.mjtWarning.mjWARN_BADQVEL):
        if data.warning[w].number:
            raise NonFiniteStateError(f"MuJoCo warning {w.name} at t = {data.time:.4f} s (non-finite state)")


class Simulation:
    """The twin for one scenario: plant, data, law, recording (see the module docstring).

    Args:
        scenario: a validated scenario.
        modifiers: extra MjSpec modifiers (applied after the parameter set).
        controller: a Python :class:`~controllers.base.Controller` to run instead of the
            scenario's built-in law (its kernel).
        block_s: record in blocks of about this many simulated seconds (whole seconds), handed
            to ``run``'s ``on_rows`` as the run goes (flat memory, :mod:`twin.sim.recording`);
            None: the whole run stays in ``recording``.
    """

    def __init__(self, scenario: Scenario, *, modifiers: Sequence[SpecModifier] = (),
                 controller: Controller | None = None, block_s: float | None = None) -> None:
        from twin.sim.kernels.select import compiled_entries

        self.scenario = scenario
        spt = scenario.steps_per_tick
        self._chunk_steps = max(spt, int(round(1.0 / scenario.physics.timestep / spt)) * spt)  # ~1 s of simulation
        rows = block_rows(scenario.n_ticks, self._chunk_steps // spt, block_s, scenario.control_period)
        self.instance = PlantInstance.from_scenario(scenario, modifiers=modifiers, noise_rows=rows)
        self.params = self.instance.nominal          # what the controller knows
        self.plant_params = self.instance.params     # what the twin simulates
        self.uncertainty_factors = self.instance.uncertainty_factors
        self.model = self.instance.model
        self.data = mujoco.MjData(self.model)
        self.idx = self.instance.idx
        T, vmax, lin = scenario.control_period, self.params.v_max, self.params.linear_model()
        if controller is None and scenario.controller.type not in COMPILED_LAWS:  # no kernel (policy): host
            controller = scenario.controller.build(lin, T, vmax)
        self.host_controller = controller
        self.controller: Controller = controller if controller is not None else scenario.controller.build(
            lin, T, vmax)
        self.law = host_law_pack(controller) if controller is not None else law_pack(scenario.controller, lin, T,
                                                                                     vmax)
        self.n_ticks = scenario.n_ticks
        self.ref_pitch, self.ref_yaw = self.instance.reference_pitch, self.instance.reference_yaw
        self.disturbances = self.instance.disturbances
        self.dummy_mass = self.instance.dummy_mass
        self.rate_input = self.law.rate_input
        columns, _ = L.row_columns(self.law.signal_names, rate_input=self.rate_input,
                                   actuator=scenario.plant.actuator.active, dummy=self.dummy_mass is not None,
                                   rotor=bool(rotor_dofs(self.model)))
        self.recording = Recording.from_arrays(columns, np.full((rows, len(columns)), np.nan))
        self.feed = RowFeed(self.recording, self.instance.noise, self.n_ticks)
        self._compiled = compiled_entries()
        self.tick_backend = "compiled" if self._compiled is not None else "plain"  # the same results either way
        self._entries: dict = {}
        self.reset()

    def reset(self) -> None:
        """Initial state of the scenario, law reset, recording emptied."""
        m, d, inst = self.model, self.data, self.instance
        mujoco.mj_resetData(m, d)
        inst.set_initial(d.qpos, d.qvel)
        host_ref = (self.ref_pitch is not inst.reference_pitch, self.ref_yaw is not inst.reference_yaw)
        host_dist = self.disturbances is not inst.disturbances
        packed = pack_run(inst, self.law, host_reference=host_ref, host_disturbances=host_dist)
        if packed.columns != self.recording.columns:  # pragma: no cover - one layout for both
            raise AssertionError("recording columns differ from the packed layout")
        d.userdata[:] = packed.userdata
        write_addresses(d.userdata, recording=self.recording.buffer, noise=inst.encoder_noise,
                        rate_noise=inst.rate_noise, data=d)
        if self._compiled is not None:
            self._entries = self._compiled
        else:
            from twin.sim.kernels.plain import plain_entries

            self._entries = plain_entries(d.userdata, d, self.recording.buffer, inst.encoder_noise, inst.rate_noise)
        self.recording.buffer[0, L.R_T] = np.nan  # see ticks_done
        if self.host_controller is not None:
            self.host_controller.reset()
        self._host = self.host_controller is not None or any(host_ref) or host_dist
        self._host_ref, self._host_dist = host_ref, host_dist
        self.feed.begin(d.userdata)

    # -- the tick ---------------------------------------------------------------------

    def _raise_failure(self) -> None:
        self.recording.n = ticks_done(self.data.userdata, self.recording)
        err = failure_of(self.data.userdata)
        if err is None:  # pragma: no cover - the kernel returns a status only with a failure
            raise AssertionError("the kernel returned a status without a failure")
        raise err

    def _host_tick(self) -> None:
        """One tick with the host's parts (controller, references, disturbances) in Python."""
        ud, e = self.data.userdata, self._entries
        if e["begin_at"](ud):
            self._raise_failure()
        t = ud[L.TICK_IO]
        io = L.IO
        if self._host_ref[0]:
            ud[io + lk.IO_R], ud[io + lk.IO_R + 2], ud[io + lk.IO_R + 4] = self.ref_pitch(t)
        if self._host_ref[1]:
            ud[io + lk.IO_R + 1], ud[io + lk.IO_R + 3], ud[io + lk.IO_R + 5] = self.ref_yaw(t)
        if self._host_dist:
            ud[L.HOST_DIST_IO:L.HOST_DIST_IO + 4] = self.disturbances.sample(t)
        c = self.host_controller
        if c is None:
            e["law_at"](ud)
        else:
            y = tuple(ud[io + lk.IO_Y:io + lk.IO_Y + (4 if self.rate_input else 2)].tolist())
            r = tuple(ud[io + lk.IO_R:io + lk.IO_R + 6].tolist())
            try:
                ud[io + lk.IO_U:io + lk.IO_U + 2] = c.update(t, y, r)
                sig = c.signals()
            except Interrupted:
                raise
            except BaseException as err:  # noqa: BLE001 - whatever the user's law raises (SystemExit too) fails the run
                raise ControllerError(f"the controller {type(c).__name__} raised {type(err).__name__}: {err} "
                                      f"at t = {t:.4f} s") from err
            ud[io + lk.IO_SIG:io + lk.IO_SIG + len(sig)] = sig
        if e["end_at"](ud):
            self._raise_failure()

    def _callback(self):
        """The mjcb_control of this run: with the compiled tick and nothing of the host's in it, the compiled
        backend's C callback (loaded from numba's disk cache; no Python call per step); else a Python
        function, one call of the tick's entry point per callback call."""
        ud = self.data.userdata
        if not self._host and self._compiled is not None:
            from twin.sim.kernels.pointer import callback_pointer

            pointer = callback_pointer(cached_only=True)
            if pointer is not None:
                return pointer
        if not self._host:
            control = self._entries["control_at"]

            def callback(m: mujoco.MjModel, d: mujoco.MjData) -> None:
                if control(ud, d.time):
                    self._raise_failure()

            return callback
        due, host_tick = self._entries["due_at"], self._host_tick

        def host_callback(m: mujoco.MjModel, d: mujoco.MjData) -> None:
            code = due(ud, d.time)
            if code == 0:
                return
            if code > 0:
                self._raise_failure()
            host_tick()

        return host_callback

    # -- drivers ----------------------------------------------------------------------

    def run(self, *, driver: Driver = "callback", progress: Callable[[float], None] | None = None,
            on_rows: RowSink | None = None) -> RunResult:
        """Run the whole scenario from its initial state.

        Args:
            driver: ``callback`` (the tick inside mjcb_control) or ``loop`` (explicit).
            progress: called with the fraction done after each simulated second.
            on_rows: receives the new recording rows after each simulated second (and the
                last ones when the run ends, however it ends); with ``block_s`` the only
                way to see every row.
        """
        self.reset()
        self.feed.sink = on_rows
        m, d, rec, ud = self.model, self.data, self.recording, self.data.userdata
        spt = self.scenario.steps_per_tick
        total_steps = self.n_ticks * spt
        chunk = self._chunk_steps
        status, error = "ok", None
        t0 = time.perf_counter()
        warns = WarningCapture().install()
        try:
            if driver == "callback":
                with control_callback(self._callback()):
                    done = 0
                    while done < total_steps:
                        n = min(chunk, total_steps - done)
                        mujoco.mj_step(m, d, nstep=n)
                        done += n
                        rec.n = ticks_done(ud, rec)
                        check_warnings(d)
                        if (failure := failure_of(ud)) is not None:  # flagged by the C callback
                            raise failure
                        if rec.n != min(self.n_ticks, -(-done // spt)):
                            raise CallbackSequenceError(
                                f"{rec.n} control ticks after {done} steps, expected "
                                f"{-(-done // spt)} (was mj_forward called on this data during the run?)")
                        self.feed.after(ud)
                        if progress:
                            progress(done / total_steps)
            elif driver == "loop":
                per_chunk = chunk // spt
                while rec.n < self.n_ticks:
                    self._advance(per_chunk)  # under this run's warning capture
                    if progress:
                        progress(rec.n / self.n_ticks)
            else:
                raise ValueError(f"driver: expected 'callback' or 'loop', got {driver!r}")
        except (NonFiniteStateError, CallbackSequenceError, ControllerError) as err:
            status, error = "failed", str(err)
        except KeyboardInterrupt:
            status, error = "interrupted", "interrupted by the user"
        finally:
            rec.n = ticks_done(ud, rec)
            warns.uninstall()
            self.feed.after(ud)
            self.feed.sink = None
        wall = time.perf_counter() - t0
        return warns.settle(RunResult(self.scenario, rec, status, error, wall, self.law.signal_names,
                                      self.law.sliding_names, self.model))

    def step_ticks(self, n: int) -> int:
        """Advance up to ``n`` control ticks with the explicit loop (no callback installed),
        stopping at the scenario's end (and at the end of a block recording's block); returns
        the ticks done. Raises
        :class:`NonFiniteStateError` like :meth:`run` (used by the live viewer)."""
        warns = WarningCapture().install()  # no MUJOCO_LOG.TXT, nothing printed
        try:
            return self._advance(n)
        finally:
            warns.uninstall()

    def _advance(self, n: int) -> int:
        """Up to ``n`` ticks, no further than the end of the recording's block."""
        rec, ud = self.recording, self.data.userdata
        n = max(0, min(n, self.n_ticks - rec.n, self.feed.room))
        m, d, spt = self.model, self.data, self.scenario.steps_per_tick
        tick, host, dummy = self._entries["tick_at"], self._host, self.dummy_mass is not None
        try:
            for _ in range(n):
                if dummy:
                    mujoco.mj_kinematics(m, d)  # the positions of this qpos, as in the callback
                if host:
                    self._host_tick()
                elif tick(ud):
                    self._raise_failure()
                mujoco.mj_step(m, d, nstep=spt)
        finally:
            rec.n = ticks_done(ud, rec)
            self.feed.after(ud)
        check_warnings(d)
        return n
