"""PD control, the first baseline of Park, Kim & Suk (Section V).

Per axis, on the tracking error ``e = angle - angle_d`` and its rate::

    v = -kp e - kd e'          (closed loop  e'' + kd e' + kp e = 0 on the model)

asked of the plant as the acceleration ``a = v + angle_d''`` through the voltage map of
sta3 (:mod:`controllers.axis_law`); the known stiffness and damping of A are cancelled.
Park, Kim & Suk gives no PD gains; the twin's are tuned for a critically damped pair of poles
well inside the 0.155 s motor lag (see the scenarios).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from controllers import kernels
from controllers.base import KernelBlock, check_gains, state_slot

__all__ = ["PDGains", "PDAxis"]


@dataclass(frozen=True)
class PDGains:
    """kp (1/s^2) and kd (1/s) of one axis."""

    kp: float
    kd: float

    NONNEGATIVE: ClassVar[tuple[str, ...]] = ("kp", "kd")

    def __post_init__(self) -> None:
        check_gains(self)


class PDAxis(KernelBlock):
    """One axis of the PD law (module docstring): :func:`controllers.kernels.pd_output`."""

    kind = kernels.LAW_PD
    names = ("s",)
    sliding = "s"

    def __init__(self, gains: PDGains) -> None:
        self.g = gains
        self._own((gains.kp, gains.kd), (0.0,))

    s = state_slot(0, "The PD's error combination e' + (kp/kd) e (rad/s), logged like a sliding variable.")

    def output(self, e: float, e_rate: float) -> float:
        return kernels.pd_output(self.a, self.par_at, self.state_at, e, e_rate)

    def advance(self, period: float, frozen: bool) -> None:
        pass  # no state to integrate

    def signals(self) -> tuple[float, ...]:
        return self.state()
