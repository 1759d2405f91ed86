"""Adaptive-gain super-twisting control, Shtessel, Taleb & Plestan (2012).

Y. Shtessel, M. Taleb, F. Plestan, "A novel adaptive-gain supertwisting sliding mode
controller: methodology and application", Automatica 48(5):759-769, 2012. Park, Kim & Suk
compares an "Adaptive Super-Twisting SMC" (its ref. [21], not in the extracted text);
this is the published law the twin implements in its place.

Per axis, on ``s = e' + lam e``::

    v     = -lam e' - alpha |s|^(1/2) sign(s) + w                    (the STA)
    w'    = -beta sign(s)
    alpha' = omega1 sqrt(gamma1 / 2) sign(|s| - mu)   if alpha > alpha_min
           = eta                                      if alpha <= alpha_min
    beta  = 2 eps_b alpha + lambda_b + 4 eps_b^2

(the gain-adaptation law of the paper's Section 3, with its eps, lambda named eps_b,
lambda_b here)

The gains grow while |s| is outside the band mu (the sliding region) and shrink inside
it, so they stay near the smallest values that keep the sliding mode. alpha is kept in
[alpha_min, alpha_max] and frozen while the motors saturate (anti-windup); w as well.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from controllers import kernels
from controllers.base import KernelBlock, check_gains, state_slot

__all__ = ["AdaptiveStaGains", "AdaptiveStaAxis"]


@dataclass(frozen=True)
class AdaptiveStaGains:
    """One axis (units with s in rad/s: alpha rad^(1/2)/s^(3/2), beta rad/s^3)."""

    lam: float = 1.5
    mu: float = 0.2
    alpha0: float = 0.3
    alpha_min: float = 0.3
    alpha_max: float = 2.0
    omega1: float = 0.5
    gamma1: float = 2.0
    eps_b: float = 0.05
    lambda_b: float = 0.01
    eta: float = 0.1

    POSITIVE: ClassVar[tuple[str, ...]] = ("lam", "mu", "alpha0", "alpha_min", "alpha_max", "omega1", "gamma1",
                                          "eps_b", "eta")
    NONNEGATIVE: ClassVar[tuple[str, ...]] = ("lambda_b",)

    def __post_init__(self) -> None:
        check_gains(self)
        if not self.alpha_min <= self.alpha0 <= self.alpha_max:
            raise ValueError("alpha0: expected alpha_min <= alpha0 <= alpha_max")


class AdaptiveStaAxis(KernelBlock):
    """One axis of the adaptive STA (module docstring): :func:`controllers.kernels.adaptive_sta_output`,
    ``adaptive_sta_advance``, ``adaptive_sta_beta``."""

    kind = kernels.LAW_ADAPTIVE_STA
    names = ("s", "w", "alpha", "beta")
    sliding = "s"

    def __init__(self, gains: AdaptiveStaGains) -> None:
        self.g = g = gains
        rate = g.omega1 * math.sqrt(g.gamma1 / 2.0)
        self._own((g.lam, g.mu, g.alpha_min, g.alpha_max, rate, g.eps_b, g.lambda_b, g.eta), (0.0, 0.0, g.alpha0))

    s = state_slot(0, "The sliding variable s = e' + lam e (rad/s).")
    w = state_slot(1, "The integral term w (rad/s^2).")
    alpha = state_slot(2, "The adapted gain alpha (rad^(1/2)/s^(3/2)).")

    @property
    def beta(self) -> float:
        return float(kernels.adaptive_sta_beta(self.a, self.par_at, self.state_at))

    def output(self, e: float, e_rate: float) -> float:
        return kernels.adaptive_sta_output(self.a, self.par_at, self.state_at, e, e_rate)

    def advance(self, period: float, frozen: bool) -> None:
        kernels.adaptive_sta_advance(self.a, self.par_at, self.state_at, period, frozen)

    def signals(self) -> tuple[float, ...]:
        return (self.s, self.w, self.alpha, self.beta)
