"""Second-order super-twisting control (STA), Levant (1993); Moreno & Osorio (2012).

Per axis, on the first-order sliding variable of the tracking error::

    s  = e' + lam e
    v  = -lam e' - k1 |s|^(1/2) sign(s) + w
    w' = -k2 sign(s)

(``-lam e'`` is the equivalent control of the nominal model, so ``s' = -k1 |s|^(1/2) sign(s)
+ w + f`` with f the model error; s and s' reach zero in finite time for a Lipschitz f
when k1, k2 are large enough, e.g. k1 = 1.5 sqrt(C), k2 = 1.1 C for |f'| <= C.)
w is integrated by forward Euler at the controller period and frozen while the motors
saturate (anti-windup, as sta3). Sliding region for the metrics: Park, Kim & Suk Table II
(super-twisting 4x the proposed law's).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from controllers import kernels
from controllers.base import KernelBlock, check_gains, state_slot

__all__ = ["StaGains", "StaAxis"]


@dataclass(frozen=True)
class StaGains:
    """lam (1/s), k1 (rad^(1/2)/s^(3/2)), k2 (rad/s^3) of one axis."""

    lam: float = 1.5
    k1: float = 0.3
    k2: float = 0.05

    POSITIVE: ClassVar[tuple[str, ...]] = ("lam", "k1", "k2")

    def __post_init__(self) -> None:
        check_gains(self)


class StaAxis(KernelBlock):
    """One axis of the STA (module docstring): :func:`controllers.kernels.sta_output`, ``sta_advance``."""

    kind = kernels.LAW_STA
    names = ("s", "w")
    sliding = "s"

    def __init__(self, gains: StaGains) -> None:
        self.g = gains
        self._own((gains.lam, gains.k1, gains.k2), (0.0, 0.0))

    s = state_slot(0, "The sliding variable s = e' + lam e (rad/s).")
    w = state_slot(1, "The integral term w (rad/s^2).")

    def output(self, e: float, e_rate: float) -> float:
        return kernels.sta_output(self.a, self.par_at, self.state_at, e, e_rate)

    def advance(self, period: float, frozen: bool) -> None:
        kernels.sta_advance(self.a, self.par_at, self.state_at, period, frozen)

    def signals(self) -> tuple[float, ...]:
        return self.state()
