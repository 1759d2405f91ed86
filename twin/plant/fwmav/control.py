"""Roll and pitch laws of the four-wing MAV on its hover linearisation, and the outer loop.

Each attitude axis is the paper's per-axis regular-form model (eqs. 17-19) taken from the
MJCF linearisation (:func:`twin.plant.fwmav.linearize.paper_model`): pitch
``x = [u, q, theta]`` with the input delta_e, roll ``x = [p, phi]`` with delta_f (the
lateral velocity v of eqs. 14-15 reaches neither p nor phi: it is left out, the axis is
then observable from its outputs), the outputs ``y = [rate, angle]`` (the onboard estimate).
:class:`AttitudeAxis` runs, per controller period:

1. the state source (``observer``): ``none`` (the estimate itself, as the paper's
   baselines), ``p`` or ``pi`` (:class:`controllers.pi_observer_mimo.MimoObserver`, eqs.
   20-21, fed with the command);
2. the law of the Aero 2 (:mod:`controllers.smc_barrier`, :mod:`controllers.pd`,
   :mod:`controllers.adaptive_sta`) on ``e = angle - angle_d``, ``e' = rate - rate_d``:
   the sliding manifold ``s = e' + lam e`` (eq. 26 on the estimate) and
   ``v = -lam e' - M(s) sign(s)`` (eq. 42) with the barrier gain (43), or PD, or the STA;
3. the input: ``nu = (v + angle_d'' - A_rate x) / b (+ h)``, the known rate row of A
   cancelled with the state used (its u or v term only with an observer), ``h`` of eq. 42
   with the PI observer; integral and adaptive states frozen while ``|nu| > nu_max``.

Table II's sliding regions (``TABLE_II_EPS_DEG_S``) are read as deg/s on ``s`` (the
manifold mixes deg and deg/s; the paper calls it dimensionless).

:class:`OuterLoop` holds a position, an altitude and a heading: a PD on the horizontal
position asks for an acceleration, i.e. an attitude (``theta_d = theta0 - a_fwd / g``,
``phi_d = a_right / g``, limited to ``tilt_max_rad``), a PID on the altitude sets the mean
flapping frequency about its trim (the integral carries an unknown weight: the dummy mass)
and a PD on the heading the yaw command.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.adaptive_sta import AdaptiveStaAxis, AdaptiveStaGains
from controllers.pd import PDAxis, PDGains
from controllers.pi_observer_mimo import MimoObserver
from controllers.smc_barrier import BarrierGains, BarrierSMCAxis
from twin.plant.fwmav.params import GRAVITY, FwmavParams
from twin.plant.fwmav.trim import HoverTrim

__all__ = ["LAWS", "OBSERVERS", "TABLE_II_EPS_DEG_S", "AxisDesign", "axis_designs", "AttitudeAxis",
           "AttitudeController", "OuterLoopGains", "OuterLoop"]

M_SCALE = 1.0
"""Mscale of the barrier gain (43), rad/s^2: a boundary-layer slope Mscale / eps of 23 1/s on the
proposed pitch band."""
LAWS = ("pi_observer_smc", "smc_barrier", "adaptive_sta", "pd")
OBSERVERS = ("none", "p", "pi")
TABLE_II_EPS_DEG_S: dict[str, dict[str, float]] = {
    "smc_barrier": {"roll": 10.0, "pitch": 5.0},
    "adaptive_sta": {"roll": 20.0, "pitch": 10.0},
    "pi_observer_smc": {"roll": 5.0, "pitch": 2.5},
}
"""Table II: sliding regions of the classical SMC, the super-twisting SMC and the proposed SMC."""


@dataclass(frozen=True)
class AxisDesign:
    """One axis of the hover linearisation: ``x' = A x + B nu``, ``y = C x`` with x = [(velocity,) rate, angle]."""

    name: str
    A: np.ndarray
    B: np.ndarray
    C: np.ndarray

    @property
    def b(self) -> float:
        """The rate's acceleration per unit input, rad/s^2."""
        return float(self.B[-2, 0])


def axis_designs(A6: np.ndarray, B6: np.ndarray) -> tuple[AxisDesign, AxisDesign]:
    """(pitch ``[u, q, theta]``, roll ``[p, phi]``) blocks of the paper model
    ``x = [u, q, theta, v, p, phi]``, ``nu = [delta_e, delta_f]`` (module docstring)."""
    return (AxisDesign("pitch", A6[:3, :3].copy(), B6[:3, :1].copy(), np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])),
            AxisDesign("roll", A6[4:, 4:].copy(), B6[4:, 1:].copy(), np.eye(2)))


def _law(law: str, lam: float, eps_rad_s: float, b: float, nu_max: float):
    authority = abs(b) * nu_max
    if law in ("pi_observer_smc", "smc_barrier"):
        return BarrierSMCAxis(BarrierGains(lam=lam, eps=eps_rad_s, m_bar=20.0, m0=0.0, m_scale=M_SCALE,
                                           m_max=authority))
    if law == "adaptive_sta":
        return AdaptiveStaAxis(AdaptiveStaGains(lam=lam, mu=eps_rad_s, alpha0=1.0, alpha_min=0.05,
                                                alpha_max=10.0, omega1=5.0))
    if law == "pd":
        omega = lam + 1.0          # a critically damped pair a little faster than the manifold
        return PDAxis(PDGains(kp=omega * omega, kd=2.0 * omega))
    raise ValueError(f"law: expected one of {LAWS}, got {law!r}")


class AttitudeAxis:
    """One axis of the module docstring's three steps.

    Args:
        design: the axis model.
        law: a name of :data:`LAWS`.
        observer: ``none`` | ``p`` | ``pi``.
        poles: observer pole set name or values (:mod:`controllers.pi_observer_mimo`).
        lam: manifold slope, 1/s.
        eps_rad_s: sliding region (the STA's band mu).
        period: controller period, s.
        nu_max: input limit (normalised) for the anti-windup and the observer's clipped input.
    """

    def __init__(self, design: AxisDesign, law: str, *, observer: str, poles: str | Sequence[float], lam: float,
                 eps_rad_s: float, period: float, nu_max: float) -> None:
        if observer not in OBSERVERS:
            raise ValueError(f"observer: expected one of {OBSERVERS}, got {observer!r}")
        self.design, self.law_name = design, law
        self.law = _law(law, lam, eps_rad_s, design.b, nu_max)
        self.observer = None if observer == "none" else MimoObserver(
            design.A, design.B, design.C, poles, integral=observer == "pi", period=period)
        self.h_feedback = observer == "pi"
        self.period, self.nu_max = float(period), float(nu_max)
        self.rate_row = design.A[-2].copy()
        self.s = 0.0
        self.nu = 0.0

    def reset(self) -> None:
        self.law.reset()
        if self.observer is not None:
            self.observer.reset()
        self.nu = self.s = 0.0

    def update(self, rate: float, angle: float, angle_d: float, rate_d: float = 0.0, acc_d: float = 0.0) -> float:
        """The input (normalised, before saturation) for the measured ``rate`` (rad/s) and ``angle`` (rad)."""
        if self.observer is not None:
            x = self.observer.xhat
            rate_x, angle_x = float(x[-2]), float(x[-1])
            known = float(self.rate_row @ x)
        else:
            rate_x, angle_x = rate, angle
            known = float(self.rate_row[-2] * rate + self.rate_row[-1] * angle)
        e, e_rate = angle_x - angle_d, rate_x - rate_d
        self.s = e_rate + getattr(self.law.g, "lam", 0.0) * e
        v = self.law.output(e, e_rate)
        nu = (v + acc_d - known) / self.design.b
        if self.h_feedback:
            nu += self.observer.h
        self.law.advance(self.period, abs(nu) > self.nu_max)
        if self.observer is not None:
            self.observer.step(max(-self.nu_max, min(self.nu_max, nu)), (rate, angle))
        self.nu = nu
        return nu

    def signals(self) -> tuple[float, ...]:
        """(s, the law's gain or 0, h or 0)."""
        gain = getattr(self.law, "M", getattr(self.law, "alpha", 0.0))
        return self.s, float(gain), self.observer.h if self.h_feedback else 0.0


class AttitudeController:
    """Pitch and roll :class:`AttitudeAxis` with one law, state source and pole set.

    ``eps_deg_s`` (pitch, roll) defaults to Table II's entry for the law (the proposed
    SMC's for a barrier SMC with an observer); ``lam`` (pitch, roll) in 1/s.
    """

    signal_names = ("s.pitch", "M.pitch", "h.pitch", "s.roll", "M.roll", "h.roll")

    def __init__(self, designs: tuple[AxisDesign, AxisDesign], law: str, *, observer: str | None = None,
                 poles: str | Sequence[float] = "fast", lam: tuple[float, float] = (5.0, 5.0),
                 eps_deg_s: tuple[float, float] | None = None, period: float,
                 nu_max: tuple[float, float] = (0.8, 0.8)) -> None:
        if law not in LAWS:
            raise ValueError(f"law: expected one of {LAWS}, got {law!r}")
        observer = observer or ("pi" if law == "pi_observer_smc" else "none")
        if eps_deg_s is None:
            row = TABLE_II_EPS_DEG_S["pi_observer_smc" if law == "smc_barrier" and observer != "none" else
                                     law if law != "pd" else "smc_barrier"]
            eps_deg_s = (row["pitch"], row["roll"])
        self.law, self.observer = law, observer
        self.axes = tuple(AttitudeAxis(d, law, observer=observer, poles=poles, lam=lam[i],
                                       eps_rad_s=math.radians(eps_deg_s[i]), period=period, nu_max=nu_max[i])
                          for i, d in enumerate(designs))

    def reset(self) -> None:
        for axis in self.axes:
            axis.reset()

    def update(self, q: float, theta: float, p: float, phi: float, theta_d: float, phi_d: float) -> tuple[float, float]:
        """(delta_e, delta_f) deviations from the trim for the estimate and the attitude reference (rad, rad/s)."""
        return self.axes[0].update(q, theta, theta_d), self.axes[1].update(p, phi, phi_d)

    def signals(self) -> tuple[float, ...]:
        return (*self.axes[0].signals(), *self.axes[1].signals())


@dataclass(frozen=True)
class OuterLoopGains:
    """PD gains as natural frequencies (rad/s) and damping ratios; ``tilt_max_rad`` limits the attitude asked."""

    position_omega: float = 1.2
    position_zeta: float = 0.9
    altitude_omega: float = 3.0
    altitude_zeta: float = 1.0
    altitude_ki: float = 4.0          # 1/s^3: closed-loop poles -4, -1, -1
    heading_omega: float = 3.0
    heading_zeta: float = 0.9
    tilt_max_rad: float = math.radians(15.0)
    frequency_span_hz: float = 3.0


class OuterLoop:
    """Position, altitude and heading hold (module docstring), MuJoCo's world frame (x, y, z up)."""

    def __init__(self, params: FwmavParams, trim: HoverTrim, gains: OuterLoopGains = OuterLoopGains(), *,
                 period: float) -> None:
        self.p, self.trim, self.g, self.period = params, trim, gains, float(period)
        self.z_integral = 0.0          # m s

    def update(self, pos: Sequence[float], vel: Sequence[float], target: Sequence[float], psi: float,
               r: float, psi_d: float = 0.0) -> tuple[float, float, float, float]:
        """(theta_d, phi_d rad, mean flapping frequency Hz, yaw command) for the body's world
        position ``pos`` (m), velocity ``vel`` (m/s), ``target`` (m) and heading ``psi`` (paper yaw, rad)."""
        g = self.g
        kp, kd = g.position_omega ** 2, 2.0 * g.position_zeta * g.position_omega
        ax = kp * (target[0] - pos[0]) - kd * vel[0]
        ay = kp * (target[1] - pos[1]) - kd * vel[1]
        c, s = math.cos(-psi), math.sin(-psi)          # the MJCF heading is -psi
        a_fwd, a_left = c * ax + s * ay, -s * ax + c * ay
        tilt = g.tilt_max_rad
        theta_d = self.trim.pitch_rad + max(-tilt, min(tilt, -a_fwd / GRAVITY))
        phi_d = self.trim.roll_rad + max(-tilt, min(tilt, -a_left / GRAVITY))
        kz, dz = g.altitude_omega ** 2, 2.0 * g.altitude_zeta * g.altitude_omega
        az = kz * (target[2] - pos[2]) - dz * vel[2] + g.altitude_ki * self.z_integral
        f = self.trim.flap_hz + self.p.mass * az / (2.0 * self.p.thrust_slope)
        lo, hi = self.trim.flap_hz - g.frequency_span_hz, self.trim.flap_hz + g.frequency_span_hz
        if lo < f < hi:                # conditional integration (anti-windup)
            self.z_integral += (target[2] - pos[2]) * self.period
        f = max(lo, min(hi, f))
        kh, dh = g.heading_omega ** 2, 2.0 * g.heading_zeta * g.heading_omega
        yaw_accel = -kh * math.remainder(psi - psi_d, 2.0 * math.pi) - dh * r
        yaw_cmd = (yaw_accel + self.p.yaw_damping / self.p.Iz * r) * self.p.Iz / self.p.yaw_moment
        return theta_d, phi_d, f, max(-1.0, min(1.0, yaw_cmd))
