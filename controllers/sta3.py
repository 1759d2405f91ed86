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

from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from controllers import kernels as k
from controllers.base import Reference, check_gains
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

    POSITIVE: ClassVar[tuple[str, ...]] = ("k1", "k2", "k3")

    def __post_init__(self) -> None:
        check_gains(self)


PAPER_GAINS = {"pitch": Sta3Gains(2.0, 12.0, 1.0), "yaw": Sta3Gains(2.0, 10.0, 1.0)}
"""Table 2 of Fellag & Belhocine (2024)."""


class Sta3Controller:
    """Observer + 3-STA on both axes (see the module docstring for the law).

    One tick is :func:`controllers.kernels.sta3_update` on the controller's array
    ``IO block | voltage map | k1 k2 k3 per axis, Ad Bd Ld | xhat P phi v`` (the kernels'
    layouts; the observer and the voltage map work on their parts of it).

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

    VM, PAR = k.IO_SIZE, k.IO_SIZE + k.VMAP_SIZE
    ST = PAR + k.S3_PAR_SIZE
    """Bases of the voltage map, the parameters and the state in the array (the IO block at 0)."""

    def __init__(self, model: LinearModel, *, pitch: Sta3Gains = PAPER_GAINS["pitch"],
                 yaw: Sta3Gains = PAPER_GAINS["yaw"], observer_poles: Sequence[float],
                 period: float, v_max: float, x0: Sequence[float] = (0.0, 0.0, 0.0, 0.0),
                 voltage_map: str = "full") -> None:
        self.observer = LuenbergerObserver(model, observer_poles, period, x0)
        self.voltage_map = VoltageMap(model, voltage_map)
        self.gains = (pitch, yaw)
        self.period = float(period)
        self.v_max = float(v_max)
        self.a = a = np.zeros(self.ST + k.S3_STATE_SIZE)
        a[self.VM:self.VM + k.VMAP_SIZE] = self.voltage_map.packed
        a[self.PAR + k.S3_K:self.PAR + k.S3_K + 6] = [pitch.k1, pitch.k2, pitch.k3, yaw.k1, yaw.k2, yaw.k3]
        self.observer.bind(a, self.PAR + k.S3_AD, self.ST + k.S3_X)
        self.reset()

    def reset(self) -> None:
        self.observer.reset()
        a, st = self.a, self.ST
        a[st + k.S3_P:st + k.S3_STATE_SIZE] = 0.0
        a[k.IO_SIG:k.IO_SIG + 10] = [*self.observer.x, *([0.0] * 6)]

    @property
    def P(self) -> list[float]:
        return self.a[self.ST + k.S3_P:self.ST + k.S3_P + 2].tolist()

    @property
    def phi(self) -> list[float]:
        return self.a[self.ST + k.S3_PHI:self.ST + k.S3_PHI + 2].tolist()

    @property
    def v(self) -> list[float]:
        return self.a[self.ST + k.S3_V:self.ST + k.S3_V + 2].tolist()

    def kernel_params(self) -> tuple[float, ...]:
        """The law's parameters as the tick's kernel takes them."""
        return tuple(self.a[self.PAR:self.ST].tolist())

    def kernel_state(self) -> tuple[float, ...]:
        """The law's state now (its initial state after :meth:`reset`)."""
        return tuple(self.a[self.ST:].tolist())

    def update(self, t: float, y: tuple[float, float], r: Reference) -> tuple[float, float]:
        a = self.a
        a[k.IO_Y], a[k.IO_Y + 1] = y[0], y[1]
        a[k.IO_R:k.IO_R + 6] = r
        u0, u1 = k.sta3_update(a, self.PAR, self.ST, 0, self.VM, self.period, self.v_max)
        return float(u0), float(u1)

    def signals(self) -> tuple[float, ...]:
        """The estimate this tick's control was computed from, phi, P and v."""
        return tuple(self.a[k.IO_SIG:k.IO_SIG + 10].tolist())
