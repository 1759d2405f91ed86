"""Flights of the four-wing flapping-wing MAV: the physics loop, its actuators, sensing and control.

One physics step (``scenario.timestep``): the servo (delta_e) and the motors (mean and
differential flapping frequency) advance on their commands and write ``ctrl``; ``mj_step``
runs with :class:`twin.plant.fwmav.physics.AeroForces` in ``mjcb_control`` (eqs. 4-16
and the flapping wobble as forces); the flapping phase advances. One controller tick
(``controller.rate_hz``): the onboard estimate is sampled, the outer loop (at
``outer_rate_hz``) turns the filtered waypoint into an attitude, a flapping frequency and
a yaw command, the attitude law gives (delta_e, delta_f) about the trim, and the notch
filters at the flapping frequency filter that command on its way to the actuators.

The recorded columns (one row per controller tick, SI units, the paper's axes for
angles and rates) are listed in :data:`COLUMNS` and the attitude law's signals after them.
"""

from __future__ import annotations

import math
import time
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

__all__ = ["COLUMNS", "FlightResult", "fly", "fly_trials", "design_model"]

COLUMNS = ("t", "pos.x", "pos.y", "pos.z", "vel.x", "vel.y", "vel.z", "att.roll", "att.pitch", "att.yaw",
           "rate.p", "rate.q", "rate.r", "est.roll", "est.pitch", "est.p", "est.q", "ref.roll", "ref.pitch",
           "target.x", "target.y", "target.z", "nu.e", "nu.f", "cmd.e", "cmd.f", "act.flap_hz", "act.e", "act.f",
           "act.yaw", "flap.phase")


@dataclass
class FlightResult:
    """One flight: ``data`` (ticks x columns), the plant's parameters, the trial's perturbation
    factors and the wall time of the loop (s)."""

    scenario: FwmavScenario
    trial: int
    columns: tuple[str, ...]
    data: np.ndarray
    params: FwmavParams
    factors: tuple[float, float, float]
    wall_s: float

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[:, self.columns.index(name)]

    def metrics(self, *, skip_s: float = 0.0) -> dict[str, float]:
        """RMSE of the roll and pitch tracking errors (deg), control effort (the root of the
        sum of the squared inputs nu times the tick, i.e. its L2 norm, normalised units s^0.5),
        and the largest |angle| (deg), over ``t >= skip_s``."""
        keep = self["t"] >= skip_s
        dt = 1.0 / self.scenario.controller.rate_hz
        out = {}
        for axis, nu in (("roll", "nu.f"), ("pitch", "nu.e")):
            e = (self[f"att.{axis}"] - self[f"ref.{axis}"])[keep]
            out[f"rmse_{axis}_deg"] = float(np.degrees(np.sqrt(np.mean(e * e))))
            out[f"effort_{axis}"] = float(np.sqrt(np.sum(self[nu][keep] ** 2) * dt))
            out[f"max_{axis}_deg"] = float(np.degrees(np.max(np.abs(self[f"att.{axis}"][keep]))))
        out["real_time_factor"] = self.scenario.duration / self.wall_s if self.wall_s > 0 else math.inf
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


def fly(sc: FwmavScenario, *, trial: int = 0, designs=None, pitch_offset_rad: float = 0.0) -> FlightResult:
    """Fly one trial of ``sc`` (module docstring); ``designs`` reuses a design model (nominal
    parameters); the vehicle starts ``pitch_offset_rad`` off its trim pitch."""
    seed = sc.seed + trial
    rng = np.random.default_rng(seed)
    factors = _trial_factors(sc, rng)
    plant_params = perturbed(NOMINAL, drag_x=factors[0], cop=factors[1], moment=factors[2])
    act = sc.plant.actuators
    plant_params = FwmavParams(**{**plant_params.__dict__, "servo_omega": act.servo_omega,
                                  "servo_zeta": act.servo_zeta, "motor_tau": act.motor_tau,
                                  "motor_delay": act.motor_delay})
    dm = sc.plant.dummy_mass
    model = build_fwmav_model(plant_params, timestep=sc.timestep,
                              dummy_mass=DummyMassSpec(mass=dm.mass, length=dm.length) if dm.enabled else None)
    data = mujoco.MjData(model)
    trim = hover_trim(NOMINAL)                       # the controller knows the nominal vehicle only
    adr = int(model.joint(ROOT_JOINT).qposadr[0])
    vadr = int(model.joint(ROOT_JOINT).dofadr[0])
    data.qpos[adr:adr + 3] = sc.start
    data.qpos[adr + 3:adr + 7] = trim_quat(trim.pitch_rad + pitch_offset_rad, trim.roll_rad)
    if dm.enabled:
        az = rng.uniform(0.0, 2.0 * math.pi) if sc.plant.perturbation.random else math.radians(dm.azimuth_deg)
        a = math.radians(dm.initial_swing_deg)
        j = int(model.joint("dummy_mass_swing").qposadr[0])
        data.qpos[j:j + 4] = (math.cos(a / 2), math.sin(a / 2) * math.sin(az), -math.sin(a / 2) * math.cos(az), 0.0)
    dt = sc.timestep
    cfg = sc.controller
    period = 1.0 / cfg.rate_hz
    ctrl_every = int(round(period / dt))
    outer_every = max(1, int(round(1.0 / (cfg.outer_rate_hz * period))))
    designs = designs or design_model(NOMINAL)
    law = AttitudeController(designs, cfg.law, observer=cfg.observer, poles=cfg.poles, lam=tuple(cfg.lam),
                             eps_deg_s=tuple(cfg.eps_deg_s) if cfg.eps_deg_s else None, period=period)
    outer = OuterLoop(NOMINAL, trim, period=period * outer_every)
    est_cfg = sc.plant.estimate
    estimate = OnboardEstimate(model, rng, angle_noise_rad=math.radians(est_cfg.angle_noise_deg),
                               rate_noise_rad_s=math.radians(est_cfg.rate_noise_deg_s),
                               latency_ticks=int(round(est_cfg.latency_s / period)))
    servo = Servo(act.servo_omega, act.servo_zeta, dt, y0=trim.delta_e)
    motor_f = Motor(act.motor_tau, act.motor_delay, dt, y0=trim.flap_hz)
    motor_df = Motor(act.motor_tau, act.motor_delay, dt)
    notch_e = Notch(trim.flap_hz, act.notch_q, period, enabled=act.notch)
    notch_f = Notch(trim.flap_hz, act.notch_q, period, enabled=act.notch)
    notch_e.reset(trim.delta_e)
    aero = AeroForces(model, plant_params, flapping=sc.plant.flapping)
    data.ctrl[:4] = (trim.flap_hz, trim.delta_e, 0.0, 0.0)
    n_steps = int(round(sc.duration / dt))
    n_ticks = (n_steps + ctrl_every - 1) // ctrl_every
    cols = COLUMNS + law.signal_names
    buf = np.full((n_ticks, len(cols)), np.nan)
    target_f = list(sc.start)
    alpha = 1.0 - math.exp(-period * outer_every / sc.target_filter_s)
    theta_d, phi_d, f_cmd, yaw_cmd = trim.pitch_rad, trim.roll_rad, trim.flap_hz, 0.0
    cmd_e, cmd_f = trim.delta_e, 0.0
    ctrl = data.ctrl
    tick = 0
    wall0 = time.perf_counter()
    with control_callback(aero):
        mujoco.mj_forward(model, data)
        for k in range(n_steps):
            if k % ctrl_every == 0:
                t = k * dt
                phi, theta, psi, p, q, r = estimate.sample(data)
                pos = data.qpos[adr:adr + 3].tolist()
                vel = data.qvel[vadr:vadr + 3].tolist()
                if tick % outer_every == 0:
                    goal, psi_d = _target(sc, t)
                    target_f = [a + alpha * (g - a) for a, g in zip(target_f, goal)]
                    theta_d, phi_d, f_cmd, yaw_cmd = outer.update(pos, vel, target_f, psi, r, psi_d)
                nu_e, nu_f = law.update(q, theta, p, phi, theta_d, phi_d)
                cmd_e = notch_e.step(max(-1.0, min(1.0, trim.delta_e + nu_e)))
                cmd_f = notch_f.step(max(-1.0, min(1.0, nu_f)))
                true = estimate.truth(data)
                buf[tick, :len(COLUMNS)] = (t, *pos, *vel, *true, phi, theta, p, q, phi_d, theta_d, *target_f,
                                            nu_e, nu_f, cmd_e, cmd_f, *ctrl[:4].tolist(), aero.phase)
                buf[tick, len(COLUMNS):] = law.signals()
                tick += 1
            ctrl[0] = motor_f.step(f_cmd)
            ctrl[1] = max(-1.0, min(1.0, servo.step(cmd_e)))
            ctrl[2] = max(-1.0, min(1.0, motor_df.step(cmd_f)))
            ctrl[3] = yaw_cmd
            mujoco.mj_step(model, data)
            aero.advance(data, dt)
            if not math.isfinite(data.qvel[vadr]):
                raise FloatingPointError(f"{sc.name}: the state became non-finite at t = {k * dt:.3f} s")
    wall = time.perf_counter() - wall0
    return FlightResult(sc, trial, cols, buf[:tick], plant_params, factors, wall)


def fly_trials(sc: FwmavScenario) -> list[FlightResult]:
    """Every trial of ``sc`` (seeds ``seed + i``), sharing one design model."""
    designs = design_model(NOMINAL)
    return [fly(sc, trial=i, designs=designs) for i in range(sc.trials)]
