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
from controllers.kernels import axis_advance, axis_output
from controllers.pi_observer_mimo import MimoObserver, observer_step
from controllers.smc_barrier import BarrierGains, BarrierSMCAxis
from twin.plant.fwmav.params import GRAVITY, FwmavParams
from twin.plant.fwmav.trim import HoverTrim

__all__ = ["LAWS", "OBSERVERS", "TABLE_II_EPS_DEG_S", "AXIS_SIZE", "AxisDesign", "axis_designs", "axis_update",
           "axis_signals", "AttitudeAxis",
           "AttitudeController", "OuterLoopGains", "OUTER_SIZE", "wrap_angle", "outer_update",
           "OuterLoop"]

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


(AX_KIND, AX_OBS, AX_N, AX_B, AX_NU_MAX, AX_LAM, AX_PERIOD, AX_GAIN, AX_ROW, AX_FD, AX_GD, AX_LAWP, AX_Z, AX_S,
 AX_NU, AX_LAWS) = (0, 1, 2, 3, 4, 5, 6, 7, 8, 11, 27, 39, 49, 57, 58, 59)
"""One axis in a flat array (offsets from its base): law kind (:mod:`controllers.kernels`),
observer (0 none, 1 p, 2 pi), model states n, b, nu_max, the manifold slope of the logged s,
the period, the law-state slot of the logged gain (-1: none), the rate row of A (n), the
observer's Fd ((n+1)^2) and Gd ((n+1) x 3), the law's parameters (10); then the state: the
observer's [xhat, h] and its scratch (2 (n+1)), s, nu and the law's state (6)."""
AXIS_SIZE = AX_LAWS + 6
_OBSERVER_CODES = {"none": 0.0, "p": 1.0, "pi": 2.0}


def axis_update(a, b: int, rate: float, angle: float, angle_d: float, rate_d: float, acc_d: float) -> float:
    """Steps 1-3 of the module docstring for the axis at ``a[b:]`` (layout above): the input
    (normalised, before saturation) for the measured ``rate`` (rad/s) and ``angle`` (rad)."""
    n = int(a[b + AX_N])
    z, row, obs = b + AX_Z, b + AX_ROW, a[b + AX_OBS]
    if obs != 0.0:
        rate_x, angle_x = a[z + n - 2], a[z + n - 1]
        known = 0.0
        for i in range(n):
            known += a[row + i] * a[z + i]
    else:
        rate_x, angle_x = rate, angle
        known = a[row + n - 2] * rate + a[row + n - 1] * angle
    e, e_rate = angle_x - angle_d, rate_x - rate_d
    a[b + AX_S] = e_rate + a[b + AX_LAM] * e
    kind, lp, ls = a[b + AX_KIND], b + AX_LAWP, b + AX_LAWS
    v = axis_output(kind, a, lp, ls, e, e_rate)
    nu = (v + acc_d - known) / a[b + AX_B]
    if obs == 2.0:
        nu += a[z + n]
    nu_max = a[b + AX_NU_MAX]
    axis_advance(kind, a, lp, ls, a[b + AX_PERIOD], abs(nu) > nu_max)
    if obs != 0.0:
        observer_step(a, b + AX_FD, b + AX_GD, z, n + 1, max(-nu_max, min(nu_max, nu)), rate, angle)
    a[b + AX_NU] = nu
    return nu


def axis_signals(a, b: int) -> tuple[float, float, float]:
    """(s, the law's gain or 0, h or 0) of the axis at ``a[b:]``."""
    slot = int(a[b + AX_GAIN])
    gain = a[b + AX_LAWS + slot] if slot >= 0 else 0.0
    h = a[b + AX_Z + int(a[b + AX_N])] if a[b + AX_OBS] == 2.0 else 0.0
    return a[b + AX_S], gain, h


class AttitudeAxis:
    """One axis of the module docstring's three steps: :func:`axis_update` on ``a[base:]``.

    Args:
        design: the axis model.
        law: a name of :data:`LAWS`.
        observer: ``none`` | ``p`` | ``pi``.
        poles: observer pole set name or values (:mod:`controllers.pi_observer_mimo`).
        lam: manifold slope, 1/s.
        eps_rad_s: sliding region (the STA's band mu).
        period: controller period, s.
        nu_max: input limit (normalised) for the anti-windup and the observer's clipped input.
        a, base: the flat array the axis works in and its offset there (its own array if None).
    """

    def __init__(self, design: AxisDesign, law: str, *, observer: str, poles: str | Sequence[float], lam: float,
                 eps_rad_s: float, period: float, nu_max: float, a: np.ndarray | None = None,
                 base: int = 0) -> None:
        if observer not in OBSERVERS:
            raise ValueError(f"observer: expected one of {OBSERVERS}, got {observer!r}")
        self.design, self.law_name = design, law
        self.a, self.base = (np.zeros(AXIS_SIZE), 0) if a is None else (a, base)
        self.observer = None if observer == "none" else MimoObserver(
            design.A, design.B, design.C, poles, integral=observer == "pi", period=period)
        self.h_feedback = observer == "pi"
        self.period, self.nu_max = float(period), float(nu_max)
        n = design.A.shape[0]
        b, arr = self.base, self.a
        law_obj = _law(law, lam, eps_rad_s, design.b, nu_max)
        gain_slot = 1.0 if hasattr(law_obj, "M") else 2.0 if hasattr(law_obj, "alpha") else -1.0
        arr[b:b + AX_ROW] = (law_obj.kind, _OBSERVER_CODES[observer], n, design.b, nu_max,
                             getattr(law_obj.g, "lam", 0.0), period, gain_slot)
        arr[b + AX_ROW:b + AX_ROW + n] = design.A[-2]
        if self.observer is not None:
            k = n + 1
            arr[b + AX_FD:b + AX_FD + k * k] = self.observer.Fd.ravel()
            arr[b + AX_GD:b + AX_GD + 3 * k] = self.observer.Gd.ravel()
        law_obj.bind(arr, b + AX_LAWP, b + AX_LAWS)
        self.law = law_obj
        self.reset()

    def reset(self) -> None:
        self.law.reset()
        b = self.base
        self.a[b + AX_Z:b + AX_S] = 0.0
        self.a[b + AX_S] = self.a[b + AX_NU] = 0.0

    @property
    def s(self) -> float:
        return float(self.a[self.base + AX_S])

    @property
    def nu(self) -> float:
        return float(self.a[self.base + AX_NU])

    @property
    def xhat(self) -> np.ndarray:
        """The observer's state estimate (a view; zeros without an observer)."""
        b = self.base + AX_Z
        return self.a[b:b + self.design.A.shape[0]]

    def update(self, rate: float, angle: float, angle_d: float, rate_d: float = 0.0, acc_d: float = 0.0) -> float:
        """The input (normalised, before saturation) for the measured ``rate`` (rad/s) and ``angle`` (rad)."""
        return float(axis_update(self.a, self.base, float(rate), float(angle), float(angle_d), float(rate_d),
                                 float(acc_d)))

    def signals(self) -> tuple[float, ...]:
        """(s, the law's gain or 0, h or 0)."""
        return tuple(float(v) for v in axis_signals(self.a, self.base))


class AttitudeController:
    """Pitch and roll :class:`AttitudeAxis` with one law, state source and pole set, in one
    flat array ``a`` (pitch at 0, roll at :data:`AXIS_SIZE`).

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
        self.a = np.zeros(2 * AXIS_SIZE)
        self.axes = tuple(AttitudeAxis(d, law, observer=observer, poles=poles, lam=lam[i],
                                       eps_rad_s=math.radians(eps_deg_s[i]), period=period, nu_max=nu_max[i],
                                       a=self.a, base=i * AXIS_SIZE)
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


(OL_KP, OL_KD, OL_TILT, OL_PITCH0, OL_ROLL0, OL_KZ, OL_DZ, OL_KI, OL_F0, OL_MASS, OL_THRUST_SLOPE, OL_SPAN_HZ,
 OL_PERIOD, OL_KH, OL_DH, OL_YAW_DAMPING, OL_IZ, OL_YAW_MOMENT, OL_Z_INTEGRAL) = range(19)
"""The outer loop in a flat array: gains (kp, kd of position, tilt limit), trim attitude, altitude
gains (kz, dz, ki), trim frequency, mass, thrust slope, frequency span, period, heading gains,
yaw damping, Iz, yaw moment; then its state, the altitude error integral (m s)."""
OUTER_SIZE = OL_Z_INTEGRAL + 1


def wrap_angle(x: float) -> float:
    """``x`` (rad) wrapped to [-pi, pi] (``math.remainder(x, 2 pi)``, exactly, for |x| <= 4 pi)."""
    while x > math.pi:
        x -= 2.0 * math.pi
    while x < -math.pi:
        x += 2.0 * math.pi
    return x


def outer_update(o, b: int, px: float, py: float, pz: float, vx: float, vy: float, vz: float, tx: float,
                 ty: float, tz: float, psi: float, r: float, psi_d: float) -> tuple[float, float, float, float]:
    """:meth:`OuterLoop.update` on the array at ``o[b:]`` (layout above)."""
    kp, kd = o[b + OL_KP], o[b + OL_KD]
    ax = kp * (tx - px) - kd * vx
    ay = kp * (ty - py) - kd * vy
    c, s = math.cos(-psi), math.sin(-psi)          # the MJCF heading is -psi
    a_fwd, a_left = c * ax + s * ay, -s * ax + c * ay
    tilt = o[b + OL_TILT]
    theta_d = o[b + OL_PITCH0] + max(-tilt, min(tilt, -a_fwd / GRAVITY))
    phi_d = o[b + OL_ROLL0] + max(-tilt, min(tilt, -a_left / GRAVITY))
    az = o[b + OL_KZ] * (tz - pz) - o[b + OL_DZ] * vz + o[b + OL_KI] * o[b + OL_Z_INTEGRAL]
    f0 = o[b + OL_F0]
    f = f0 + o[b + OL_MASS] * az / (2.0 * o[b + OL_THRUST_SLOPE])
    lo, hi = f0 - o[b + OL_SPAN_HZ], f0 + o[b + OL_SPAN_HZ]
    if lo < f < hi:                # conditional integration (anti-windup)
        o[b + OL_Z_INTEGRAL] += (tz - pz) * o[b + OL_PERIOD]
    f = max(lo, min(hi, f))
    yaw_accel = -o[b + OL_KH] * wrap_angle(psi - psi_d) - o[b + OL_DH] * r
    iz = o[b + OL_IZ]
    yaw_cmd = (yaw_accel + o[b + OL_YAW_DAMPING] / iz * r) * iz / o[b + OL_YAW_MOMENT]
    return theta_d, phi_d, f, max(-1.0, min(1.0, yaw_cmd))


class OuterLoop:
    """Position, altitude and heading hold (module docstring), MuJoCo's world frame (x, y, z up):
    :func:`outer_update` on its array ``o``."""

    def __init__(self, params: FwmavParams, trim: HoverTrim, gains: OuterLoopGains = OuterLoopGains(), *,
                 period: float) -> None:
        self.p, self.trim, self.g, self.period = params, trim, gains, float(period)
        g = gains
        self.o = np.array([g.position_omega ** 2, 2.0 * g.position_zeta * g.position_omega, g.tilt_max_rad,
                           trim.pitch_rad, trim.roll_rad, g.altitude_omega ** 2,
                           2.0 * g.altitude_zeta * g.altitude_omega, g.altitude_ki, trim.flap_hz, params.mass,
                           params.thrust_slope, g.frequency_span_hz, period, g.heading_omega ** 2,
                           2.0 * g.heading_zeta * g.heading_omega, params.yaw_damping, params.Iz,
                           params.yaw_moment, 0.0])

    @property
    def z_integral(self) -> float:
        """The altitude error integral, m s."""
        return float(self.o[OL_Z_INTEGRAL])

    def update(self, pos: Sequence[float], vel: Sequence[float], target: Sequence[float], psi: float,
               r: float, psi_d: float = 0.0) -> tuple[float, float, float, float]:
        """(theta_d, phi_d rad, mean flapping frequency Hz, yaw command) for the body's world
        position ``pos`` (m), velocity ``vel`` (m/s), ``target`` (m) and heading ``psi`` (paper yaw, rad)."""
        return tuple(float(v) for v in outer_update(self.o, 0, *pos, *vel, *target, psi, r, psi_d))
