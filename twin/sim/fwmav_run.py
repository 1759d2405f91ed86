"""Flights of the four-wing flapping-wing MAV: the physics loop, its actuators, sensing and control.

One physics step (``scenario.timestep``): the servo (delta_e) and the motors (mean and
differential flapping frequency) advance on their commands and write ``ctrl``; ``mj_step``
runs with :class:`twin.plant.fwmav.physics.AeroForces` in ``mjcb_control`` (eqs. 4-16
and the flapping wobble as forces); the flapping phase advances. One controller tick
(``controller.rate_hz``): the onboard estimate is sampled, the outer loop (at
``outer_rate_hz``) turns the filtered waypoint into an attitude, a flapping frequency and
a yaw command, the attitude law gives (delta_e, delta_f) about the trim, and the notch
filters at the flapping frequency filter that command on its way to the actuators.

``controller.backend: compiled`` (or ``backend="compiled"``) runs all of it, the physics step and the controller tick, in the C
callback of :mod:`twin.sim.fwmav_compiled` (one ``mj_step(nstep)`` per second of flight);
its flights equal the Python path's bit for bit. A compiled flight runs whole
(:meth:`Flight.run`), not tick by tick.

The recorded columns (one row per controller tick, SI units, the paper's axes for
angles and rates) are listed in :data:`COLUMNS` and the attitude law's signals after them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from twin.config.fwmav_scenario import FwmavScenario
from twin.plant.fwmav.actuators import Motor, Notch, Servo
from twin.plant.fwmav.control import AttitudeController, OuterLoop, axis_designs
from twin.plant.fwmav.estimate import OnboardEstimate
from twin.plant.fwmav.linearize import mjcf_linearization, paper_model
from twin.plant.fwmav.model import ROOT_JOINT, DummyMassSpec, build_fwmav_model
from twin.plant.fwmav.params import NOMINAL, FwmavParams, perturbed
from twin.plant.fwmav.physics import AeroForces
from twin.plant.fwmav.trim import hover_trim, trim_quat
from twin.core.callback import control_callback
from twin.sim import fwmav_compiled, interrupts

__all__ = ["BACKENDS", "COLUMNS", "FEED_S", "RowSink", "FlightResult", "Flight", "fly", "fly_trials", "design_model"]

COLUMNS = ("t", "pos.x", "pos.y", "pos.z", "vel.x", "vel.y", "vel.z", "att.roll", "att.pitch", "att.yaw",
           "rate.p", "rate.q", "rate.r", "est.roll", "est.pitch", "est.p", "est.q", "ref.roll", "ref.pitch",
           "target.x", "target.y", "target.z", "nu.e", "nu.f", "cmd.e", "cmd.f", "act.flap_hz", "act.e", "act.f",
           "act.yaw", "flap.phase")

BACKENDS = ("python", "compiled")
FEED_S = 0.1
"""Simulated seconds between two hand-overs of new rows to a flight's ``on_rows`` (Python backend;
the compiled backend hands each chunk of about a second over)."""
RowSink = Callable[[np.ndarray], None]
"""Receives a flight's new tick rows (n, len(columns)) as it flies (a log written as it goes)."""


@dataclass
class FlightResult:
    """One flight: ``data`` (ticks x columns), the plant's parameters, the trial's perturbation
    factors, the wall time of the loop (s), and its ``status``: ``ok`` (the whole duration),
    ``interrupted`` or ``failed`` (``data`` then holds the ticks flown; ``error`` says why)."""

    scenario: FwmavScenario
    trial: int
    columns: tuple[str, ...]
    data: np.ndarray
    params: FwmavParams
    factors: tuple[float, float, float]
    wall_s: float
    status: str = "ok"
    error: str | None = None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    @property
    def simulated_s(self) -> float:
        """Seconds flown (the ticks recorded times the controller period)."""
        return len(self.data) / self.scenario.controller.rate_hz

    def metrics(self, *, skip_s: float = 0.0) -> dict[str, float]:
        """RMSE of the roll and pitch tracking errors (deg), control effort (the root of the
        sum of the squared inputs nu times the tick, i.e. its L2 norm, normalised units s^0.5),
        and the largest |angle| (deg), over ``t >= skip_s``; the real-time factor of the
        seconds flown."""
        keep = self["t"] >= skip_s
        if not keep.any():
            raise ValueError(f"metrics: no tick at t >= {skip_s} s in a {self.simulated_s:g} s flight")
        dt = 1.0 / self.scenario.controller.rate_hz
        out = {}
        for axis, nu in (("roll", "nu.f"), ("pitch", "nu.e")):
            e = (self[f"att.{axis}"] - self[f"ref.{axis}"])[keep]
            out[f"rmse_{axis}_deg"] = float(np.degrees(np.sqrt(np.mean(e * e))))
            out[f"effort_{axis}"] = float(np.sqrt(np.sum(self[nu][keep] ** 2) * dt))
            out[f"max_{axis}_deg"] = float(np.degrees(np.max(np.abs(self[f"att.{axis}"][keep]))))
        out["real_time_factor"] = self.simulated_s / self.wall_s if self.wall_s > 0 else math.inf
        return out


def design_model(params: FwmavParams = NOMINAL):
    """(pitch, roll) :class:`~twin.plant.fwmav.control.AxisDesign` from the MJCF linearisation of ``params``."""
    return axis_designs(*paper_model(mjcf_linearization(params)))


def _trial_factors(sc: FwmavScenario, rng: np.random.Generator) -> tuple[float, float, float]:
    pt = sc.plant.perturbation
    if pt.random:
        return tuple(float(v) for v in rng.uniform(1.0 - pt.spread, 1.0 + pt.spread, 3))
    return pt.drag_x, pt.cop, pt.moment


def _target(sc: FwmavScenario, t: float) -> tuple[list[float], float]:
    wp = sc.waypoints[0]
    for w in sc.waypoints:
        if w.t <= t:
            wp = w
    return list(wp.position), math.radians(wp.heading_deg)


class Flight:
    """One trial of ``sc`` built and ready to fly (module docstring).

    ``designs`` reuses a design model (nominal parameters); the vehicle starts
    ``pitch_offset_rad`` off its trim pitch. :meth:`run` flies the whole scenario;
    :meth:`tick` advances one controller period, the outer loop's commands optionally given
    by the caller (a Gymnasium agent) instead of the waypoints. ``backend`` is a name of
    :data:`BACKENDS` (module docstring; default: the scenario's ``controller.backend``).
    """

    def __init__(self, sc: FwmavScenario, *, trial: int = 0, designs=None, pitch_offset_rad: float = 0.0,
                 backend: str | None = None) -> None:
        backend = backend or sc.controller.backend
        if backend not in BACKENDS:
            raise ValueError(f"backend: expected one of {BACKENDS}, got {backend!r}")
        self.sc, self.trial, self.compiled = sc, trial, backend == "compiled"
        rng = np.random.default_rng(sc.seed + trial)
        self.factors = _trial_factors(sc, rng)
        act = sc.plant.actuators
        params = perturbed(NOMINAL, drag_x=self.factors[0], cop=self.factors[1], moment=self.factors[2])
        self.params = FwmavParams(**{**params.__dict__, "servo_omega": act.servo_omega, "servo_zeta": act.servo_zeta,
                                     "motor_tau": act.motor_tau, "motor_delay": act.motor_delay})
        dm = sc.plant.dummy_mass
        self.trim = trim = hover_trim(NOMINAL)           # the controller knows the nominal vehicle only
        self.dt = dt = sc.timestep
        cfg, est = sc.controller, sc.plant.estimate
        self.period = period = 1.0 / cfg.rate_hz
        latency = int(round(est.latency_s / period))
        self.servo = Servo(act.servo_omega, act.servo_zeta, dt, y0=trim.delta_e)
        self.motor_f = Motor(act.motor_tau, act.motor_delay, dt, y0=trim.flap_hz)
        self.motor_df = Motor(act.motor_tau, act.motor_delay, dt)
        self.model = model = build_fwmav_model(
            self.params, timestep=sc.timestep, dummy_mass=DummyMassSpec(mass=dm.mass, length=dm.length)
            if dm.enabled else None,
            nuserdata=fwmav_compiled.userdata_size(self.motor_f.n_delay, latency, len(sc.waypoints))
            if self.compiled else 0)
        self.data = data = mujoco.MjData(model)
        self.adr = adr = int(model.joint(ROOT_JOINT).qposadr[0])
        self.vadr = int(model.joint(ROOT_JOINT).dofadr[0])
        data.qpos[adr:adr + 3] = sc.start
        data.qpos[adr + 3:adr + 7] = trim_quat(trim.pitch_rad + pitch_offset_rad, trim.roll_rad)
        if dm.enabled:
            az = rng.uniform(0.0, 2.0 * math.pi) if sc.plant.perturbation.random else math.radians(dm.azimuth_deg)
            a = math.radians(dm.initial_swing_deg)
            j = int(model.joint("dummy_mass_swing").qposadr[0])
            data.qpos[j:j + 4] = (math.cos(a / 2), math.sin(a / 2) * math.sin(az), -math.sin(a / 2) * math.cos(az),
                                  0.0)
        self.ctrl_every = int(round(period / dt))
        self.outer_every = max(1, int(round(1.0 / (cfg.outer_rate_hz * period))))
        self.law = AttitudeController(designs or design_model(NOMINAL), cfg.law, observer=cfg.observer,
                                      poles=cfg.poles, lam=tuple(cfg.lam),
                                      eps_deg_s=tuple(cfg.eps_deg_s) if cfg.eps_deg_s else None, period=period)
        self.outer = OuterLoop(NOMINAL, trim, period=period * self.outer_every)
        self.estimate = OnboardEstimate(model, rng, angle_noise_rad=math.radians(est.angle_noise_deg),
                                        rate_noise_rad_s=math.radians(est.rate_noise_deg_s), latency_ticks=latency)
        self.notch_e = Notch(trim.flap_hz, act.notch_q, period, enabled=act.notch)
        self.notch_f = Notch(trim.flap_hz, act.notch_q, period, enabled=act.notch)
        self.notch_e.reset(trim.delta_e)
        self.aero = AeroForces(model, self.params, flapping=sc.plant.flapping)
        data.ctrl[:4] = (trim.flap_hz, trim.delta_e, 0.0, 0.0)
        self.columns = COLUMNS + self.law.signal_names
        n_ticks = -(-int(round(sc.duration / dt)) // self.ctrl_every)
        self.buf = np.full((n_ticks, len(self.columns)), np.nan)
        self.target = list(sc.start)
        self.alpha = 1.0 - math.exp(-period * self.outer_every / sc.target_filter_s)
        self.commands = (trim.pitch_rad, trim.roll_rad, trim.flap_hz, 0.0)
        self.n_ticks = 0
        self.fed = 0  # rows handed to run's on_rows
        if self.compiled:
            self._pack()
        self.callback = fwmav_compiled.callback_pointer() if self.compiled else self.aero
        with control_callback(self.callback):
            mujoco.mj_forward(model, data)
        if self.compiled:
            fwmav_compiled.arm(data)

    @property
    def t(self) -> float:
        return self.n_ticks * self.period

    def _pack(self) -> None:
        """Hand the run to the compiled callback (its userdata); the noise of every tick is drawn now."""
        est = self.estimate
        noisy = bool(est.angle_noise or est.rate_noise)
        self.noise = est.rng.standard_normal((len(self.buf), 6)) if noisy else None
        waypoints = np.array([(w.t, *w.position, math.radians(w.heading_deg)) for w in self.sc.waypoints])
        tick = fwmav_compiled.TickSetup(
            law=self.law.a, outer=self.outer.o, notch_e=self.notch_e.packed, notch_f=self.notch_f.packed,
            notch_on=self.notch_e.enabled, trim_delta_e=self.trim.delta_e, ctrl_every=self.ctrl_every,
            outer_every=self.outer_every, period=self.period, waypoints=waypoints, start=self.target,
            target_alpha=self.alpha, noise=self.noise, noise_sigma=(est.angle_noise,) * 3 + (est.rate_noise,) * 3,
            latency=est.latency, rec=self.buf)
        fwmav_compiled.pack(self.model, self.data, self.aero.coefficients, flapping=self.sc.plant.flapping,
                            servo=self.servo, motor_f=self.motor_f, motor_df=self.motor_df, tick=tick)

    def tick(self, commands: tuple[float, float, float, float] | None = None) -> None:
        """One controller period (the physics steps in it included); ``commands`` = (theta_d,
        phi_d rad, mean flapping frequency Hz, yaw command) replace the outer loop's (Python backend)."""
        if self.compiled:
            raise ValueError("tick: a compiled flight runs whole (Flight.run)")
        with control_callback(self.callback):
            self._tick(commands)

    def _tick(self, commands) -> None:
        data, trim, ctrl = self.data, self.trim, self.data.ctrl
        t = self.t
        phi, theta, psi, p, q, r = self.estimate.sample(data)
        pos = data.qpos[self.adr:self.adr + 3].tolist()
        vel = data.qvel[self.vadr:self.vadr + 3].tolist()
        if commands is not None:
            self.commands = commands
        elif self.n_ticks % self.outer_every == 0:
            goal, psi_d = _target(self.sc, t)
            self.target = [a + self.alpha * (g - a) for a, g in zip(self.target, goal)]
            self.commands = self.outer.update(pos, vel, self.target, psi, r, psi_d)
        theta_d, phi_d, f_cmd, yaw_cmd = self.commands
        nu_e, nu_f = self.law.update(q, theta, p, phi, theta_d, phi_d)
        cmd_e = self.notch_e.step(max(-1.0, min(1.0, trim.delta_e + nu_e)))
        cmd_f = self.notch_f.step(max(-1.0, min(1.0, nu_f)))
        if self.n_ticks < len(self.buf):
            row = self.buf[self.n_ticks]
            row[:len(COLUMNS)] = (t, *pos, *vel, *self.estimate.truth(data), phi, theta, p, q, phi_d, theta_d,
                                  *self.target, nu_e, nu_f, cmd_e, cmd_f, *ctrl[:4].tolist(), self.aero.phase)
            row[len(COLUMNS):] = self.law.signals()
        for _ in range(self.ctrl_every):
            ctrl[0] = self.motor_f.step(f_cmd)
            ctrl[1] = max(-1.0, min(1.0, self.servo.step(cmd_e)))
            ctrl[2] = max(-1.0, min(1.0, self.motor_df.step(cmd_f)))
            ctrl[3] = yaw_cmd
            mujoco.mj_step(self.model, data)
            self.aero.advance(data, self.dt)
        self.n_ticks += 1
        if not math.isfinite(data.qvel[self.vadr]):
            raise FloatingPointError(f"{self.sc.name}: the state became non-finite at t = {self.t:.3f} s")

    def run(self, *, keep_partial: bool = False, on_rows: RowSink | None = None) -> FlightResult:
        """Fly the scenario's whole duration. A signal (KeyboardInterrupt) and a non-finite state
        (FloatingPointError) go on to the caller, unless ``keep_partial``: then the result holds
        the ticks flown, with status ``interrupted`` (its error names the signal and the time
        reached) or ``failed``. ``on_rows`` receives the new rows every :data:`FEED_S` simulated
        seconds (each compiled chunk) while the flight goes, a signal held until it returns; the
        rows after its last call are the result's ``data[fed:]`` (:attr:`fed`)."""
        wall0 = time.perf_counter()
        self.fed = self.n_ticks
        feed_every = max(1, int(round(FEED_S / self.period)))
        try:
            with control_callback(self.callback):
                if self.compiled:
                    self._run_compiled(on_rows)
                else:
                    for _ in range(len(self.buf) - self.n_ticks):
                        self._tick(None)
                        if on_rows is not None and self.n_ticks % feed_every == 0:
                            self._feed(on_rows)
        except KeyboardInterrupt:
            if not keep_partial:
                raise
            if self.compiled and fwmav_compiled.intact(self.data):  # the ticks of the chunk it stopped in
                self.n_ticks = fwmav_compiled.ticks_done(self.data)
            return self._result(time.perf_counter() - wall0, "interrupted",
                                interrupts.interrupted_at(self.t, self.sc.duration))
        except FloatingPointError as err:
            if not keep_partial:
                raise
            return self._result(time.perf_counter() - wall0, "failed", str(err))
        return self._result(time.perf_counter() - wall0)

    def _feed(self, on_rows: RowSink) -> None:
        """Hand the rows flown since the last call to ``on_rows``; a signal waits until it returns."""
        with interrupts.held():
            on_rows(self.buf[self.fed:self.n_ticks])
            self.fed = self.n_ticks

    def _result(self, wall_s: float, status: str = "ok", error: str | None = None) -> FlightResult:
        return FlightResult(self.sc, self.trial, self.columns, self.buf[:self.n_ticks], self.params, self.factors,
                            wall_s, status, error)

    def _run_compiled(self, on_rows: RowSink | None) -> None:
        """The remaining ticks in ``mj_step(nstep)`` chunks of about a second, checked after each
        (and the rows of each intact one handed to ``on_rows``)."""
        chunk = max(self.ctrl_every, int(round(1.0 / self.dt)) // self.ctrl_every * self.ctrl_every)
        left = (len(self.buf) - self.n_ticks) * self.ctrl_every
        while left > 0:
            n = min(chunk, left)
            mujoco.mj_step(self.model, self.data, n)
            left -= n
            ok = fwmav_compiled.intact(self.data) and math.isfinite(self.data.qvel[self.vadr])
            self.n_ticks = fwmav_compiled.ticks_done(self.data) if ok else self.n_ticks + n // self.ctrl_every
            if not ok:
                raise FloatingPointError(f"{self.sc.name}: the state became non-finite before t = {self.t:.3f} s")
            if on_rows is not None:
                self._feed(on_rows)


def fly(sc: FwmavScenario, *, trial: int = 0, designs=None, pitch_offset_rad: float = 0.0,
        backend: str | None = None) -> FlightResult:
    """Fly one trial of ``sc`` (:class:`Flight`)."""
    return Flight(sc, trial=trial, designs=designs, pitch_offset_rad=pitch_offset_rad, backend=backend).run()


def fly_trials(sc: FwmavScenario) -> list[FlightResult]:
    """Every trial of ``sc`` (seeds ``seed + i``), sharing one design model."""
    designs = design_model(NOMINAL)
    return [fly(sc, trial=i, designs=designs) for i in range(sc.trials)]
