"""One run of a scenario: the controller acts inside MuJoCo's control callback.

Data flow per control tick (period T = steps_per_tick x timestep)::

    true state (qpos, qvel) -> encoders -> controller.update(t, y, r) -> u_cmd
    u_applied = clip(u_cmd + d_voltage, -v_max, v_max) -> actuator stage -> mjData.ctrl (held)
    d_torque -> mjData.qfrc_applied (held until the next tick)

Two drivers give the same trajectory to the last bit (both call the same tick):

* ``callback`` (default): the tick runs inside ``mjcb_control``. MuJoCo calls the
  callback once per ``mj_step`` (4 times under RK4, at the stage times), so the callback
  counts its calls and acts only on the first stage of every ``steps_per_tick``-th step,
  checking that ``mjData.time`` is that tick's time; physics is stepped in chunks by
  ``mj_step(..., nstep)`` so Python only runs on ticks.
* ``loop``: no callback; Python calls the tick, then ``mj_step`` ``steps_per_tick`` times.

If the state or a command becomes non-finite the run stops with
:class:`~twin.config.errors.NonFiniteStateError`; what was recorded up to then is kept in the
result (``status = "failed"``), as it is on Ctrl-C (``status = "interrupted"``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import mujoco
import numpy as np

from controllers.base import Controller
from twin.plant.actuator import ActuatorStage
from twin.sim.callback import control_callback
from twin.plant.disturbances import DisturbanceSet
from twin.plant.dummy_mass import DummyMass, dummy_mass_modifier
from twin.config.errors import CallbackSequenceError, NonFiniteStateError
from twin.plant.model import SpecModifier, build_model
from twin.plant.naming import joint_indices
from twin.sim.mj_warnings import WarningCapture
from twin.sim.recording import Recording
from twin.config.scenario import Scenario
from twin.plant.sensors import Encoders
from twin.plant.uncertainty import STREAM_RATE_NOISE, draw_factors, perturb, stream

__all__ = ["Simulation", "RunResult", "Driver"]

Driver = Literal["callback", "loop"]
D2R = math.pi / 180.0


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
    warnings: str | None = None  # MuJoCo's warnings of the run, one line (twin/sim/mj_warnings.py)


class Simulation:
    """The twin for one scenario: model, data, controller, sensors, disturbances, recording.

    Args:
        scenario: a validated scenario.
        modifiers: extra MjSpec modifiers (applied after the parameter set).
    """

    def __init__(self, scenario: Scenario, *, modifiers: Sequence[SpecModifier] = ()) -> None:
        self.scenario = scenario
        self.params = scenario.plant.resolved_params()  # nominal: what the controller knows
        plant = scenario.plant
        self.uncertainty_factors = draw_factors(plant.uncertainty, scenario.seed) if plant.uncertainty else {}
        self.plant_params = perturb(self.params, self.uncertainty_factors)  # what the twin simulates
        if plant.dummy_mass is not None:
            modifiers = (*modifiers, dummy_mass_modifier(plant.dummy_mass))
        self.model = build_model(self.plant_params, stiffness_mode=scenario.plant.stiffness,
                                 timestep=scenario.physics.timestep,
                                 integrator=scenario.physics.integrator, modifiers=modifiers)
        self.data = mujoco.MjData(self.model)
        self.idx = joint_indices(self.model)
        self.controller: Controller = scenario.controller.build(
            self.params.linear_model(), scenario.control_period, self.params.v_max)
        self.n_ticks = scenario.n_ticks
        self.rng = np.random.default_rng(scenario.seed)
        self.encoders = Encoders(scenario.plant.sensors.spec(), self.n_ticks, self.rng)
        self.disturbances = DisturbanceSet([d.build() for d in scenario.disturbances])
        self.ref_pitch = scenario.reference.pitch.profile()
        self.ref_yaw = scenario.reference.yaw.profile()
        self.rate_input = bool(getattr(self.controller, "rate_input", False))
        rate_std = plant.sensors.rate_noise_std_deg_s * D2R
        self.rate_noise = (stream(scenario.seed, STREAM_RATE_NOISE).standard_normal((self.n_ticks, 2))
                           * rate_std).tolist() if self.rate_input and rate_std > 0 else None
        self.actuator = ActuatorStage(plant.actuator, scenario.control_period, self.params.v_max) \
            if plant.actuator.active else None
        self.dummy_mass = DummyMass(plant.dummy_mass, self.model, scenario.seed) \
            if plant.dummy_mass is not None else None
        extra = (("meas.pitch_rate", "meas.yaw_rate") if self.rate_input else ()) \
            + (("u_actuator.front", "u_actuator.back") if self.actuator else ()) \
            + (DummyMass.columns if self.dummy_mass else ())
        self.recording = Recording(self.n_ticks, self.controller.signal_names, extra)
        self._calls_per_step = 4 if scenario.physics.integrator == "RK4" else 1
        self.reset()

    def reset(self) -> None:
        """Initial state of the scenario, controller reset, recording emptied."""
        m, d, idx = self.model, self.data, self.idx
        mujoco.mj_resetData(m, d)
        ini = self.scenario.plant.initial
        d.qpos[idx.pitch_qpos] = ini.pitch_deg * D2R
        d.qpos[idx.yaw_qpos] = ini.yaw_deg * D2R
        d.qvel[idx.pitch_dof] = ini.pitch_rate_deg_s * D2R
        d.qvel[idx.yaw_dof] = ini.yaw_rate_deg_s * D2R
        self.controller.reset()
        if self.actuator is not None:
            self.actuator.reset()
        if self.dummy_mass is not None:
            self.dummy_mass.reset(d)
        self.recording.n = 0
        self._calls = 0
        self._tick = self._make_tick()

    def _make_tick(self) -> Callable[[], None]:
        """The per-tick work as a closure over local names (the hot path)."""
        d, idx, rec = self.data, self.idx, self.recording
        qpos, qvel, act, ctrl, qfrc = d.qpos, d.qvel, d.act, d.ctrl, d.qfrc_applied
        ip, iy, vp, vy = idx.pitch_qpos, idx.yaw_qpos, idx.pitch_dof, idx.yaw_dof
        fc, bc = idx.front_ctrl, idx.back_ctrl
        fa, ba = idx.front_act, idx.back_act
        has_act = self.model.na > 0
        T = self.scenario.control_period
        vmax = self.params.v_max
        controller, measure = self.controller, self.encoders.measure
        ref_p, ref_y = self.ref_pitch, self.ref_yaw
        dist = self.disturbances
        sample = dist.sample if dist.items else None
        has_torque = dist.has_torque
        zero4 = [0.0, 0.0, 0.0, 0.0]
        buf = rec.buffer
        isfinite = math.isfinite
        rate_in, rate_noise = self.rate_input, self.rate_noise
        stage = self.actuator.step if self.actuator is not None else None
        dummy = self.dummy_mass.sample if self.dummy_mass is not None else None
        m = self.model
        kinematics = mujoco.mj_kinematics

        def tick() -> None:
            k = rec.n
            t = k * T
            q = qpos.tolist()
            v = qvel.tolist()
            th, ps, thd, psd = q[ip], q[iy], v[vp], v[vy]
            if not isfinite(th + ps + thd + psd):
                raise NonFiniteStateError(f"non-finite state at t = {t:.4f} s")
            rp = ref_p(t)
            ry = ref_y(t)
            r = (rp[0], ry[0], rp[1], ry[1], rp[2], ry[2])
            y = measure(k, th, ps)
            if rate_in:  # measured rates for laws without an observer
                y = (y[0], y[1], thd + rate_noise[k][0], psd + rate_noise[k][1]) if rate_noise else \
                    (y[0], y[1], thd, psd)
            u0, u1 = controller.update(t, y, r)
            if not isfinite(u0 + u1):
                raise NonFiniteStateError(f"non-finite controller output at t = {t:.4f} s")
            ds = sample(t) if sample is not None else zero4
            a0 = u0 + ds[0]
            a1 = u1 + ds[1]
            a0 = vmax if a0 > vmax else (-vmax if a0 < -vmax else a0)
            a1 = vmax if a1 > vmax else (-vmax if a1 < -vmax else a1)
            if stage is not None:
                c0, c1 = stage(a0, a1)
                ctrl[fc] = c0
                ctrl[bc] = c1
            else:
                ctrl[fc] = a0
                ctrl[bc] = a1
            if has_torque:
                qfrc[vp] = ds[2]
                qfrc[vy] = ds[3]
            if has_act:
                s = act.tolist()
                s0, s1 = s[fa], s[ba]
            else:
                s0, s1 = a0, a1
            row = (t, th, ps, thd, psd, y[0], y[1], *r, u0, u1, a0, a1, s0, s1, *ds, *controller.signals())
            if rate_in:
                row += (y[2], y[3])
            if stage is not None:
                row += (c0, c1)
            if dummy is not None:
                kinematics(m, d)  # positions of this tick's qpos under either driver
                row += dummy(d)
            buf[k] = row
            rec.n = k + 1

        return tick

    # -- drivers ----------------------------------------------------------------------

    def _callback(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        c = self._calls
        self._calls = c + 1
        if c % self._calls_per_step:
            return  # a later RK4 stage of the same step
        step = c // self._calls_per_step
        if step % self.scenario.steps_per_tick:
            return  # between ticks: zero-order hold
        expected = step * m.opt.timestep
        if abs(d.time - expected) > 0.25 * m.opt.timestep:
            self._check_warnings()  # MuJoCo resets time to 0 after a bad acceleration
            raise CallbackSequenceError(
                f"control callback out of sequence: mjData.time {d.time:.6f} s, expected {expected:.6f} s "
                "(was mj_forward called on this data during the run?)")
        if self.recording.n < self.n_ticks:
            self._tick()

    def _lean_callback(self) -> Callable[[mujoco.MjModel, mujoco.MjData], None] | None:
        """With one callback call per step and a tick every step, the tick itself is the
        callback (no call counting); the run checks the tick count after each chunk."""
        if self._calls_per_step != 1 or self.scenario.steps_per_tick != 1:
            return None
        tick, rec, n = self._tick, self.recording, self.n_ticks

        def callback(m: mujoco.MjModel, d: mujoco.MjData) -> None:
            if rec.n < n:
                tick()

        return callback

    def run(self, *, driver: Driver = "callback",
            progress: Callable[[float], None] | None = None) -> RunResult:
        """Run the whole scenario from its initial state.

        Args:
            driver: ``callback`` (controller inside mjcb_control) or ``loop`` (explicit).
            progress: called with the fraction done after each simulated second.
        """
        self.reset()
        m, d = self.model, self.data
        spt = self.scenario.steps_per_tick
        total_steps = self.n_ticks * spt
        chunk = max(spt, int(round(1.0 / m.opt.timestep / spt)) * spt)  # ~1 s of simulation
        status, error = "ok", None
        t0 = time.perf_counter()
        warns = WarningCapture().install()
        try:
            if driver == "callback":
                with control_callback(self._lean_callback() or self._callback):
                    done = 0
                    while done < total_steps:
                        n = min(chunk, total_steps - done)
                        mujoco.mj_step(m, d, nstep=n)
                        done += n
                        self._check_warnings()
                        if self.recording.n != min(self.n_ticks, -(-done // spt)):
                            raise CallbackSequenceError(
                                f"{self.recording.n} control ticks after {done} steps, expected "
                                f"{-(-done // spt)} (was mj_forward called on this data during the run?)")
                        if progress:
                            progress(done / total_steps)
            elif driver == "loop":
                per_chunk = chunk // spt
                while self.recording.n < self.n_ticks:
                    self.step_ticks(per_chunk)
                    if progress:
                        progress(self.recording.n / self.n_ticks)
            else:
                raise ValueError(f"driver: expected 'callback' or 'loop', got {driver!r}")
        except (NonFiniteStateError, CallbackSequenceError) as err:
            status, error = "failed", str(err)
        except KeyboardInterrupt:
            status, error = "interrupted", "interrupted by the user"
        finally:
            warns.uninstall()
        wall = time.perf_counter() - t0
        return warns.settle(RunResult(self.scenario, self.recording, status, error, wall,
                                      tuple(self.controller.signal_names), tuple(self.controller.sliding_names),
                                      self.model))

    def step_ticks(self, n: int) -> int:
        """Advance up to ``n`` control ticks with the explicit loop (no callback installed),
        stopping at the scenario's end; returns the ticks done. Raises
        :class:`NonFiniteStateError` like :meth:`run` (used by the live viewer)."""
        n = max(0, min(n, self.n_ticks - self.recording.n))
        tick, m, d, spt = self._tick, self.model, self.data, self.scenario.steps_per_tick
        warns = WarningCapture().install()  # no MUJOCO_LOG.TXT, nothing printed
        try:
            for _ in range(n):
                tick()
                mujoco.mj_step(m, d, nstep=spt)
        finally:
            warns.uninstall()
        self._check_warnings()
        return n

    def _check_warnings(self) -> None:
        """MuJoCo resets the state on a bad acceleration; report that as a failure."""
        for w in (mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADQPOS,
                  mujoco.mjtWarning.mjWARN_BADQVEL):
            if self.data.warning[w].number:
                raise NonFiniteStateError(
                    f"MuJoCo warning {w.name} at t = {self.data.time:.4f} s (non-finite state)")
