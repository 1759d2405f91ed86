"""Luenberger observer + third-order super-twisting control (3-STA), Fellag & Belhocine (2024).

Per axis, on the tracking errors of the *estimated* state (eqs. 8-9)::

    z1 = xhat_angle - angle_d,   z2 = xhat_rate - rate_d         (8), (9)

and the double integrator ``z1' = z2, z2' = v + f`` (10), the 3-STA of Kamal &
Chalanga (2014), eqs. (11)-(13)::

    phi = z2 + k2 |z1|^(2/3) sign(z1)
    v   = -k1 |phi|^(1/2) sign(phi) + P
    P'  = -k3 sign(phi)

v is the closed-loop error acceleration; the law asks the plant for the angular
acceleration ``a = v + angle_d''`` and :class:`~controllers.voltage_map.VoltageMap`
turns the two accelerations into the voltages ``u = B_lower^-1 (a - A_lower xhat)``.

P is integrated by forward Euler at the controller period T. Anti-windup: while either
commanded voltage exceeds the amplifier limit ``v_max`` the integration of P is frozen
on both axes (conditional integration), so P does not wind up during the large
reference steps that saturate the motors. The observer (eqs. 5-7) is fed the voltage
the controller expects the amplifier to apply, ``clip(u, -v_max, v_max)``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from controllers.base import Reference, check_gains, sign
from controllers.linear_model import LinearModel
from controllers.luenberger import LuenbergerObserver
from controllers.voltage_map import VoltageMap

__all__ = ["Sta3Gains", "Sta3Controller", "PAPER_GAINS"]


@dataclass(frozen=True)
class Sta3Gains:
    """(k1, k2, k3) of eq. (11) for one axis (k1: rad^(1/2)/s^(3/2), k2: rad^(1/3)/s, k3: rad/s^3)."""

    k1: float
    k2: float
    k3: float

    def __post_init__(self) -> None:
        check_gains(self, positive=("k1", "k2", "k3"))


PAPER_GAINS = {"pitch": Sta3Gains(2.0, 12.0, 1.0), "yaw": Sta3Gains(2.0, 10.0, 1.0)}
"""Table 2 of Fellag & Belhocine (2024)."""


class Sta3Controller:
    """Observer + 3-STA on both axes (see the module docstring for the law).

    Args:
        model: linear plant (eq. 4) used by the observer and the voltage map.
        pitch, yaw: the per-axis gains (Table 2 by default).
        observer_poles: eigenvalues of A - L C, 1/s.
        period: controller period T, s.
        v_max: amplifier limit, V (for anti-windup and the observer's input).
        x0: initial estimate.
        voltage_map: ``full`` or ``decoupled`` (:mod:`controllers.voltage_map`).
    """

    signal_names = ("xhat.pitch", "xhat.yaw", "xhat.pitch_rate", "xhat.yaw_rate",
                    "phi.pitch", "phi.yaw", "P.pitch", "P.yaw", "v.pitch", "v.yaw")
    sliding_names = ("phi.pitch", "phi.yaw")

    def __init__(self, model: LinearModel, *, pitch: Sta3Gains = PAPER_GAINS["pitch"],
                 yaw: Sta3Gains = PAPER_GAINS["yaw"], observer_poles: Sequence[float],
                 period: float, v_max: float, x0: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
                 voltage_map: str = "full") -> None:
        self.observer = LuenbergerObserver(model, observer_poles, period, x0)
        self.voltage_map = VoltageMap(model, voltage_map)
        self.gains = (pitch, yaw)
        self.period = float(period)
        self.v_max = float(v_max)
        self.reset()

    def reset(self) -> None:
        self.observer.reset()
        self.P = [0.0, 0.0]
        self.phi = [0.0, 0.0]
        self.v = [0.0, 0.0]
        self._x_used = list(self.observer.x)

    def update(self, t: float, y: tuple[float, float], r: Reference) -> tuple[float, float]:
        x = self._x_used = self.observer.x
        v = self.v
        for axis in (0, 1):
            k = self.gains[axis]
            z1 = x[axis] - r[axis]                      # (8)
            z2 = x[axis + 2] - r[axis + 2]              # (9)
            phi = z2 + k.k2 * math.copysign(abs(z1) ** (2.0 / 3.0), z1)
            self.phi[axis] = phi
            v[axis] = -k.k1 * math.copysign(math.sqrt(abs(phi)), phi) + self.P[axis]
        u0, u1 = self.voltage_map.volts(v[0] + r[4], v[1] + r[5], x)
        vm = self.v_max
        if -vm <= u0 <= vm and -vm <= u1 <= vm:         # anti-windup: integrate only unsaturated
            T = self.period
            self.P[0] -= self.gains[0].k3 * sign(self.phi[0]) * T
            self.P[1] -= self.gains[1].k3 * sign(self.phi[1]) * T
        self.observer.step(min(max(u0, -vm), vm), min(max(u1, -vm), vm), y[0], y[1])
        return u0, u1

    def signals(self) -> tuple[float, ...]:
        x = self._x_used  # the estimate this tick's control was computed from
        return (x[0], x[1], x[2], x[3], self.phi[0], self.phi[1], self.P[0], self.P[1],
                self.v[0], self.v[1])
