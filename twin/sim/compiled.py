"""The compiled backend: the shared tick (:mod:`twin.sim.kernels`) as a numba C function in mjcb_control.

MuJoCo accepts a C function pointer as ``mjcb_control``. :func:`callback_pointer`
compiles one (``void cb(const mjModel* m, mjData* d)``) that runs, inside the physics
step, the same tick the Python backend (:mod:`twin.sim.runtime`) runs: every built-in
law with every plant feature (:mod:`twin.config.capabilities`). It holds no state of its
own: what a run remembers or is configured with lives in that run's
``mjData.userdata`` (layout: :mod:`twin.sim.kernels.layout`, size set by the model
builder), so one callback serves any number of simulations, e.g. all the rows of a
:class:`mujoco.batch.Batch` on its thread pool (:mod:`twin.sim.batch`), whose MjData
are the Batch's own.

The callback reads ``mjData``'s time and array pointers at the offsets the bindings'
struct declarations give (:mod:`twin.core.mjdata_layout`, checked once per process);
the host writes the addresses of its own buffers (the run's recording rows, the
encoder and rate noise) into userdata once per run, and the kernel writes each tick's
row straight into the :class:`~twin.sim.recording.Recording` (the whole run, or a block of
``block_s`` that the host hands on and reuses: :class:`~twin.sim.recording.RowFeed`). The host steps about
:data:`CHUNK_S` of simulation at a time and checks the status the kernel flags
(non-finite state or command, callback out of sequence); if MuJoCo resets a diverging
simulation (which zeroes userdata) the lost configuration is detected the same way.
The callback is cached on disk by numba (keyed by the kernel sources and the
offsets); :func:`compile_info` reports how long it took to compile or load.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence

import mujoco
import numpy as np

from twin.core.errors import CallbackSequenceError, NonFiniteStateError, ScenarioError
from twin.core.mj_warnings import WarningCapture
from twin.config.scenario import Scenario
from twin.plant.model import SpecModifier
from twin.core.callback import control_callback
from twin.config.capabilities import COMPILED_LAWS, check_compilable
from twin.sim.instance import PlantInstance
from twin.sim.kernels import layout as L
from twin.sim.kernels.pointer import callback_pointer, compile_info
from twin.sim.kernels.pack import LawPack, law_pack, pack_run, write_addresses
from twin.sim.recording import Recording, RowFeed, RowSink
from twin.sim.runtime import RunResult, block_rows, check_warnings, failure_of, ticks_done

__all__ = ["COMPILED_LAWS", "CHUNK_S", "CompiledSimulation", "RunPlan", "callback_pointer", "check_compilable",
           "compile_info"]

CHUNK_S = 0.5
"""Simulated seconds per host round trip (whole ticks): how often the host checks the
status, reports progress, and (in a Batch) steps the simulations together."""

class RunPlan:
    """One run prepared for the C callback: plant, initial userdata, recording.

    Used by :class:`CompiledSimulation` (one MjData) and :mod:`twin.sim.batch` (a row of a
    Batch): :meth:`load` writes the initial state and userdata of the run into arrays of
    its MjData or Batch row; :meth:`after_chunk` checks the status and counts the rows.
    """

    def __init__(self, scenario: Scenario, *, modifiers: Sequence[SpecModifier] = (),
                 source: str = "<scenario>", model_cache: dict | None = None, chunk_s: float = CHUNK_S,
                 block_s: float | None = None) -> None:
        check_compilable(scenario, source)
        self.scenario = scenario
        self.K = max(1, int(round(chunk_s / scenario.control_period)))
        self.rows = block_rows(scenario.n_ticks, self.K, block_s, scenario.control_period)
        self.instance = PlantInstance.from_scenario(scenario, modifiers=modifiers, model_cache=model_cache,
                                                    noise_rows=self.rows)
        self.model = self.instance.model
        self.params, self.plant_params = self.instance.nominal, self.instance.params
        # runs with the same law and nominal plant share one law pack
        key = ("law", self.params, scenario.controller.model_dump_json(), scenario.control_period)
        law = model_cache.get(key) if model_cache is not None else None
        if law is None:
            law = law_pack(scenario.controller, self.params.linear_model(), scenario.control_period,
                           self.params.v_max)
            if model_cache is not None:
                model_cache[key] = law
        self.law: LawPack = law
        self.packed = pack_run(self.instance, law)
        self.columns = self.packed.columns
        self.n_ticks = scenario.n_ticks
        self.recording: Recording | None = None  # allocated by load(), or handed in there
        self.feed: RowFeed | None = None
        self.done = 0

    @property
    def structure(self) -> tuple:
        """What a Batch needs to be equal across its simulations."""
        m = self.model
        return (m.nq, m.nv, m.na, m.nu, m.nbody, m.nsite, m.nuserdata, int(m.opt.integrator),
                float(m.opt.timestep), self.scenario.steps_per_tick, self.n_ticks, self.K)

    def load(self, qpos: np.ndarray, qvel: np.ndarray, userdata: np.ndarray,
             buffer: np.ndarray | None = None) -> None:
        """Initial state (after a reset) and userdata of the run.

        ``buffer``: an (rows, ncols) float array to record into (reused between runs
        by twin.sim.batch); by default the recording gets its own on the first load.
        """
        if buffer is not None:
            self.recording = Recording.from_arrays(self.columns, buffer)
        elif self.recording is None:
            # rows past recording.n are never read: no need to fill them (np.full costs a pass)
            self.recording = Recording.block(self.columns, self.rows)
        if self.feed is None or self.feed.recording is not self.recording:
            self.feed = RowFeed(self.recording, self.instance.noise, self.n_ticks)
        self.instance.set_initial(qpos, qvel)
        self.recording.buffer[0, L.R_T] = np.nan  # see twin.sim.runtime.ticks_done
        userdata[:] = self.packed.userdata
        write_addresses(userdata, recording=self.recording.buffer, noise=self.instance.encoder_noise,
                        rate_noise=self.instance.rate_noise)
        self.feed.begin(userdata)
        self.done = 0

    def next_chunk(self) -> int:
        """Ticks of the next chunk (0 when done)."""
        return min(self.K, self.n_ticks - self.done)

    def after_chunk(self, userdata: np.ndarray, n: int) -> None:
        """Count the chunk's rows and hand them on (:class:`~twin.sim.recording.RowFeed`); raise on a
        failure the callback flagged."""
        got = ticks_done(userdata, self.recording) - self.done
        self.done += got
        self.recording.n = self.done
        self.feed.after(userdata)
        if userdata[L.MAGIC] != L.MAGIC_VALUE:
            raise NonFiniteStateError(
                f"MuJoCo reset the simulation at t = {self.done * self.scenario.control_period:.4f} s "
                "(bad acceleration: non-finite state)")
        failure = failure_of(userdata)
        if failure is not None:
            raise failure
        if got != n:
            raise CallbackSequenceError(f"the compiled callback ran {got} ticks of a {n}-tick chunk "
                                        "(was another control callback installed?)")

    def result(self, status: str, error: str | None, wall_s: float) -> RunResult:
        return RunResult(self.scenario, self.recording, status, error, wall_s, self.law.signal_names,
                         self.law.sliding_names, self.model)


class CompiledSimulation:
    """The twin for one scenario with the C callback: same API and result as
    :class:`twin.sim.runtime.Simulation` (``driver`` must be ``callback``)."""

    def __init__(self, scenario: Scenario, *, modifiers: Sequence[SpecModifier] = (),
                 source: str = "<scenario>", model_cache: dict | None = None, block_s: float | None = None) -> None:
        self.plan = RunPlan(scenario, modifiers=modifiers, source=source, model_cache=model_cache, block_s=block_s)
        self.scenario = scenario
        self.instance = self.plan.instance
        self.model = self.plan.model
        self.data = mujoco.MjData(self.model)
        self.pointer = callback_pointer()
        self.reset()
        self.recording = self.plan.recording

    @property
    def law(self) -> LawPack:
        """The law as the kernel runs it (its signal and sliding-variable names)."""
        return self.plan.law

    @property
    def uncertainty_factors(self) -> dict[str, float]:
        return self.instance.uncertainty_factors

    @property
    def dummy_mass(self):
        return self.instance.dummy_mass

    def reset(self) -> None:
        mujoco.mj_resetData(self.model, self.data)
        self.plan.load(self.data.qpos, self.data.qvel, self.data.userdata)

    def run(self, *, driver: str = "callback", progress: Callable[[float], None] | None = None,
            on_rows: RowSink | None = None) -> RunResult:
        """As :meth:`twin.sim.runtime.Simulation.run` (``on_rows`` after each chunk of :data:`CHUNK_S`)."""
        if driver != "callback":
            raise ScenarioError("<run>", "driver", "the compiled backend runs in the control callback only")
        self.reset()
        self.plan.feed.sink = on_rows
        m, d, plan = self.model, self.data, self.plan
        spt, ud = self.scenario.steps_per_tick, d.userdata
        status, error = "ok", None
        per_second = max(1, int(round(1.0 / (plan.K * self.scenario.control_period))))
        t0 = time.perf_counter()
        warns = WarningCapture().install()
        try:
            with control_callback(self.pointer):
                chunk = 0
                while (n := plan.next_chunk()) > 0:
                    mujoco.mj_step(m, d, nstep=n * spt)
                    plan.after_chunk(ud, n)
                    check_warnings(d)
                    chunk += 1
                    if progress and (chunk % per_second == 0 or plan.done == plan.n_ticks):
                        progress(plan.done / plan.n_ticks)
        except (NonFiniteStateError, CallbackSequenceError) as err:
            status, error = "failed", str(err)
        except KeyboardInterrupt:
            status, error = "interrupted", "interrupted by the user"
        finally:
            warns.uninstall()
            self.plan.feed.sink = None
        return warns.settle(plan.result(status, error, time.perf_counter() - t0))
