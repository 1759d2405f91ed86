"""Parameters of the four-wing flapping-wing MAV of Park, Kim & Suk (2025), with their provenance.

The paper prints the vehicle's mass and span, the actuator models, the flapping regime and
the control design; it does not print the inertias, the lever arms, the drag coefficients
or the coefficients of its fitted thrust and moment maps (Fig. 4). Those are estimated
here from the vehicle's size and the flapping-wing literature, each marked ``estimated``
in :data:`PROVENANCE` with its reasoning (the same table is in docs/fwmav.md).

Frames: the paper's body axes are x forward, y right, z down (eqs. 1-16); the MJCF body
frame is x forward, y left, z up. :mod:`twin.plant.fwmav.aero` converts between them.

Input units: ``delta_e`` (wing-root deflection) and ``delta_f`` (differential flapping
frequency) are normalised to [-1, 1] (the paper: "the wing root displacement divided by
the maximum allowable deflection"); the mean flapping frequency is in Hz.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace

__all__ = ["FwmavParams", "PROVENANCE", "GRAVITY", "NOMINAL", "perturbed"]

GRAVITY = 9.81
"""m/s^2."""


@dataclass(frozen=True)
class FwmavParams:
    """One parameter set (SI units; frequencies in Hz where named ``_hz``).

    Attributes:
        mass: vehicle mass, kg (printed: 120 g).
        span: wing span, m (printed: 45 cm).
        Ix, Iy, Iz: principal inertias about the CoM (roll, pitch, yaw), kg m^2.
        l1: CoP above the CoM, m (eqs. 6, 12).
        r0: fore/aft distance of the front and rear thrust CoPs from the centreline, m (eq. 6).
        r_y: lateral distance of the left and right wing pairs' CoPs, m (eq. 16).
        b_x0, b_x1: body-x drag D_x = -b_x0 u_c - b_x1 (eq. 10), N s/m and N.
        b_y0, b_y1: lateral force F_y = -b_y0 v - b_y1 (eq. 15), N s/m and N.
        b_z0: vertical drag D_z = -b_z0 w_c (eq. 11), N s/m.
        thrust_slope: dT_single/df of one wing pair, N/Hz (Fig. 4a: linear in f).
        thrust_zero_hz: the frequency where the linear thrust fit crosses zero, Hz.
        thrust_deflection: T_single's quadratic term in delta_e, N (Fig. 4a-b).
        moment_slope: dM_single/d delta_e of one wing pair at the hover frequency, N m (Fig. 4c-d).
        moment_knee: |delta_e| up to which M_single is linear (printed: 50 %).
        moment_beyond: slope ratio of M_single beyond the knee (Fig. 4c: authority lost).
        moment_freq_pos, moment_freq_neg: relative change of M_single per Hz off the hover
            frequency, for delta_e >= 0 and < 0, 1/Hz (Fig. 4c: larger for negative delta_e).
        diff_freq_max_hz: the left-right frequency difference at delta_f = 1 (each side +-), Hz.
        yaw_moment: yaw moment at a unit yaw command, N m (the paper's yaw loop, Fig. 3).
        yaw_damping: yaw-rate damping, N m s/rad.
        hover_hz: the design hover frequency (printed regime 12-13 Hz); the trim solves it exactly.
        flap_force: amplitude of the flapping-induced periodic force along body z, N.
        flap_moment: amplitude of the flapping-induced periodic pitch moment, N m.
        servo_omega: servo bandwidth, rad/s (printed: 50.54); servo_zeta (printed: 0.5).
        motor_tau: motor time constant, s; motor_delay: s (printed: 0.028).
    """

    mass: float = 0.120
    span: float = 0.45
    Ix: float = 8.0e-4
    Iy: float = 6.0e-4
    Iz: float = 3.0e-4
    l1: float = 0.03
    r0: float = 0.04
    r_y: float = 0.09
    b_x0: float = 0.24
    b_x1: float = 0.041
    b_y0: float = 0.24
    b_y1: float = 0.0
    b_z0: float = 0.30
    thrust_slope: float = 0.0942
    thrust_zero_hz: float = 6.25
    thrust_deflection: float = 0.06
    moment_slope: float = 0.008
    moment_knee: float = 0.5
    moment_beyond: float = 0.3
    moment_freq_pos: float = 0.05
    moment_freq_neg: float = 0.10
    diff_freq_max_hz: float = 1.0
    yaw_moment: float = 0.003
    yaw_damping: float = 1.0e-3
    hover_hz: float = 12.5
    flap_force: float = 0.3
    flap_moment: float = 3.0e-3
    servo_omega: float = 50.54
    servo_zeta: float = 0.5
    motor_tau: float = 0.02
    motor_delay: float = 0.028

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if not math.isfinite(v):
                raise ValueError(f"{f.name}: expected a finite number, got {v!r}")
        for name in ("mass", "span", "Ix", "Iy", "Iz", "thrust_slope", "moment_slope", "moment_knee",
                     "diff_freq_max_hz", "hover_hz", "servo_omega", "servo_zeta", "motor_tau"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: expected a positive number, got {getattr(self, name)!r}")
        if self.motor_delay < 0:
            raise ValueError(f"motor_delay: expected a number >= 0 s, got {self.motor_delay!r}")

    @property
    def weight(self) -> float:
        """m g, N."""
        return self.mass * GRAVITY


NOMINAL = FwmavParams()

PROVENANCE: tuple[tuple[str, str, str, str], ...] = (
    # (name, value, status, reasoning)
    ("mass", "0.120 kg", "printed", "Section III.A"),
    ("span", "0.45 m", "printed", "Section III.A"),
    ("Ix", "8.0e-4 kg m^2", "estimated",
     "body as a 0.25 m x 120 g rod (6.3e-4) plus four wings of ~3 g over the 0.45 m span (~2e-4)"),
    ("Iy", "6.0e-4 kg m^2", "estimated", "the same rod about the pitch axis; wings sit near that axis"),
    ("Iz", "3.0e-4 kg m^2", "estimated", "wings over the span (~2e-4) plus a slender body (~1e-4)"),
    ("l1", "0.03 m", "estimated", "the wings' CoP sits on the upper fuselage, about 3 cm above the CoM"),
    ("r0", "0.04 m", "estimated", "half the fore/aft distance between the front and rear wings' CoPs"),
    ("r_y", "0.09 m", "estimated", "spanwise CoP at ~40 % of the 0.225 m half-span"),
    ("b_x0", "0.24 N s/m", "estimated",
     "flapping MAVs trim ~12 deg of pitch per m/s of forward speed: m g sin(12 deg) / (1 m/s)"),
    ("b_x1", "0.041 N", "estimated",
     "Fig. 4f's negative drag at zero speed, sized for a hover trim of -2 deg (m g sin 2 deg)"),
    ("b_y0", "0.24 N s/m", "estimated", "the paper: lateral damping identical to the longitudinal one"),
    ("b_y1", "0 N", "estimated", "a symmetric vehicle has no lateral bias"),
    ("b_z0", "0.30 N s/m", "estimated", "flapping MAVs' vertical damping exceeds the horizontal one"),
    ("thrust_slope", "0.0942 N/Hz", "estimated",
     "tangent at 12.5 Hz of a thrust ~ f^2 law giving m g / 2 per wing pair: 2 (m g / 2) / 12.5 Hz"),
    ("thrust_zero_hz", "6.25 Hz", "estimated", "where that tangent crosses zero (half the hover frequency)"),
    ("thrust_deflection", "0.06 N", "estimated",
     "Fig. 4a's rise at both ends of delta_e: ~10 % of T_single at |delta_e| = 1"),
    ("moment_slope", "0.008 N m", "estimated",
     "a unit deflection of both pairs gives 0.016 N m (~27 rad/s^2 on Iy), above the drag moment l1 b_x0 u at 1 m/s"),
    ("moment_knee", "0.5", "printed", "Section III.B: linear within +-50 %"),
    ("moment_beyond", "0.3", "estimated", "Fig. 4c's loss of authority beyond +-50 %"),
    ("moment_freq_pos / moment_freq_neg", "0.05 / 0.10 1/Hz", "estimated",
     "Fig. 4c: the frequency dependence is stronger for negative deflection"),
    ("diff_freq_max_hz", "1.0 Hz", "estimated", "+-1 Hz per side at full delta_f: ~21 rad/s^2 of roll on Ix"),
    ("yaw_moment, yaw_damping", "0.003 N m, 1e-3 N m s", "estimated",
     "the paper's yaw loop is not modelled; a light damped axis"),
    ("hover_hz", "12.5 Hz", "printed (regime)", "the middle of the printed 12-13 Hz; the trim solves the exact value"),
    ("flap_force / flap_moment", "0.3 N / 3e-3 N m", "estimated",
     "the four-wing layout cancels much of the vibration: ~25 % of the weight; 0.05 deg and 3.7 deg/s of pitch wobble"),
    ("servo_omega, servo_zeta", "50.54 rad/s, 0.5", "printed", "Section III.D (second order on delta_e)"),
    ("motor_delay", "0.028 s", "printed", "Section III.D (first order plus delay on delta_f)"),
    ("motor_tau", "0.02 s", "estimated", "not printed; 1/50 s, the servo's bandwidth"),
)
"""(parameter, value, printed | estimated, reasoning) for every number of :class:`FwmavParams`."""


def perturbed(params: FwmavParams, *, drag_x: float = 1.0, cop: float = 1.0, moment: float = 1.0) -> FwmavParams:
    """The Section IV.C uncertainties: body-x drag coefficient, aerodynamic-centre position
    (l1) and control-moment magnitude (pitch moment slope and roll lever arm) scaled by the
    given factors (0.8-1.2 for the paper's +-20 %)."""
    for name, k in (("drag_x", drag_x), ("cop", cop), ("moment", moment)):
        if not (math.isfinite(k) and k > 0):
            raise ValueError(f"{name}: expected a positive factor, got {k!r}")
    return replace(params, b_x0=params.b_x0 * drag_x, l1=params.l1 * cop,
                   moment_slope=params.moment_slope * moment, r_y=params.r_y * moment)
